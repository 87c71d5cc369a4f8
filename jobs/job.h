// The one place that joins a job spec, an optimiser and the simulator: spec -> optimiser -> objective,
// one generation at a time (optim::RunGeneration), into the typed result the store commits. Shared by the
// daemon's runner and `tensegrity optimize`.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <vector>

#include "base/history.h"
#include "jobs/error.h"
#include "jobs/spec.h"
#include "jobs/task.h"
#include "optim/driver.h"
#include "optim/optimizer.h"
#include "sim/error.h"
#include "sim/evaluate.h"
#include "store/records.h"

namespace jobs {

// The genome size of an algorithm searching policies of `kind`: the hand-coded controller's 2 genes for
// the algorithms that search it (handcoded, wave_grid), else the family's layout (sim/controller.h).
int GenomeSize(const optim::AlgorithmConfig& config, sim::PolicyKind kind);

// The problem, if any, with an algorithm whose genome does not fit the controller family (ccea agents x
// genes_per_agent != the family's genes, a wave_grid grid of other than 2 axes; a reduced-genome
// algorithm asked for another family than the sinusoid), naming the field.
std::optional<base::FieldError> CheckGenomeFits(const optim::AlgorithmConfig& config, sim::PolicyKind kind);

// What the optimiser of job `spec` knows of its simulated objective: noisy when two evaluations of one
// policy can differ (sim::Stochastic: e.g. noise, start jitter, obstacles without a layout_seed, or a goal
// drawn per episode), the controller family's periodic genes, and the objective block.
optim::Problem SimProblem(const JobSpec& spec);

// What every training episode of job `spec` depends on besides its genome and seed: its robot,
// condition, episode, task and how a genome becomes a policy.
TaskSetup JobTaskSetup(const JobSpec& spec);

// Called after every evaluation with its wall time and the MPI rank that ran it (0 without MPI) (metrics).
// Must be thread-safe.
using ObserveEvaluationFn = std::function<void(double seconds, int rank)>;

class EpisodePoolImpl;

// The threads that run the episodes of every job of a process. Thread safety: basic (batches from
// several jobs may run at once).
class EpisodePool {
 public:
  // `threads` 0 means all cores. With a `remote` evaluator (an MPI job's rank 0, docs/mpi.md) every
  // episode runs as a task on the evaluator ranks instead, and the pool has remote->slots() threads,
  // each waiting for one task's outcome (the order and seeds of the tasks, hence the results, are the
  // same).
  explicit EpisodePool(int threads, std::shared_ptr<RemoteEvaluator> remote = nullptr);
  ~EpisodePool();
  int size() const;
  // Runs fn(0..count-1) on the pool threads and returns when every call has ended; the first exception
  // of fn (lowest index) is rethrown on the calling thread.
  void ParallelFor(size_t count, const std::function<void(size_t)>& fn);
  // The set-up's wire form when episodes travel to the remote evaluator (empty without one).
  EncodedSetup Encode(const TaskSetup& setup) const;
  // Runs one episode of `setup` (its wire form `encoded`), on the remote evaluator when there is one,
  // else on the calling thread, and observes its wall time: none when it was stopped. Throws
  // std::runtime_error when the task could not run (caught by ParallelFor or optim's batch evaluator).
  std::optional<sim::Evaluation> RunEpisode(const TaskSetup& setup, const EncodedSetup& encoded,
                                            std::span<const double> genome, uint64_t seed,
                                            sim::SettledCache* cache, std::stop_token stop,
                                            const ObserveEvaluationFn& observe);
  // optim's thread pool under it, for optim's batch evaluator.
  optim::ThreadPool& threads();

