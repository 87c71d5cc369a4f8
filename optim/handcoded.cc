// `handcoded` (DESIGN.md §8): a grid search over the reduced genome of the paper's hand-coded controller.
// The mapping of the reduced genome to a policy (8 triangle groups, one shared omega, a travelling wave
// of phases) belongs to the caller (sim::HandcodedGenomeToPolicy); here the algorithm only walks the grid.
//
// Grid points are numbered row-major (the first axis varies slowest); point p has, on axis a with r_a
// values, index i_a and gene (i_a + 0.5) / r_a. Each generation asks the next `samples` points after the
// c told so far, [c, c + samples) (the last batch may be shorter; a truncated Tell leaves the rest to
// the next generation); the algorithm is exhausted when every point was asked once. There is
// no randomness, so the saved state is just the envelope.
#include <algorithm>
#include <stdexcept>
#include <utility>

#include "optim/algorithms.h"
#include "optim/json_util.h"

namespace optim::internal {
namespace {

class Handcoded final : public Optimizer {
 public:
  Handcoded(const AlgorithmConfig& config, int dimension, uint64_t seed, const Problem& problem)
      : Optimizer(config, dimension, seed, problem) {
    total_points_ = 1;
    for (int r : config_.grid) total_points_ *= r;
  }

  std::vector<Genome> Ask() override {
    std::vector<Genome> batch;
    const int64_t first = candidates_;
    const int64_t end = std::min<int64_t>(total_points_, first + config_.samples);
    for (int64_t p = first; p < end; ++p) batch.push_back(GridPoint(p));
    return batch;
  }

  void Tell(std::span<const double> scores) override {
    const std::vector<Genome> batch = Ask();
    OPTIM_DEMAND(scores.size() <= batch.size());
    if (scores.empty()) return;
    RecordScores(batch, scores);
    ++generation_;
  }

  bool exhausted() const override { return candidates_ >= total_points_; }

  nlohmann::json Save() const override { return SaveEnvelope(nlohmann::json::object()); }

  nlohmann::json population() const override {
    nlohmann::json members = nlohmann::json::array();
    const int64_t first = candidates_;
    const int64_t end = std::min<int64_t>(total_points_, first + config_.samples);
    for (int64_t p = first; p < end; ++p) members.push_back(MemberView(GridPoint(p), -HUGE_VAL, 0));
    return {{"algorithm", "handcoded"},
            {"generation", generation_},
            {"grid", config_.grid},
            {"points_total", total_points_},
            {"points_asked", std::min<int64_t>(total_points_, first)},
            {"populations", {{{"name", "grid batch"}, {"members", std::move(members)}}}}};
  }

  // Restores the envelope; throws std::invalid_argument when its counters disagree.
  void LoadState(const nlohmann::json& saved) {
    LoadProgress(saved);
    CheckCandidateCount(config_.samples);
    if (candidates_ > total_points_) throw std::invalid_argument("more candidates than grid points");
  }

 private:
  // The genes of grid point p (row-major, cell midpoints).
  Genome GridPoint(int64_t p) const {
    Genome genome(config_.grid.size());
    for (size_t a = genome.size(); a-- > 0;) {
      const int r = config_.grid[a];
      genome[a] = (static_cast<double>(p % r) + 0.5) / r;
      p /= r;
    }
    return genome;
  }

  int64_t total_points_ = 0;
};

}  // namespace

std::unique_ptr<Optimizer> MakeHandcoded(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                         const Problem& problem) {
  return std::make_unique<Handcoded>(config, dimension, seed, problem);
}

Result<std::unique_ptr<Optimizer>> LoadHandcoded(const AlgorithmConfig& config, int dimension, uint64_t seed,
                                                 const Problem& problem, const nlohmann::json& saved) {
  auto optimizer = std::make_unique<Handcoded>(config, dimension, seed, problem);
  optimizer->LoadState(saved);
  return std::unique_ptr<Optimizer>(std::move(optimizer));
}

}  // namespace optim::internal
