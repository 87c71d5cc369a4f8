#include <gtest/gtest.h>

#include <algorithm>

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
  ASSERT_EQ(next.size(), 10u);  // reevaluate_survivors: everyone again
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(std::count(next.begin(), next.end(), ranked[i]), 2) << i;
  }
  EXPECT_EQ(optimizer->best().genome, ranked[0]);
  EXPECT_EQ(optimizer->best().score, ranked[0][0]);
  EXPECT_EQ(optimizer->generation(), 1);
  EXPECT_EQ(optimizer->evaluations(), 10);
}

TEST(CentralizedTest, WithoutReevaluationOnlyTheCopiesAreAsked) {
  auto optimizer = testing::Make({{"name", "centralized"}, {"reevaluate_survivors", false}}, 4, 2);
  EXPECT_EQ(optimizer->Ask().size(), 10u);  // generation 0 evaluates everyone
  optimizer->Tell(FirstGene(optimizer->Ask()));
  EXPECT_EQ(optimizer->Ask().size(), 5u);
  optimizer->Tell(FirstGene(optimizer->Ask()));
  EXPECT_EQ(optimizer->evaluations(), 15);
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

}  // namespace
}  // namespace optim