 private:
  std::unique_ptr<EpisodePoolImpl> impl_;
};

std::unique_ptr<EpisodePool> MakeEpisodePool(int threads, std::shared_ptr<RemoteEvaluator> remote = nullptr);

// One optimisation run of a spec, driven one generation at a time. Thread safety: none (one thread drives
// it; its evaluations run on the shared pool).
class JobRunImpl;

class JobRun {
 public:
  // Builds the optimiser from the spec, or loads it from `checkpoint` (a Save() of an earlier run of
  // the same spec) and `evaluations` (the evaluations of that run's generations up to the checkpoint's,
  // in order, for an algorithm that replays them: nlopt; ignored by the others). `cache` is shared
  // between jobs and may be null. When `stop` is requested, the batch in progress ends early and Run
  // returns kStopped: the generation is abandoned.
  static Result<std::unique_ptr<JobRun>> Create(const JobSpec& spec, EpisodePool& pool,
                                                sim::SettledCache* cache,
                                                const std::optional<nlohmann::json>& checkpoint,
                                                std::span<const base::EvaluationRecord> evaluations,
                                                std::stop_token stop, ObserveEvaluationFn observe);
  ~JobRun();

  // Whether the budget is spent (or the algorithm has nothing more to ask).
  bool Done() const;
  // Runs generations until Done(), through the one generation loop (optim::RunGenerations, which the
  // optimiser tests run too; the last generation of an evaluations budget is cut to fit). Each
  // generation's commit goes to `on_commit`, everything it produced as Store::CommitGeneration takes it:
  // its history row (generation numbered from 1), the optimiser's checkpoint after it, the best policy
  // when the reported best improved, its evaluations (nlopt), the reported best and the eta. Under a
  // noisy condition every candidate that beats the best draw so far is re-evaluated on `reeval` fresh
  // seeds and the best is reported by that mean (docs/algorithms.md). Before the first and after every
  // generation, `safe_point` (if any) may UpdateBudget, which the next generation reads. Either callback
  // returns false to stop. Returns true when the run got to Done(), false when a callback stopped it.
  // Errors: kStopped when `stop` was raised (nothing of the generation in progress is kept);
  // kEvaluationFailed, kOptimizerFailed.
  Result<bool> Run(const std::function<bool(store::GenerationCommit&&)>& on_commit,
                   const std::function<bool()>& safe_point = {});
  // Replaces the budget (POST /v1/jobs/{id}/extend while running).
  void UpdateBudget(const optim::Budget& budget);
  int64_t generation() const;
  int64_t evaluations() const;

 private:
  explicit JobRun(std::unique_ptr<JobRunImpl> impl);
  // What one generation produced, as Store::CommitGeneration takes it.
  store::GenerationCommit CommitOf(optim::GenerationOutcome generation);
  std::unique_ptr<JobRunImpl> impl_;
};

// The population(s) in a saved optimiser state (with the evaluations it replays, as JobRun::Create takes
// them), for GET /v1/jobs/{id}/population.
nlohmann::json PopulationFromCheckpoint(const nlohmann::json& checkpoint,
                                        std::span<const base::EvaluationRecord> evaluations,
                                        optim::MemberPage page = {});

// Evaluates episodes `indices` (k in [0, spec.EpisodeCount()): level k / seeds, seed k % seeds) of an
// evaluation job on the pool: the evaluation JSON of §12 for each, with its "fitness_m" under the spec's
// task (sim::TaskFitness_m), in the order of `indices`. Errors:
// kStopped when `stop` was raised (nothing of the chunk is kept); kInvalidSpec when the stored policy is
// invalid. An exception of an evaluation is rethrown on the calling thread.
Result<std::vector<nlohmann::json>> EvaluateSeeds(const EvaluationSpec& spec,
                                                  std::span<const int64_t> indices, EpisodePool& pool,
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
// of DESIGN.md §12, the best with its held-out "test" (test_fitness.h) unless spec.test disables it. The
// same generations, seeds and results as the daemon's runner (JobRun::Run, and its completion).
Result<nlohmann::json> RunJobLocally(const JobSpec& spec, int threads,
                                     const std::function<void(const LocalProgress&)>& progress);

}  // namespace jobs
