// `centralized` (DESIGN.md §8; Iscen et al. 2013, the centralized baseline): a population of whole
// genomes. Each generation the new members are evaluated, plus the survivors when the problem is noisy
// (and reevaluate_survivors is on): a deterministic objective would only repeat their scores bit for bit.
// A member's fitness is the mean of all its scores so far (a running mean over its re-evaluations).
// Then the population is ranked and the worst k replaced by copies of the best k: copy i of the
// best-ranked i-th member overwrites the i-th from the bottom; with crossover the copies are paired at
// random (a fresh shuffle each generation; with k odd one copy is left out) and each pair swaps all genes
// from a uniform cut point in [1, d); then each copy is mutated (periodic genes wrap around).
//
// State: the members, the sums and counts of their scores (fitness = sum / count, -infinity until
// scored), which members the current batch holds, and the generator. Ask() only reads the state.
#include <algorithm>
#include <string>
#include <utility>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"

namespace optim::internal {

// The parameters of `centralized`.
struct CentralizedConfig {
  int population = 10;               // whole genomes, n
  int survivors = 5;                 // k, the best kept and copied over the k worst; k <= n / 2
  double mutation_scale = 0.1;       // a mutated gene moves by uniform noise in [-scale, scale)
  double mutation_rate = 1.0;        // the probability that a gene of a copy is mutated
  bool crossover = false;            // pair the copies at random, swap all genes after a uniform cut
  bool reevaluate_survivors = true;  // on a noisy problem, evaluate the survivors again each generation
};

namespace {

const base::Fields<CentralizedConfig>& CentralizedFields() {
  static const auto* fields = [] {
    auto* f =
        new base::Fields<CentralizedConfig>("A population of whole genomes (Iscen et al. 2013's baseline).");
    f->Integer("population", &CentralizedConfig::population, 2, kMaxPopulation, "",
               "whole genomes in the population (n)")
        .Integer(
            "survivors", &CentralizedConfig::survivors, 1, kMaxPopulation / 2, "",
            "k: the k worst are replaced each generation by mutated copies of the k best; at most n / 2");
    MutationFields(*f)
        .Bool("crossover", &CentralizedConfig::crossover,
              "pair the new copies at random and swap all genes after a uniform cut point in [1, d)")
        .Bool("reevaluate_survivors", &CentralizedConfig::reevaluate_survivors,
              "on a noisy problem, evaluate the survivors again and rank every member by the mean of its "
              "scores");
    return SurvivorsAtMostHalf(*f);
  }();
  return *fields;
}

class Centralized final : public Optimizer {
 public:
  Centralized(const AlgorithmConfig& config, const CentralizedConfig& params, int dimension, uint64_t seed,
              const Problem& problem)
      : Optimizer(config, dimension, seed, problem),
        params_(params),
        rng_(DerivedSeed(kCentralizedDomain, seed, 0)) {
    // Generation 0: uniform random members, all to be evaluated.
    for (int i = 0; i < params_.population; ++i) {
      members_.push_back(UniformGenome(dimension_, rng_));
      score_sum_.push_back(0.0);
      scored_.push_back(0);
      pending_.push_back(i);
    }
  }

  std::vector<Genome> Ask() override {
    std::vector<Genome> batch;
    batch.reserve(pending_.size());
    for (int index : pending_) batch.push_back(members_[static_cast<size_t>(index)]);
    return batch;
  }

  void Tell(std::span<const double> scores) override {
    BASE_DEMAND(!scores.empty() && scores.size() <= pending_.size());
    // Credit the scores (a truncated batch credits its prefix only).
    RecordScores(Ask(), scores);
    for (size_t i = 0; i < scores.size(); ++i) {
      const auto member = static_cast<size_t>(pending_[i]);
      score_sum_[member] += SanitizeScore(scores[i]);
      ++scored_[member];
    }

    // Rank and copy the best k over the worst k.
    const int n = params_.population, k = params_.survivors;
    const std::vector<int> order = RankDescending(Fitness());
    std::vector<int> children;
    for (int i = 0; i < k; ++i) {
      const auto source = static_cast<size_t>(order[static_cast<size_t>(i)]);
      const int target = order[static_cast<size_t>(n - k + i)];
      members_[static_cast<size_t>(target)] = members_[source];
      children.push_back(target);
    }

    // Single-point crossover between random pairs of copies (with k odd, a random one is left uncrossed).
    if (params_.crossover && dimension_ >= 2) {
      std::vector<int> mates = children;
      rng_.Shuffle(mates);
      for (size_t i = 0; i + 1 < mates.size(); i += 2) {
        const auto cut = static_cast<size_t>(1 + rng_.UniformInt(static_cast<uint64_t>(dimension_ - 1)));
        auto& a = members_[static_cast<size_t>(mates[i])];
        auto& b = members_[static_cast<size_t>(mates[i + 1])];
        for (size_t g = cut; g < a.size(); ++g) std::swap(a[g], b[g]);
      }
    }

    // Mutate the copies; they have no score yet.
    for (int child : children) {
      MutateGenes(members_[static_cast<size_t>(child)], periodic_mask(), params_.mutation_scale,
                  params_.mutation_rate, rng_);
      score_sum_[static_cast<size_t>(child)] = 0.0;
      scored_[static_cast<size_t>(child)] = 0;
    }

    // The next batch: everyone under noise, else only the copies (in index order).
    pending_.clear();
    if (params_.reevaluate_survivors && problem().noisy) {
      for (int i = 0; i < n; ++i) pending_.push_back(i);
    } else {
      std::sort(children.begin(), children.end());
      pending_ = children;
    }
    ++generation_;
  }

