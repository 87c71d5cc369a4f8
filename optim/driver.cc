#include "optim/driver.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include "optim/json_util.h"

namespace optim {

void to_json(nlohmann::json& j, const GenerationStats& stats) {
  using internal::ScoreForDisplay;
  j = nlohmann::json{{"generation", stats.generation},
                     {"evaluations", stats.evaluations},
                     {"best_m", ScoreForDisplay(stats.best_m)},
                     {"best_so_far_m", ScoreForDisplay(stats.best_so_far_m)},
                     {"mean_m", ScoreForDisplay(stats.mean_m)},
                     {"median_m", ScoreForDisplay(stats.median_m)},
                     {"worst_m", ScoreForDisplay(stats.worst_m)},
                     {"wall_s", stats.wall_s}};
}

GenerationStats ComputeStats(int64_t generation, int64_t evaluations, std::span<const double> scores,
                             double best_so_far_m) {
  OPTIM_DEMAND(!scores.empty());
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

Result<RunOutcome> RunGenerations(Optimizer& optimizer, ThreadPool& pool, const Objective& objective,
                                  uint64_t job_seed, const Budget& budget,
                                  const GenerationCallback& on_generation, std::stop_token stop) {
  RunOutcome outcome;
  // Scores of the generation in progress (several batches for nlopt).
  std::vector<double> generation_scores;
  auto started = std::chrono::steady_clock::now();
  while (!optimizer.Done(budget)) {
    if (stop.stop_requested()) return Error{"cancelled", "", "the run was cancelled"};
    // One batch: ask, evaluate with the seeds of its place in the generation, tell.
    const int64_t generation = optimizer.generation();
    const std::vector<Genome> batch = optimizer.Ask();
    if (batch.empty()) break;
    auto scores =
        EvaluateBatch(pool, objective, batch, job_seed, static_cast<uint64_t>(generation),
                      optimizer.config().repeats, static_cast<uint64_t>(optimizer.batch_offset()), stop);
    if (!scores.ok()) return scores.error();
    optimizer.Tell(scores.value());
    generation_scores.insert(generation_scores.end(), scores.value().begin(), scores.value().end());
    if (optimizer.generation() == generation) continue;

    // A generation is complete: its statistics, then the callback.
    GenerationStats stats =
        ComputeStats(generation, optimizer.evaluations(), generation_scores, optimizer.best().score);
    const auto now = std::chrono::steady_clock::now();
    stats.wall_s = std::chrono::duration<double>(now - started).count();
    started = now;
    generation_scores.clear();
    ++outcome.generations_run;
    if (on_generation && !on_generation(stats)) {
      outcome.reason = StopReason::kCallback;
      return outcome;
    }
  }
  if (auto failure = optimizer.failure()) return *failure;
  outcome.reason = optimizer.exhausted() ? StopReason::kExhausted : StopReason::kBudget;
  return outcome;
}

}  // namespace optim
