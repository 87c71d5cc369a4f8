#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;

// Scores each genome by its first gene, so the ranking is known from the genomes.
std::vector<double> FirstGene(const std::vector<Genome>& batch) {
  std::vector<double> scores;
  for (const auto& genome : batch) scores.push_back(genome[0]);
  return scores;
}

TEST(CentralizedTest, WorstKAreReplacedByCopiesOfTheBestK) {
  // With mutation_scale 0 a copy equals its source, so after one Tell the population is the best k
  // members twice: the i-th best over the i-th from the bottom.
  auto optimizer = testing::Make({{"name", "centralized"}, {"mutation_scale", 0.0}}, 6, 1);
  const auto batch = optimizer->Ask();
  ASSERT_EQ(batch.size(), 10u);
  std::vector<Genome> ranked = batch;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Genome& a, const Genome& b) { return a[0] > b[0]; });
  optimizer->Tell(FirstGene(batch));
  const auto next = optimizer->Ask();
  ASSERT_EQ(next.size(), 5u);  // a deterministic problem: only the copies
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(std::count(next.begin(), next.end(), ranked[i]), 1) << i;
  }
  int copies_in_population = 0;
  const json view = optimizer->population();
  for (const auto& member : view["populations"][0]["members"]) {
    for (int i = 0; i < 5; ++i) copies_in_population += member["genome"].get<Genome>() == ranked[i];
  }
  EXPECT_EQ(copies_in_population, 10);
  EXPECT_EQ(optimizer->best().genome, ranked[0]);
  EXPECT_EQ(optimizer->best().score, ranked[0][0]);
  EXPECT_EQ(optimizer->generation(), 1);
  EXPECT_EQ(optimizer->evaluations(), 10);
}

TEST(CentralizedTest, WithoutReevaluationOnlyTheCopiesAreAsked) {
  auto optimizer =
      testing::Make({{"name", "centralized"}, {"reevaluate_survivors", false}}, 4, 2, Problem{true, {}, {}});
  EXPECT_EQ(optimizer->Ask().size(), 10u);  // generation 0 evaluates everyone
  optimizer->Tell(FirstGene(optimizer->Ask()));
  EXPECT_EQ(optimizer->Ask().size(), 5u);
  optimizer->Tell(FirstGene(optimizer->Ask()));
  EXPECT_EQ(optimizer->evaluations(), 15);
}

TEST(CentralizedTest, SurvivorsAreReevaluatedOnlyUnderNoiseAndAveraged) {
  // Deterministic: 10, then 5 per generation. Noisy: 10 every generation, and a survivor's fitness is
  // the mean of all its scores (history_length counts them).
  auto plain = testing::Make({{"name", "centralized"}, {"mutation_scale", 0.0}}, 4, 2);
  plain->Tell(FirstGene(plain->Ask()));
  EXPECT_EQ(plain->Ask().size(), 5u);

  auto noisy = testing::Make({{"name", "centralized"}, {"mutation_scale", 0.0}}, 4, 2, Problem{true, {}, {}});
  const auto first = noisy->Ask();
  noisy->Tell(FirstGene(first));
  const auto second = noisy->Ask();
  ASSERT_EQ(second.size(), 10u);
  // Tell the survivors (those that kept a score; the batch is every member in index order) their first
  // gene plus 1, so that their mean becomes gene + 0.5, and the copies gene - 1 (so survivors stay).
  const json before = noisy->population()["populations"][0]["members"];
  std::vector<double> scores;
  for (size_t i = 0; i < second.size(); ++i)
    scores.push_back(second[i][0] + (before[i]["history_length"] == 1 ? 1.0 : -1.0));
  noisy->Tell(scores);
  EXPECT_EQ(noisy->evaluations(), 20);
  const json after_members = noisy->Save()["state"];
  int survivors = 0;
  for (size_t i = 0; i < before.size(); ++i) {
    if (before[i]["history_length"] != 1) continue;  // a fresh copy
    // A survivor still in place after the second ranking has 2 scores: gene and gene + 1.
    if (after_members["scored"][i] == 2) {
      ++survivors;
      const double gene = before[i]["genome"][0].get<double>();
      EXPECT_EQ(after_members["score_sum"][i].get<double>(), gene + (gene + 1.0));
      EXPECT_EQ(noisy->population()["populations"][0]["members"][i]["fitness_m"].get<double>(),
                (gene + (gene + 1.0)) / 2.0);
    }
  }
  EXPECT_GT(survivors, 0);
  // With reevaluate_survivors off, even a noisy problem evaluates only the copies.
  auto off =
      testing::Make({{"name", "centralized"}, {"reevaluate_survivors", false}}, 4, 2, Problem{true, {}, {}});
  off->Tell(FirstGene(off->Ask()));
  EXPECT_EQ(off->Ask().size(), 5u);
}