  nlohmann::json Save() const override {
    nlohmann::json sums = nlohmann::json::array();
    for (double sum : score_sum_) sums.push_back(ScoreToJson(sum));
    return SaveEnvelope({{"members", members_},
                         {"score_sum", std::move(sums)},
                         {"scored", scored_},
                         {"pending", pending_},
                         {"rng", rng_}});
  }

  nlohmann::json population(MemberPage page) const override {
    const std::vector<double> fitness = Fitness();
    PopulationPager pager(page);
    pager.Add("population", members_.size(),
              [&](size_t i) { return MemberView(members_[i], fitness[i], scored_[i]); });
    return std::move(pager).Finish({{"algorithm", "centralized"}, {"generation", generation_}});
  }

  // Restores the state; an invalid_state Error when it is malformed or inconsistent with the config.
  Status LoadState(const nlohmann::json& saved) {
    if (Status loaded = LoadProgress(saved); !loaded) return loaded;
    const auto& state = saved.at("state");
    const auto n = static_cast<size_t>(params_.population);
    // The members and their score sums, one per member.
    const auto& members = state.at("members");
    const auto& sums = state.at("score_sum");
    for (const auto& [field, list] : {std::pair{"state.members", &members}, {"state.score_sum", &sums}}) {
      if (!list->is_array() || list->size() != n) {
        return InvalidState(field, "state.members and state.score_sum must have population entries");
      }
    }
    for (size_t i = 0; i < n; ++i) {
      const std::string index = "[" + std::to_string(i) + "]";
      BASE_TRY(genes, GenesFromJson(members[i], static_cast<size_t>(dimension_), "state.members" + index));
      members_[i] = std::move(genes).value();
      BASE_TRY(sum, ScoreFromJson(sums[i], "state.score_sum" + index));
      score_sum_[i] = *sum;
    }
    // How often each member was scored, and the members still to evaluate.
    scored_ = state.at("scored").get<std::vector<int64_t>>();
    pending_ = state.at("pending").get<std::vector<int>>();
    if (scored_.size() != n) return InvalidState("state.scored", "state.scored must have population entries");
    for (size_t i = 0; i < n; ++i) {
      if (scored_[i] < 0) {
        return InvalidState("state.scored[" + std::to_string(i) + "]", "state.scored must not be negative");
      }
    }
    for (size_t i = 0; i < pending_.size(); ++i) {
      if (pending_[i] < 0 || static_cast<size_t>(pending_[i]) >= n) {
        return InvalidState("state.pending[" + std::to_string(i) + "]", "state.pending out of range");
      }
    }
    BASE_TRY(rng, RngFromJson(state.at("rng"), "state.rng"));
    rng_ = *rng;
    return base::Done{};
  }

 private:
  // The fitness of every member: the mean of its scores, -infinity before its first.
  std::vector<double> Fitness() const {
    std::vector<double> fitness(members_.size(), -HUGE_VAL);
    for (size_t i = 0; i < fitness.size(); ++i) {
      if (scored_[i] > 0) fitness[i] = score_sum_[i] / static_cast<double>(scored_[i]);
    }
    return fitness;
  }

  const CentralizedConfig params_;
  Rng rng_;
  std::vector<Genome> members_;
  std::vector<double> score_sum_;  // the sum of each member's scores, in the order they were told
  std::vector<int64_t> scored_;    // how many scores each member has had
  std::vector<int> pending_;       // the members of the current batch, in Ask() order
};

}  // namespace

const Algorithm& CentralizedAlgorithm() {
  static const auto* row = new AlgorithmRow<CentralizedConfig>({
      .name = "centralized",
      .summary = "A population of whole genomes; the worst k replaced by mutated copies of the best k.",
      .fields = &CentralizedFields(),
      .largest_batch = [](const CentralizedConfig& p, int) -> int64_t { return p.population; },
      .check_dimension =
          [](const CentralizedConfig& p, int dimension) {
            return CheckGenesInFlight(p.population, dimension, "algorithm.population");
          },
      .make = MakeOf<Centralized, CentralizedConfig>,
      .load = LoadOf<Centralized, CentralizedConfig>,
  });
  return *row;
}

}  // namespace optim::internal
