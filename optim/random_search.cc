// `random` (DESIGN.md §8): uniform random genomes, the best kept; a sanity floor for the others.
//
// Generation g's batch is drawn from a generator seeded with DerivedSeed(kRandomDomain, seed, g), so the
// batch is a pure function of (seed, generation) and the saved state is just the envelope.
#include <stdexcept>
#include <utility>

#include "optim/algorithms.h"
#include "optim/json_util.h"

namespace optim::internal {
namespace {

class RandomSearch final : public Optimizer {
 public:
  RandomSearch(const AlgorithmConfig& config, int dimension, uint64_t seed, const Problem& problem)
      : Optimizer(config, dimension, seed, problem) {}

  std::vector<Genome> Ask() override {
    Rng rng(DerivedSeed(kRandomDomain, seed_, static_cast<uint64_t>(generation_)));
    std::vector<Genome> batch;
    batch.reserve(static_cast<size_t>(config_.samples));
    for (int i = 0; i < config_.samples; ++i) batch.push_back(UniformGenome(dimension_, rng));
    return batch;
  }

  void Tell(std::span<const double> scores) override {
    OPTIM_DEMAND(!scores.empty() && scores.size() <= static_cast<size_t>(config_.samples));
    const std::vector<Genome> batch = Ask();
    RecordScores(batch, scores);
    ++generation_;
  }

  nlohmann::json Save() const override { return SaveEnvelope(nlohmann::json::object()); }

  nlohmann::json population() const override {
    // The batch of the current generation, not yet scored.
    Rng rng(DerivedSeed(kRandomDomain, seed_, static_cast<uint64_t>(generation_)));
    nlohmann::json members = nlohmann::json::array();
    for (int i = 0; i < config_.samples; ++i) {
      members.push_back(MemberView(UniformGenome(dimension_, rng), -HUGE_VAL, 0));
    }
    return {{"algorithm", "random"},
            {"generation", generation_},
            {"populations", {{{"name", "batch"}, {"members", std::move(members)}}}}};
  }

  // Restores the envelope; throws std::invalid_argument when its counters disagree.
  void LoadState(const nlohmann::json& saved) {
    LoadProgress(saved);
    CheckCandidateCount(config_.samples);
  }
};

}  // namespace

std::unique_ptr<Optimizer> MakeRandomSearch(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                            const Problem& problem) {
  return std::make_unique<RandomSearch>(config, dimension, seed, problem);
}

Result<std::unique_ptr<Optimizer>> LoadRandomSearch(const AlgorithmConfig& config, int dimension,
                                                    uint64_t seed, const Problem& problem,
                                                    const nlohmann::json& saved) {
  auto optimizer = std::make_unique<RandomSearch>(config, dimension, seed, problem);
  optimizer->LoadState(saved);
  return std::unique_ptr<Optimizer>(std::move(optimizer));
}

}  // namespace optim::internal
