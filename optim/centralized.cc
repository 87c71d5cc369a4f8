// `centralized` (DESIGN.md §8; Iscen et al. 2013, the centralized baseline): a population of whole
// genomes. Each generation the population is evaluated (or only its new members, with
// reevaluate_survivors = false), ranked, and the worst k replaced by copies of the best k: copy i of the
// best-ranked i-th member overwrites the i-th from the bottom; with crossover the copies are paired
// (0,1), (2,3), ... and swap all genes from a uniform cut point in [1, d); then each copy is mutated.
//
// State: the members, their scores (-infinity until scored), which members the current batch holds, and
// the generator. Ask() only reads the state.
#include <algorithm>
#include <stdexcept>
#include <utility>

#include "optim/algorithms.h"
#include "optim/json_util.h"

namespace optim::internal {
namespace {

class Centralized final : public Optimizer {
 public:
  Centralized(const AlgorithmConfig& config, int dimension, uint64_t seed)
      : Optimizer(config, dimension, seed), rng_(DerivedSeed(kCentralizedDomain, seed, 0)) {
    // Generation 0: uniform random members, all to be evaluated.
    for (int i = 0; i < config_.population; ++i) {
      members_.push_back(UniformGenome(dimension_, rng_));
      fitness_.push_back(-HUGE_VAL);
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
    OPTIM_DEMAND(scores.size() == pending_.size());
    // Credit the scores.
    RecordScores(Ask(), scores);
    for (size_t i = 0; i < pending_.size(); ++i) {
      fitness_[static_cast<size_t>(pending_[i])] = SanitizeScore(scores[i]);
      scored_[static_cast<size_t>(pending_[i])] = 1;
    }

    // Rank and copy the best k over the worst k.
    const int n = config_.population, k = config_.survivors;
    const std::vector<int> order = RankDescending(fitness_);
    std::vector<int> children;
    for (int i = 0; i < k; ++i) {
      const auto source = static_cast<size_t>(order[static_cast<size_t>(i)]);
      const int target = order[static_cast<size_t>(n - k + i)];
      members_[static_cast<size_t>(target)] = members_[source];
      children.push_back(target);
    }

    // Single-point crossover between consecutive pairs of copies.
    if (config_.crossover && dimension_ >= 2) {
      for (size_t i = 0; i + 1 < children.size(); i += 2) {
        const auto cut = static_cast<size_t>(1 + rng_.UniformInt(static_cast<uint64_t>(dimension_ - 1)));
        auto& a = members_[static_cast<size_t>(children[i])];
        auto& b = members_[static_cast<size_t>(children[i + 1])];
        for (size_t g = cut; g < a.size(); ++g) std::swap(a[g], b[g]);
      }
    }

    // Mutate the copies; they have no score yet.
    for (int child : children) {
      MutateGenes(members_[static_cast<size_t>(child)], config_.mutation_scale, config_.mutation_rate, rng_);
      fitness_[static_cast<size_t>(child)] = -HUGE_VAL;
      scored_[static_cast<size_t>(child)] = 0;
    }

    // The next batch: everyone, or only the copies (in index order).
    pending_.clear();
    if (config_.reevaluate_survivors) {
      for (int i = 0; i < n; ++i) pending_.push_back(i);
    } else {
      std::sort(children.begin(), children.end());
      pending_ = children;
    }
    ++generation_;
  }

  nlohmann::json Save() const override {
    nlohmann::json fitness = nlohmann::json::array();
    for (double f : fitness_) fitness.push_back(ScoreToJson(f));
    return SaveEnvelope({{"members", members_},
                         {"fitness", std::move(fitness)},
                         {"scored", scored_},
                         {"pending", pending_},
                         {"rng", rng_}});
  }

  nlohmann::json population() const override {
    nlohmann::json members = nlohmann::json::array();
    for (size_t i = 0; i < members_.size(); ++i)
      members.push_back(MemberView(members_[i], fitness_[i], scored_[i]));
    return {{"algorithm", "centralized"},
            {"generation", generation_},
            {"populations", {{{"name", "population"}, {"members", std::move(members)}}}}};
  }

  // Restores the state; throws std::exception when it is malformed or inconsistent with the config.
  void LoadState(const nlohmann::json& saved) {
    LoadProgress(saved);
    const auto& state = saved.at("state");
    const auto n = static_cast<size_t>(config_.population);
    const auto& members = state.at("members");
    const auto& fitness = state.at("fitness");
    if (!members.is_array() || members.size() != n || !fitness.is_array() || fitness.size() != n) {
      throw std::invalid_argument("state.members and state.fitness must have population entries");
    }
    for (size_t i = 0; i < n; ++i) {
      members_[i] = GenesFromJson(members[i], static_cast<size_t>(dimension_));
      fitness_[i] = ScoreFromJson(fitness[i]);
    }
    scored_ = state.at("scored").get<std::vector<int>>();
    pending_ = state.at("pending").get<std::vector<int>>();
    if (scored_.size() != n) throw std::invalid_argument("state.scored must have population entries");
    for (int index : pending_) {
      if (index < 0 || static_cast<size_t>(index) >= n)
        throw std::invalid_argument("state.pending out of range");
    }
    rng_ = state.at("rng").get<Rng>();
  }

 private:
  Rng rng_;
  std::vector<Genome> members_;
  std::vector<double> fitness_;
  std::vector<int> scored_;   // 1 when fitness_ holds a score, else 0
  std::vector<int> pending_;  // the members of the current batch, in Ask() order
};

}  // namespace

std::unique_ptr<Optimizer> MakeCentralized(const AlgorithmConfig& config, int dimension, uint64_t seed) {
  return std::make_unique<Centralized>(config, dimension, seed);
}

Result<std::unique_ptr<Optimizer>> LoadCentralized(const AlgorithmConfig& config, int dimension,
                                                   uint64_t seed, const nlohmann::json& saved) {
  auto optimizer = std::make_unique<Centralized>(config, dimension, seed);
  optimizer->LoadState(saved);
  return std::unique_ptr<Optimizer>(std::move(optimizer));
}

}  // namespace optim::internal
