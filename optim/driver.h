// The generation loop shared by the CLI (`tensegrity optimize`) and the daemon's job runner: Ask ->
// EvaluateBatch -> Tell -> statistics -> callback, until the budget is spent, the algorithm is
// exhausted, the callback asks to stop, or the run is cancelled.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <stop_token>

#include "optim/config.h"
#include "optim/error.h"
#include "optim/evaluator.h"
#include "optim/optimizer.h"

namespace optim {

// One row of a job's history (DESIGN.md §12). Scores are in the objective's unit (metres for the robot).
// Non-finite values appear as null in JSON.
struct GenerationStats {
  // The generation this row describes (0-based), the episodes told after it (cumulative, repeats
  // included) and the episodes spent on re-evaluating new bests (cumulative; noisy problems only).
  int64_t generation = 0;
  int64_t evaluations = 0;
  int64_t reevaluations = 0;
  // This generation's best, mean, median (mean of the middle two for an even count) and worst score.
  double best_m = 0.0;
  double mean_m = 0.0;
  double median_m = 0.0;
  double worst_m = 0.0;
  // The reported best after this generation (Optimizer::reported_best: under noise its re-evaluated
  // mean, else the best score told).
  double best_so_far_m = 0.0;
  // Wall-clock seconds the generation took (the only field that is not deterministic).
  double wall_s = 0.0;
};

// {"generation", "evaluations", "reevaluations", "best_m", "best_so_far_m", "mean_m", "median_m",
// "worst_m", "wall_s"}.
void to_json(nlohmann::json& j, const GenerationStats& stats);

// Statistics of one generation's scores (NaN counts as -infinity); wall_s and reevaluations are left 0.
// The mean is summed in order. Precondition: scores is not empty.
GenerationStats ComputeStats(int64_t generation, int64_t evaluations, std::span<const double> scores,
                             double best_so_far_m);
// The same with the optimiser's counters (evaluations, reevaluations) and reported best after the
// generation.
GenerationStats ComputeStats(int64_t generation, const Optimizer& optimizer, std::span<const double> scores);

// One batch of the generation in progress, as RunBatch evaluated it.
struct BatchOutcome {
  int64_t generation = 0;       // the generation the batch belongs to (before Tell)
  int64_t offset = 0;           // its position in the generation (batch_offset() at Ask)
  std::vector<Genome> genomes;  // the genomes evaluated: Ask(), or its prefix when the budget cut it
  std::vector<double> scores;   // their scores (means of `repeats`)
};

// One step of every run: settles a pending re-evaluation first (a state saved between Tell and its
// re-evaluation), then Ask, cut to optimizer.CandidatesLeft(budget) candidates, EvaluateBatch with seeds
// EvaluationSeed(job_seed, generation, (offset + j) * repeats + r), Tell, and when that Tell found a new
// best under noise, Reevaluate it (`reeval` seeds of its stream) and TellReevaluation. An empty
// `genomes` means the optimiser asked for nothing (or the budget allows nothing). Errors as
// EvaluateBatch ("cancelled", "objective_failed"); after "cancelled" the optimiser holds the state of
// its last Tell or TellReevaluation.
Result<BatchOutcome> RunBatch(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                              uint64_t job_seed, const Budget& budget, std::stop_token stop = {});

// Called after every completed generation (after Tell, so optimizer.Save() is the checkpoint of that
// generation). Return false to stop the run.
using GenerationCallback = std::function<bool(const GenerationStats& stats)>;

// Why RunGenerations returned normally.
enum class StopReason {
  kBudget,     // the budget is spent
  kExhausted,  // the algorithm has nothing more to ask (handcoded grid done)
  kCallback,   // the callback returned false
};

// What a run did.
struct RunOutcome {
  StopReason reason = StopReason::kBudget;
  // Generations completed by this call.
  int64_t generations_run = 0;
};

// Runs `optimizer` from its current state until optimizer.Done(budget) or the callback stops it, one
// RunBatch at a time (so an evaluations budget is never overshot: the last batch is cut to fit), so the
// history is bit-identical for any thread count and for a run resumed from
// any Save() taken in the callback. For nlopt a generation is told one point at a time; the callback
// runs when a block of `samples` evaluations is complete (evaluations past the last complete block, with
// an evaluations budget that is not a multiple of `samples`, are told but get no row). `on_generation`
// may be empty. Errors: "cancelled" (stop requested; the
// optimizer keeps the state of its last Tell, so a checkpoint taken in the last callback stays valid),
// "objective_failed", or the optimizer's failure().
Result<RunOutcome> RunGenerations(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                                  uint64_t job_seed, const Budget& budget,
                                  const GenerationCallback& on_generation, std::stop_token stop = {});

}  // namespace optim
