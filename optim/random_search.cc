// `random` (DESIGN.md §8): uniform random genomes, the best kept; a sanity floor for the others.
//
// Generation g's batch is drawn from a generator seeded with DerivedSeed(kRandomDomain, seed, g), so the
// batch is a pure function of (seed, generation) and the saved state is just the envelope.
#include <utility>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"

namespace optim::internal {

// The parameters of `random`.
struct RandomConfig {
  int samples = 50;  // genomes per generation
};

namespace {

const base::Fields<RandomConfig>& RandomFields() {
  static const auto* fields =
      &(*new base::Fields<RandomConfig>("Uniform random genomes, the best kept."))
           .Integer("samples", &RandomConfig::samples, 1, kMaxSamples, "", "genomes drawn per generation");
  return *fields;
}

class RandomSearch final : public Optimizer {
 public:
  RandomSearch(const AlgorithmConfig& config, const RandomConfig& params, int dimension, uint64_t seed,
               const Problem& problem)
      : Optimizer(config, dimension, seed, problem), params_(params) {}

  std::vector<Genome> Ask() override {
    Rng rng(DerivedSeed(kRandomDomain, seed_, static_cast<uint64_t>(generation_)));
    std::vector<Genome> batch;
    batch.reserve(static_cast<size_t>(params_.samples));
    for (int i = 0; i < params_.samples; ++i) batch.push_back(UniformGenome(dimension_, rng));
    return batch;
  }

  void Tell(std::span<const double> scores) override {
    BASE_DEMAND(!scores.empty() && scores.size() <= static_cast<size_t>(params_.samples));
    const std::vector<Genome> batch = Ask();
    RecordScores(batch, scores);
    ++generation_;
  }

  nlohmann::json Save() const override { return SaveEnvelope(nlohmann::json::object()); }

  nlohmann::json population(MemberPage page) const override {
    // The batch of the current generation, not yet scored: drawn in order, so every genome before the
    // page is drawn too.
    Rng rng(DerivedSeed(kRandomDomain, seed_, static_cast<uint64_t>(generation_)));
    size_t drawn = 0;
    Genome genome;
    PopulationPager pager(page);
    pager.Add("batch", static_cast<size_t>(params_.samples), [&](size_t i) {
      for (; drawn <= i; ++drawn) genome = UniformGenome(dimension_, rng);
      return MemberView(genome, -HUGE_VAL, 0);
    });
    return std::move(pager).Finish({{"algorithm", "random"}, {"generation", generation_}});
  }

  // Restores the envelope; an invalid_state Error when its counters disagree.
  Status LoadState(const nlohmann::json& saved) {
    if (Status loaded = LoadProgress(saved); !loaded) return loaded;
    return CheckCandidateCount(params_.samples);
  }

 private:
  const RandomConfig params_;
};

}  // namespace

const Algorithm& RandomSearchAlgorithm() {
  static const auto* row = new AlgorithmRow<RandomConfig>({
      .name = "random",
      .summary = "Uniform random genomes, the best kept: a sanity floor for the others.",
      .fields = &RandomFields(),
      .largest_batch = [](const RandomConfig& p, int) -> int64_t { return p.samples; },
      .check_dimension =
          [](const RandomConfig& p, int dimension) {
            return CheckGenesInFlight(p.samples, dimension, "algorithm.samples");
          },
      .make = MakeOf<RandomSearch, RandomConfig>,
      .load = LoadOf<RandomSearch, RandomConfig>,
  });
  return *row;
}

}  // namespace optim::internal
