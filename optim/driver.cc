#include "optim/driver.h"

#include <algorithm>
#include <chrono>
#include <optional>
#include <vector>

#include "base/demand.h"
#include "optim/json_util.h"
#include "optim/rng.h"

namespace optim {

GenerationStats ComputeStats(int64_t generation, int64_t evaluations, std::span<const double> scores,
                             double best_so_far_m) {
  BASE_DEMAND(!scores.empty());
  std::vector<double> sorted;
  sorted.reserve(scores.size());
  double sum = 0.0;
  for (double s : scores) {
    sorted.push_back(internal::SanitizeScore(s));
    sum += sorted.back();
  }
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  GenerationStats stats;
  stats.generation = generation;
  stats.evaluations = evaluations;
  stats.best_m = sorted.back();
  stats.worst_m = sorted.front();
  stats.mean_m = sum / static_cast<double>(n);
  stats.median_m = n % 2 == 1 ? sorted[n / 2] : (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0;
  stats.best_so_far_m = best_so_far_m;
  return stats;
}

GenerationStats ComputeStats(int64_t generation, const Optimizer& optimizer, std::span<const double> scores) {
  GenerationStats stats =
      ComputeStats(generation, optimizer.evaluations(), scores, optimizer.reported_best().score);
  stats.reevaluations = optimizer.reevaluations();
  return stats;
}

namespace {

// Re-evaluates the optimiser's pending candidate, if any, and tells the scores; the error if that failed.
std::optional<Error> SettleReevaluation(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                                        uint64_t job_seed, std::stop_token stop) {
  const auto& pending = optimizer.pending_reevaluation();
  if (!pending) return std::nullopt;
  auto again = Reevaluate(pool, objective, pending->genome, job_seed, pending->stream,
                          optimizer.config().reeval, stop);
  if (!again.ok()) return again.error();
  optimizer.TellReevaluation(again.value().mean, again.value().sd);
  return std::nullopt;
}

}  // namespace

Result<BatchOutcome> RunBatch(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                              uint64_t job_seed, const Budget& budget, std::stop_token stop) {
  if (auto error = SettleReevaluation(optimizer, pool, objective, job_seed, stop)) return *error;
  // Ask, and cut the batch to what the budget allows.
  BatchOutcome outcome;
  outcome.generation = optimizer.generation();
  outcome.offset = optimizer.batch_offset();
  outcome.genomes = optimizer.Ask();
  const int64_t allowed = optimizer.CandidatesLeft(budget);
  if (static_cast<int64_t>(outcome.genomes.size()) > allowed) {
    outcome.genomes.resize(static_cast<size_t>(allowed));
  }
  if (outcome.genomes.empty()) return outcome;

  // Evaluate with the seeds of the batch's place in its generation, tell, re-evaluate a new best.
  auto scores =
      EvaluateBatch(pool, objective, outcome.genomes, job_seed, static_cast<uint64_t>(outcome.generation),
                    optimizer.problem().objective, static_cast<uint64_t>(outcome.offset), stop);
  if (!scores.ok()) return scores.error();
  outcome.scores = std::move(scores).value();
  optimizer.Tell(outcome.scores);
  if (auto error = SettleReevaluation(optimizer, pool, objective, job_seed, stop)) return *error;
  return outcome;
}

Result<std::optional<GenerationOutcome>> RunGeneration(Optimizer& optimizer, ThreadPool& pool,
                                                       const Objective& objective, uint64_t job_seed,
                                                       const Budget& budget, std::stop_token stop) {
  const auto started = std::chrono::steady_clock::now();
  const int64_t index = optimizer.generation();  // the 0-based index of the generation computed now
  const bool replayed = optimizer.replays_evaluations();
  GenerationOutcome outcome;
  std::vector<double> scores;
  while (optimizer.generation() == index && !optimizer.Done(budget)) {
    if (stop.stop_requested()) return Error{ErrorCode::kCancelled, "", "the run was cancelled"};
    auto batch = RunBatch(optimizer, pool, objective, job_seed, budget, stop);
    if (!batch.ok()) return batch.error();
    if (batch.value().genomes.empty()) break;
    if (replayed) {
      for (size_t j = 0; j < batch.value().genomes.size(); ++j) {
        const int64_t idx = batch.value().offset + static_cast<int64_t>(j);
        outcome.evaluations.push_back(
            {index + 1, idx, batch.value().genomes[j], batch.value().scores[j],
             CandidateEpisodeSeed(optimizer.problem().objective, job_seed, static_cast<uint64_t>(index),
                                  static_cast<uint64_t>(idx), 0)});
      }
    }
    scores.insert(scores.end(), batch.value().scores.begin(), batch.value().scores.end());
  }
  if (auto failure = optimizer.failure()) return *failure;
  if (scores.empty()) return std::optional<GenerationOutcome>();
  if (optimizer.generation() == index) optimizer.CloseGeneration();  // cut short by the budget
  outcome.stats = ComputeStats(index + 1, optimizer, scores);
  outcome.stats.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return std::optional<GenerationOutcome>(std::move(outcome));
}

Result<RunOutcome> RunGenerations(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                                  uint64_t job_seed, const Budget& budget,
                                  const GenerationCallback& on_generation, std::stop_token stop) {
  RunOutcome outcome;
  while (!optimizer.Done(budget)) {
    auto generation = RunGeneration(optimizer, pool, objective, job_seed, budget, stop);
    if (!generation.ok()) return generation.error();
    if (!generation.value()) break;
    ++outcome.generations_run;
    if (on_generation && !on_generation(*generation.value())) {
      outcome.reason = StopReason::kCallback;
      return outcome;
    }
  }
  if (auto failure = optimizer.failure()) return *failure;
  outcome.reason = optimizer.exhausted() ? StopReason::kExhausted : StopReason::kBudget;
  return outcome;
}

}  // namespace optim
