// `handcoded` (DESIGN.md §8): the paper's hand-set controller, evaluated as given, with no search. The
// controller (8 triangle groups, amplitudes set by hand, one shared omega, a travelling wave of phases)
// belongs to the caller (sim::HandcodedGenomeToPolicy); here the algorithm asks the one reduced genome of
// its hand-set omega and wave direction (base::ReducedGenome) and is exhausted once it was told. There is
// no randomness, so the saved state is just the envelope. The grid search over the same genome, which
// earlier versions called `handcoded`, is `wave_grid` (optim/wave_grid.cc).
#include <string>
#include <utility>

#include "base/demand.h"
#include "base/reduced_genome.h"
#include "optim/algorithms.h"
#include "optim/registry.h"

namespace optim::internal {

// The parameters of `handcoded`: the hand-set values (docs/algorithms.md says how they were chosen).
struct HandcodedConfig {
  // The shared frequency: the largest whole number of rad/s whose peak rest-length speed A omega (A =
  // 0.2 l_g = 1.22 m on the default robot) stays under the 5 m/s motor limit: 4 rad/s gives 4.90 m/s.
  double omega_rad_s = 4.0;
  // The heading of the wave in the placed robot's frame: its x axis, set before any evaluation.
  double direction_rad = 0.0;
};

namespace {

const base::Fields<HandcodedConfig>& HandcodedFields() {
  static const auto* fields =
      &(*new base::Fields<HandcodedConfig>("The paper's hand-set controller, evaluated as given."))
           .Number("omega_rad_s", &HandcodedConfig::omega_rad_s, 0.0, base::kOmegaMax_rad_s, "rad/s",
                   "the frequency every triangle shares")
           .Number("direction_rad", &HandcodedConfig::direction_rad, 0.0, base::kTwoPi, "rad",
                   "the heading of the travelling wave (its rolling axis is horizontal and perpendicular "
                   "to it)");
  return *fields;
}

// What a request with a key of the grid search gets: the name of the grid search.
constexpr const char* kNowWaveGrid =
    "handcoded is now the paper's hand-set controller, evaluated as given; the grid search over its omega "
    "and wave direction is \"wave_grid\"";

class Handcoded final : public Optimizer {
 public:
  Handcoded(const AlgorithmConfig& config, const HandcodedConfig& params, int dimension, uint64_t seed,
            const Problem& problem)
      : Optimizer(config, dimension, seed, problem), params_(params) {}

  std::vector<Genome> Ask() override {
    if (exhausted()) return {};
    return {Candidate()};
  }

  void Tell(std::span<const double> scores) override {
    BASE_DEMAND(!exhausted() && scores.size() == 1);
    RecordScores(std::vector<Genome>{Candidate()}, scores);
    ++generation_;
  }

  bool exhausted() const override { return candidates_ >= 1; }

  nlohmann::json Save() const override { return SaveEnvelope(nlohmann::json::object()); }

  nlohmann::json population(MemberPage page) const override {
    PopulationPager pager(page);
    pager.Add("hand-set", exhausted() ? 0 : 1, [&](size_t) { return MemberView(Candidate(), -HUGE_VAL, 0); });
    return std::move(pager).Finish({{"algorithm", "handcoded"},
                                    {"generation", generation_},
                                    {"omega_rad_s", params_.omega_rad_s},
                                    {"direction_rad", params_.direction_rad}});
  }

  // Restores the envelope; an invalid_state Error when its counters disagree.
  Status LoadState(const nlohmann::json& saved) {
    if (Status loaded = LoadProgress(saved); !loaded) return loaded;
    if (Status counted = CheckCandidateCount(1); !counted) return counted;
    if (candidates_ > 1) return InvalidState("candidates", "more than the one hand-set candidate");
    return base::Done{};
  }

 private:
  Genome Candidate() const {
    const auto genes = base::ReducedGenome(params_.omega_rad_s, params_.direction_rad);
    return Genome(genes.begin(), genes.end());
  }

  const HandcodedConfig params_;
};

}  // namespace

const Algorithm& HandcodedAlgorithm() {
  static const auto* row = new AlgorithmRow<HandcodedConfig>({
      .name = "handcoded",
      .summary = "The paper's hand-set controller, evaluated as given with no search: 8 triangle groups "
                 "with amplitudes set by hand, one shared frequency and a travelling wave of phases.",
      .traits = {.reduced_genome = true, .exhaustive = true},
      .former_meaning = FormerMeaning{{"grid", "samples"}, "wave_grid", kNowWaveGrid},
      .fields = &HandcodedFields(),
      .population_extras = nlohmann::json::object(
          {{"omega_rad_s", {{"type", "number"}, {"description", "the hand-set angular frequency [rad/s]"}}},
           {"direction_rad", {{"type", "number"}, {"description", "the hand-set rolling direction [rad]"}}}}),
      .required_dimension = [](const HandcodedConfig&) -> std::optional<DimensionRequirement> {
        return DimensionRequirement{base::kReducedGenomeSize, "algorithm.name"};
      },
      .largest_batch = [](const HandcodedConfig&, int) -> int64_t { return 1; },
      // One candidate in one generation.
      .exhaustion = [](const HandcodedConfig&) -> std::optional<Exhaustion> {
        return Exhaustion{1, 1, "the hand-set controller is 1 candidate"};
      },
      .make = MakeOf<Handcoded, HandcodedConfig>,
      .load = LoadOf<Handcoded, HandcodedConfig>,
  });
  return *row;
}

}  // namespace optim::internal
