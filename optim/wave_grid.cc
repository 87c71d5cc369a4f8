// `wave_grid` (DESIGN.md §8): a grid search over the reduced genome of the paper's hand-coded controller
// (a structured low-dimensional search; `handcoded` evaluates the hand-set point alone). The mapping of the
// reduced genome to a policy (8 triangle groups, one shared omega, a travelling wave of phases) belongs to
// the caller (sim::HandcodedGenomeToPolicy); here the algorithm only walks the grid.
//
// Grid points are numbered row-major (the first axis varies slowest); point p has, on axis a with r_a
// values, index i_a and gene (i_a + 0.5) / r_a. Each generation asks the next `samples` points after the
// c told so far, [c, c + samples) (the last batch may be shorter; a truncated Tell leaves the rest to
// the next generation); the algorithm is exhausted when every point was asked once. There is
// no randomness, so the saved state is just the envelope.
#include <algorithm>
#include <string>
#include <utility>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"

namespace optim::internal {

// The parameters of `wave_grid`.
struct WaveGridConfig {
  // Grid resolution per reduced-genome axis (the default: 16 omega values x 8 wave directions); the
  // reduced genome has grid.size() genes.
  std::vector<int> grid = {16, 8};
  int samples = 16;  // grid points per generation
};

namespace {

// The largest resolution of one grid axis.
constexpr int kMaxGridResolution = 10000;

// Reads `grid`: 1 to kMaxGridAxes integers in [1, kMaxGridResolution], at most kMaxGridPoints points.
void ReadGrid(const nlohmann::json& v, const std::string& path, WaveGridConfig& out,
              base::FieldErrors& errors) {
  if (!v.is_array() || v.empty() || v.size() > static_cast<size_t>(kMaxGridAxes)) {
    return errors.Add(path, "must be an array of 1 to " + std::to_string(kMaxGridAxes) + " integers");
  }
  std::vector<int> axes;
  int64_t points = 1;
  for (size_t i = 0; i < v.size(); ++i) {
    const auto r = base::Fields<WaveGridConfig>::ReadInteger(v[i], path + "[" + std::to_string(i) + "]", 1,
                                                             kMaxGridResolution, errors);
    if (!r) return;
    axes.push_back(static_cast<int>(*r));
    points *= *r;
  }
  if (points > kMaxGridPoints) {
    return errors.Add(
        path, "has " + std::to_string(points) + " points, more than " + std::to_string(kMaxGridPoints));
  }
  out.grid = std::move(axes);
}

const base::Fields<WaveGridConfig>& WaveGridFields() {
  static const auto* fields = [] {
    auto* f =
        new base::Fields<WaveGridConfig>("A grid search over the hand-coded controller's reduced genome.");
    const std::string range = "1 to " + std::to_string(kMaxGridAxes) + " axes, each [1, " +
                              std::to_string(kMaxGridResolution) + "], at most " +
                              std::to_string(kMaxGridPoints) + " points";
    f->Custom(
         "grid", "array", range.c_str(),
         {{"type", "array"},
          {"minItems", 1},
          {"maxItems", kMaxGridAxes},
          {"items", {{"type", "integer"}, {"minimum", 1}, {"maximum", kMaxGridResolution}}}},
         ReadGrid, [](const WaveGridConfig& p) { return nlohmann::json(p.grid); }, "",
         "values per reduced-genome axis (omega, wave direction); point i of an axis of r values sits at "
         "(i + 0.5) / r")
        .Integer("samples", &WaveGridConfig::samples, 1, kMaxSamples, "",
                 "grid points evaluated per generation");
    return f;
  }();
  return *fields;
}

class WaveGrid final : public Optimizer {
 public:
  WaveGrid(const AlgorithmConfig& config, const WaveGridConfig& params, int dimension, uint64_t seed,
           const Problem& problem)
      : Optimizer(config, dimension, seed, problem), params_(params) {
    total_points_ = 1;
    for (int r : params_.grid) total_points_ *= r;
  }