TEST(CentralizedTest, PhaseGenesWrapAroundInsteadOfClipping) {
  // Gene 1 periodic, gene 0 not: mutating many copies of members near the top of the box, the
  // periodic gene comes back near 0 (never exactly 1), the other piles up at exactly 1.
  auto optimizer = testing::Make(
      {{"name", "centralized"}, {"mutation_scale", 0.5}, {"population", 100}, {"survivors", 50}}, 2, 3,
      Problem{false, {1}, {}});
  int wrapped = 0, clipped = 0;
  for (int generation = 0; generation < 5; ++generation) {
    for (const auto& genome : optimizer->Ask()) {
      EXPECT_GE(genome[1], 0.0);
      EXPECT_LT(genome[1], 1.0);
      clipped += genome[0] == 1.0 || genome[0] == 0.0;
      wrapped += genome[1] < 0.02 || genome[1] > 0.98;
    }
    // Reward both genes near 1 so that parents sit near the top of the box.
    std::vector<double> scores;
    for (const auto& genome : optimizer->Ask()) scores.push_back(genome[0] + genome[1]);
    optimizer->Tell(scores);
  }
  EXPECT_GT(clipped, 0);
  EXPECT_GT(wrapped, 0);
}

TEST(CentralizedTest, MutationMovesEachGeneByAtMostTheScale) {
  constexpr double kScale = 0.1;
  auto optimizer = testing::Make({{"name", "centralized"}, {"mutation_scale", kScale}}, 8, 3);
  const auto batch = optimizer->Ask();
  optimizer->Tell(FirstGene(batch));
  const auto next = optimizer->Ask();
  // Each member of the new population is a survivor (unchanged) or a copy within kScale of one of the
  // best five in every gene.
  std::vector<Genome> ranked = batch;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Genome& a, const Genome& b) { return a[0] > b[0]; });
  int copies = 0;
  for (const auto& genome : next) {
    if (std::count(ranked.begin(), ranked.begin() + 5, genome) == 1) continue;
    ++copies;
    const bool near_a_parent = std::any_of(ranked.begin(), ranked.begin() + 5, [&](const Genome& parent) {
      for (size_t g = 0; g < genome.size(); ++g) {
        if (std::abs(genome[g] - parent[g]) > kScale) return false;
      }
      return true;
    });
    EXPECT_TRUE(near_a_parent);
  }
  EXPECT_EQ(copies, 5);
}

TEST(CentralizedTest, CrossoverSwapsATailBetweenPairedCopies) {
  // Without mutation, each crossed copy is a prefix of one parent followed by the suffix of its partner's
  // parent: every gene comes from one of the best k, and the copies' first genes come from their own parent.
  auto optimizer = testing::Make(
      {{"name", "centralized"}, {"mutation_scale", 0.0}, {"crossover", true}, {"survivors", 4}}, 20, 4);
  const auto batch = optimizer->Ask();
  std::vector<Genome> ranked = batch;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Genome& a, const Genome& b) { return a[0] > b[0]; });
  optimizer->Tell(FirstGene(batch));
  int crossed = 0;
  for (const auto& genome : optimizer->Ask()) {
    if (std::count(batch.begin(), batch.end(), genome) == 1) continue;  // an unchanged member
    ++crossed;
    // Find the parent sharing gene 0 and the cut where the genome starts to differ from it.
    const auto parent =
        std::find_if(ranked.begin(), ranked.begin() + 4, [&](const Genome& p) { return p[0] == genome[0]; });
    ASSERT_NE(parent, ranked.begin() + 4);
    size_t cut = 0;
    while (cut < genome.size() && genome[cut] == (*parent)[cut]) ++cut;
    ASSERT_LT(cut, genome.size());
    // The tail is exactly the tail of another of the best k.
    const bool tail_from_partner = std::any_of(ranked.begin(), ranked.begin() + 4, [&](const Genome& p) {
      return &p != &*parent && std::equal(genome.begin() + static_cast<long>(cut), genome.end(),
                                          p.begin() + static_cast<long>(cut));
    });
    EXPECT_TRUE(tail_from_partner);
  }
  EXPECT_EQ(crossed, 4);  // two pairs; uniform random parents differ in every gene almost surely
}

TEST(CentralizedTest, CrossoverPairsTheCopiesAtRandom) {
  // With k = 3 one copy stays uncrossed each generation: which one must vary (a fixed pairing of
  // (0,1) would always leave the copy of the third best out). The problem is deterministic, so the next
  // batch is the three copies.
  std::set<long> uncrossed_ranks;  // the rank of the parent whose copy was left as it was
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    auto optimizer = testing::Make(
        {{"name", "centralized"}, {"mutation_scale", 0.0}, {"crossover", true}, {"survivors", 3}}, 10, seed);
    const auto batch = optimizer->Ask();
    std::vector<Genome> ranked = batch;
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const Genome& a, const Genome& b) { return a[0] > b[0]; });
    optimizer->Tell(FirstGene(batch));
    const auto copies = optimizer->Ask();
    ASSERT_EQ(copies.size(), 3u);
    int uncrossed = 0;
    for (const auto& genome : copies) {
      const auto parent = std::find(ranked.begin(), ranked.begin() + 3, genome);
      if (parent == ranked.begin() + 3) continue;  // crossed: it matches no parent
      ++uncrossed;
      uncrossed_ranks.insert(parent - ranked.begin());
    }
    EXPECT_EQ(uncrossed, 1) << "seed " << seed;
  }
  EXPECT_GE(uncrossed_ranks.size(), 2u);
}

}  // namespace
}  // namespace optim
