// The one place that joins a job spec, an optimiser and the simulator: spec -> optimiser -> objective,
// one generation at a time. Shared by the daemon's runner and `tensegrity optimize`.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <vector>

#include "server/problem.h"
#include "server/spec.h"
#include "sim/error.h"
#include "sim/evaluate.h"

namespace server {

// optim's validation of the "algorithm" and "budget" blocks, returning them with every default filled
// in. Errors name the field ("algorithm.samples"); an algorithm whose genome size does not fit the
// robot (ccea agents x genes_per_agent != 96, a handcoded grid of other than 2 axes) is refused too.
sim::Result<nlohmann::json> NormaliseAlgorithm(const nlohmann::json& algorithm);
sim::Result<nlohmann::json> NormaliseBudget(const nlohmann::json& budget);

class EvaluationPoolImpl;

// The evaluation threads shared by every job of a process. Thread safety: basic (batches from several
// jobs may run at once).
class EvaluationPool {
 public:
  // `threads` 0 means all cores.
  explicit EvaluationPool(int threads);
  ~EvaluationPool();
  int size() const;
  // Runs fn(0..count-1) on the pool threads and returns when every call has ended; the first exception
  // of fn (lowest index) is rethrown on the calling thread.
  void ParallelFor(size_t count, const std::function<void(size_t)>& fn);
  EvaluationPoolImpl& impl() { return *impl_; }

 private:
  std::unique_ptr<EvaluationPoolImpl> impl_;
};

std::unique_ptr<EvaluationPool> MakeEvaluationPool(int threads);

// Called after every evaluation with its wall time (metrics). Must be thread-safe.
using ObserveEvaluationFn = std::function<void(double seconds)>;

// What one generation produced, ready for Store::CommitGeneration (the runner) or for printing (the CLI).
struct GenerationResult {
  int64_t generation = 0;     // 1 and up (the history's numbering)
  int64_t evaluations = 0;    // cumulative simulated episodes, repeats included
  int64_t reevaluations = 0;  // cumulative episodes re-evaluating new bests (noisy conditions)
  double best_m = 0, best_so_far_m = 0, mean_m = 0, median_m = 0, worst_m = 0;
  double wall_s = 0;
  nlohmann::json checkpoint;  // the optimiser's Save() after this generation
  // The run's reported best policy when it improved in this generation (under noise ranked by its
  // re-evaluated mean, with a "reevaluation" block): the policy JSON of §12 without id/job_id/created_at.
  std::optional<nlohmann::json> best_policy;
  // This generation's evaluations for NLopt replay (empty for the other algorithms).
  struct Row {
    int64_t idx = 0;
    std::vector<double> genome;
    double score = 0;
    uint64_t seed = 0;
  };
  std::vector<Row> evaluation_rows;
  std::optional<double> best_fitness_m;  // the reported best (re-evaluated mean under noise)
  std::optional<double> eta_s;           // remaining wall time at this generation's pace
};

class JobRunImpl;

// One optimisation run of a spec, driven one generation at a time. Thread safety: none (one thread drives
// it; its evaluations run on the shared pool).
class JobRun {
 public:
  // Builds the optimiser from the spec, or loads it from `checkpoint` (a Save() of an earlier run of
  // the same spec). `cache` is shared between jobs and may be null. When `stop` is requested, the batch in
  // progress ends early and Step returns an error: the generation is abandoned.
  static Expected<std::unique_ptr<JobRun>> Create(const JobSpec& spec, EvaluationPool& pool,
                                                  sim::SettledCache* cache,
                                                  const std::optional<nlohmann::json>& checkpoint,
                                                  std::stop_token stop, ObserveEvaluationFn observe);
  ~JobRun();

  // Whether the budget is spent (or the algorithm has nothing more to ask).
  bool Done() const;
  // Runs the next generation (the last one of an evaluations budget cut to fit). Under a noisy condition
  // every candidate that beats the best draw so far is re-evaluated on `reeval` fresh seeds and the best
  // is reported by that mean (docs/algorithms.md). Errors: 503 "stopped" when `stop`
  // was raised (nothing of the generation is kept); 500 when the optimiser fails.
  Expected<GenerationResult> Step();
  // Replaces the budget (POST /v1/jobs/{id}/extend while running); `budget` is normalised.
  void UpdateBudget(const nlohmann::json& budget);
  int64_t generation() const;
  int64_t evaluations() const;

 private:
  explicit JobRun(std::unique_ptr<JobRunImpl> impl);
  std::unique_ptr<JobRunImpl> impl_;
};

// The population(s) in a saved optimiser state, for GET /v1/jobs/{id}/population.
nlohmann::json PopulationFromCheckpoint(const nlohmann::json& checkpoint);

// Evaluates seeds `indices` (into spec.seeds) of an evaluation job on the pool: the evaluation JSON of
// §12 for each, in the order of `indices`. Errors: 503 "stopped" when `stop` was raised (nothing of the
// chunk is kept); 500 when the stored policy is invalid. An exception of an evaluation is rethrown on the
// calling thread.
Expected<std::vector<nlohmann::json>> EvaluateSeeds(const EvaluationSpec& spec,
                                                    std::span<const int64_t> indices, EvaluationPool& pool,
                                                    sim::SettledCache* cache, std::stop_token stop,
                                                    ObserveEvaluationFn observe);

// Progress of a local run, after each generation.
struct LocalProgress {
  int64_t generation = 0;
  int64_t evaluations = 0;
  std::optional<double> best_so_far_m;
  std::optional<double> eta_s;
};

// Runs a job in this process (`tensegrity optimize`): {"best": policy, "history": [rows]} with the rows
// of DESIGN.md §12. The same generations, seeds and results as the daemon's runner.
Expected<nlohmann::json> RunJobLocally(const JobSpec& spec, int threads,
                                       const std::function<void(const LocalProgress&)>& progress);

}  // namespace server
