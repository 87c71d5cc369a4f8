// Parallel batch evaluation (DESIGN.md §8-§10): a thread pool shared by all jobs of a process, and batch
// and re-evaluation functions whose results are bit-identical for any thread count, because every
// evaluation's seed is EvaluationSeed(job seed, generation, index) (CandidateEpisodeSeed) and repeats are
// averaged in a fixed order.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <stop_token>
#include <thread>
#include <vector>

#include "optim/error.h"
#include "optim/optimizer.h"

namespace optim {

// The objective: the score of `genome` (to be maximised) in the evaluation seeded `seed`, or no score
// when the evaluation was stopped before it ended (its caller's stop token was raised): the batch then
// ends as "cancelled". It is called concurrently from pool threads, so it must be safe to call from
// several threads at once (thread safety `constant`: e.g. build a fresh simulation per call). It should
// not throw; if it does, the batch fails with "objective_failed".
using Objective = std::function<std::optional<double>(std::span<const double> genome, uint64_t seed)>;

// The workers a ThreadPool of `threads` starts: `threads`, or with 0 (or less)
// std::thread::hardware_concurrency(), at least 1.
int PoolSize(int threads);

// A fixed set of worker threads running queued tasks in FIFO order. Several callers (jobs) may submit
// and wait at once; their tasks interleave in submission order. The destructor runs the tasks still
// queued, then joins. Thread safety: all members may be called from any thread, except that tasks must
// not wait for other tasks of the same pool (EvaluateBatch must not be called from a pool thread).
class ThreadPool {
 public:
  // Starts `threads` workers; 0 (the default) means std::thread::hardware_concurrency() (at least 1).
  explicit ThreadPool(int threads = 0);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // The number of worker threads.
  int size() const { return static_cast<int>(workers_.size()); }
  // Queues a task. It must not throw.
  void Submit(std::function<void()> task);

 private:
  void WorkerMain();

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

// Evaluates every genome `episodes.repeats` times on `pool` and returns one score per genome, the mean of
// its repeats summed in repeat order (so one repeat returns the objective's value unchanged). Repeat r of
// genomes[j] is seeded CandidateEpisodeSeed(episodes, job_seed, generation, first_index + j, r)
// (optim/config.h: EvaluationSeed(job_seed, generation, (first_index + j) x repeats + r), or with common
// random numbers EvaluationSeed(job_seed, generation, r) for every genome); pass first_index =
// Optimizer::batch_offset() when a generation is asked in several batches (nlopt).
// Errors: "cancelled" when `stop` is requested before the batch is complete or an evaluation was stopped
// (the call returns once the evaluations already running have finished; queued ones are skipped),
// "objective_failed" when the objective threw (the lowest failing index is reported). Precondition:
// episodes.repeats >= 1.
Result<std::vector<double>> EvaluateBatch(ThreadPool& pool, const Objective& objective,
                                          std::span<const Genome> genomes, uint64_t job_seed,
                                          uint64_t generation, const ObjectiveSpec& episodes,
                                          uint64_t first_index = 0, std::stop_token stop = {});

// The result of re-evaluating one genome on fresh seeds.
struct Reevaluation {
  // The scores in seed order, their mean, and their sample standard deviation (n - 1 in the denominator;
  // 0 for a single score).
  std::vector<double> scores;
  double mean = 0.0;
  double sd = 0.0;
};

// Re-evaluates `genome` on `reeval` fresh seeds ReevaluationSeed(job_seed, stream, i), i = 0..reeval-1, in
// parallel (DESIGN.md §8: the reported best under noisy conditions). `stream` tells re-evaluations of
// the same job apart (e.g. the generation at which the best was found). Errors as EvaluateBatch.
// Precondition: reeval >= 1.
Result<Reevaluation> Reevaluate(ThreadPool& pool, const Objective& objective, std::span<const double> genome,
                                uint64_t job_seed, uint64_t stream, int reeval, std::stop_token stop = {});

}  // namespace optim
