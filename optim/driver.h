// The generation step and the generation loop of every run: RunGeneration (Ask -> EvaluateBatch -> Tell,
// batch after batch until the generation is complete, then its statistics), and RunGenerations, the one
// loop over it, which the daemon's job runner and `tensegrity optimize` run (jobs/job.cc, JobRun::Run,
// committing each generation in its callback) and so do the tests.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stop_token>

#include "base/history.h"
#include "optim/config.h"
#include "optim/error.h"
#include "optim/evaluator.h"
#include "optim/optimizer.h"

namespace optim {

// One row of a job's history, numbered from 1 (base/history.h; its JSON and CSV writers are there).
using base::EvaluationRecord;
using base::GenerationStats;

// Statistics of one generation's scores (NaN counts as -infinity); wall_s and reevaluations are left 0.
// `generation` is the row's number (from 1).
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
// CandidateEpisodeSeed(objective, job_seed, generation, offset + j, r), Tell, and when that Tell found a new
// best under noise, Reevaluate it (`reeval` seeds of its stream) and TellReevaluation. An empty
// `genomes` means the optimiser asked for nothing (or the budget allows nothing). Errors as
// EvaluateBatch ("cancelled", "objective_failed"); after "cancelled" the optimiser holds the state of
// its last Tell or TellReevaluation.
Result<BatchOutcome> RunBatch(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                              uint64_t job_seed, const Budget& budget, std::stop_token stop = {});

// What one generation produced.
struct GenerationOutcome {
  // Its history row (generation numbered from 1, wall_s the time of its batches).
  GenerationStats stats;
  // Its evaluations in order, when the optimiser replays them on Load (Optimizer::replays_evaluations,
  // nlopt): the caller stores them and gives them back to Load. Empty for the other algorithms.
  std::vector<EvaluationRecord> evaluations;
};

// Runs the next generation of `optimizer`: RunBatch after RunBatch until the optimiser's generation()
// advances or optimizer.Done(budget) (one batch for the batch algorithms, `samples` single points for
// nlopt; the last generation of an evaluations budget is cut to fit and still gets its row). Returns no
// outcome when the optimiser asked for nothing (exhausted). Errors: "cancelled" (stop requested; the
// generation is abandoned and the optimiser holds the state of its last Tell), "objective_failed", or
// the optimiser's failure(). Precondition: !optimizer.Done(budget).
Result<std::optional<GenerationOutcome>> RunGeneration(Optimizer& optimizer, ThreadPool& pool,
                                                       const Objective& objective, uint64_t job_seed,
                                                       const Budget& budget, std::stop_token stop = {});

// Called after every completed generation (after Tell, so optimizer.Save() is the checkpoint of that
// generation). Return false to stop the run.
using GenerationCallback = std::function<bool(const GenerationOutcome& generation)>;

// Why RunGenerations returned normally.
enum class StopReason {
  kBudget,     // the budget is spent
  kExhausted,  // the algorithm has nothing more to ask (a wave_grid grid done)
  kCallback,   // the callback returned false
};

// What a run did.
struct RunOutcome {
  StopReason reason = StopReason::kBudget;
  // Generations completed by this call.
  int64_t generations_run = 0;
};

// Runs `optimizer` from its current state until optimizer.Done(budget) or the callback stops it, one
// RunGeneration at a time (so an evaluations budget is never overshot: the last batch is cut to fit),
// so the history is bit-identical for any thread count and for a run resumed from any Save() taken in
// the callback. `on_generation` may be empty. Errors as RunGeneration ("cancelled": a checkpoint taken
// in the last callback stays valid).
Result<RunOutcome> RunGenerations(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                                  uint64_t job_seed, const Budget& budget,
                                  const GenerationCallback& on_generation, std::stop_token stop = {});

}  // namespace optim