  std::vector<Genome> Ask() override {
    std::vector<Genome> batch;
    const int64_t first = candidates_;
    const int64_t end = std::min<int64_t>(total_points_, first + params_.samples);
    for (int64_t p = first; p < end; ++p) batch.push_back(GridPoint(p));
    return batch;
  }

  void Tell(std::span<const double> scores) override {
    const std::vector<Genome> batch = Ask();
    BASE_DEMAND(scores.size() <= batch.size());
    if (scores.empty()) return;
    RecordScores(batch, scores);
    ++generation_;
  }

  bool exhausted() const override { return candidates_ >= total_points_; }

  nlohmann::json Save() const override { return SaveEnvelope(nlohmann::json::object()); }

  nlohmann::json population(MemberPage page) const override {
    const int64_t first = candidates_;
    const int64_t end = std::min<int64_t>(total_points_, first + params_.samples);
    PopulationPager pager(page);
    pager.Add("grid batch", static_cast<size_t>(std::max<int64_t>(end - first, 0)),
              [&](size_t i) { return MemberView(GridPoint(first + static_cast<int64_t>(i)), -HUGE_VAL, 0); });
    return std::move(pager).Finish({{"algorithm", "wave_grid"},
                                    {"generation", generation_},
                                    {"grid", params_.grid},
                                    {"points_total", total_points_},
                                    {"points_asked", std::min<int64_t>(total_points_, first)}});
  }

  // Restores the envelope; an invalid_state Error when its counters disagree.
  Status LoadState(const nlohmann::json& saved) {
    if (Status loaded = LoadProgress(saved); !loaded) return loaded;
    if (Status counted = CheckCandidateCount(params_.samples); !counted) return counted;
    if (candidates_ > total_points_) return InvalidState("candidates", "more candidates than grid points");
    return base::Done{};
  }

 private:
  // The genes of grid point p (row-major, cell midpoints).
  Genome GridPoint(int64_t p) const {
    Genome genome(params_.grid.size());
    for (size_t a = genome.size(); a-- > 0;) {
      const int r = params_.grid[a];
      genome[a] = (static_cast<double>(p % r) + 0.5) / r;
      p /= r;
    }
    return genome;
  }

  const WaveGridConfig params_;
  int64_t total_points_ = 0;
};

}  // namespace

const Algorithm& WaveGridAlgorithm() {
  static const auto* row = new AlgorithmRow<WaveGridConfig>({
      .name = "wave_grid",
      .summary = "A grid search over the reduced genome (omega, wave direction) of the paper's hand-coded "
                 "controller: a structured low-dimensional search.",
      .traits = {.reduced_genome = true, .exhaustive = true},
      .fields = &WaveGridFields(),
      .population_extras = nlohmann::json::object(
          {{"grid",
            {{"type", "array"},
             {"items", {{"type", "integer"}}},
             {"description", "the grid's points per axis"}}},
           {"points_total", {{"type", "integer"}, {"minimum", 0}, {"description", "the grid's points"}}},
           {"points_asked",
            {{"type", "integer"}, {"minimum", 0}, {"description", "the points asked so far"}}}}),
      .required_dimension = [](const WaveGridConfig& p) -> std::optional<DimensionRequirement> {
        return DimensionRequirement{static_cast<int>(p.grid.size()), "algorithm.grid"};
      },
      .largest_batch = [](const WaveGridConfig& p, int) -> int64_t { return p.samples; },
      // The grid is walked once, `samples` points a generation.
      .exhaustion = [](const WaveGridConfig& p) -> std::optional<Exhaustion> {
        int64_t points = 1;
        std::string axes;
        for (int r : p.grid) {
          points *= r;
          axes += (axes.empty() ? "" : ", ") + std::to_string(r);
        }
        return Exhaustion{
            points, (points + p.samples - 1) / p.samples,
            "the grid [" + axes + "] has " + std::to_string(points) + " point" + (points == 1 ? "" : "s")};
      },
      .make = MakeOf<WaveGrid, WaveGridConfig>,
      .load = LoadOf<WaveGrid, WaveGridConfig>,
  });
  return *row;
}

}  // namespace optim::internal
