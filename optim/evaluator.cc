#include "optim/evaluator.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <optional>
#include <string>

#include "base/demand.h"
#include "optim/rng.h"

namespace optim {

int PoolSize(int threads) {
  return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

ThreadPool::ThreadPool(int threads) {
  threads = PoolSize(threads);
  workers_.reserve(static_cast<size_t>(threads));
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { WorkerMain(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& worker : workers_) worker.join();
}

void ThreadPool::Submit(std::function<void()> task) {
  {
    std::lock_guard lock(mu_);
    queue_.push_back(std::move(task));
  }
  cv_.notify_one();
}

void ThreadPool::WorkerMain() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping and drained
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    task();
  }
}

namespace {

// One evaluation of a batch: which genome, with which seed.
struct Task {
  const double* genome = nullptr;
  size_t size = 0;
  uint64_t seed = 0;
};

// Runs objective(tasks[i]) for every i on the pool and returns the raw scores in task order. Shared
// state lives in a shared_ptr so that tasks still queued after a cancelled call returns can skip safely
// (they never touch the objective or the genomes once `cancelled` is set).
Result<std::vector<double>> RunTasks(ThreadPool& pool, const Objective& objective, std::vector<Task> tasks,
                                     std::stop_token stop) {
  struct Shared {
    std::mutex mu;
    std::condition_variable_any cv;
    size_t remaining = 0;
    int running = 0;
    bool cancelled = false;
    bool stopped = false;  // an evaluation reported that it was stopped
    std::vector<double> scores;
    std::vector<std::optional<std::string>> errors;
  };
  if (stop.stop_requested()) return Error{ErrorCode::kCancelled, "", "the batch was cancelled"};
  auto shared = std::make_shared<Shared>();
  shared->remaining = tasks.size();
  shared->scores.assign(tasks.size(), 0.0);
  shared->errors.resize(tasks.size());
  if (tasks.empty()) return std::vector<double>{};

  // Queue every evaluation.
  for (size_t i = 0; i < tasks.size(); ++i) {
    const Task task = tasks[i];
    pool.Submit([shared, task, i, &objective] {
      {
        std::lock_guard lock(shared->mu);
        if (shared->cancelled) {
          --shared->remaining;
          shared->cv.notify_all();
          return;
        }
        ++shared->running;
      }
      std::optional<double> score;
      std::optional<std::string> error;
      try {
        score = objective(std::span<const double>(task.genome, task.size), task.seed);
      } catch (const std::exception& e) {
        error = e.what();
      } catch (...) {
        error = "unknown exception";
      }
      std::lock_guard lock(shared->mu);
      if (score) {
        shared->scores[i] = *score;
      } else if (!error) {
        shared->stopped = true;
      }
      shared->errors[i] = std::move(error);
      --shared->running;
      --shared->remaining;
      shared->cv.notify_all();
    });
  }

  // Wait for all of them, or for a stop request and then for the running ones.
  std::unique_lock lock(shared->mu);
  const bool complete = shared->cv.wait(lock, stop, [&] { return shared->remaining == 0; });
  if (!complete || shared->stopped) {
    shared->cancelled = true;
    shared->cv.wait(lock, [&] { return shared->running == 0; });
    return Error{ErrorCode::kCancelled, "", "the batch was cancelled"};
  }
  for (size_t i = 0; i < tasks.size(); ++i) {
    if (shared->errors[i]) {
      return Error{ErrorCode::kObjectiveFailed, "",
                   "evaluation " + std::to_string(i) + " threw: " + *shared->errors[i]};
    }
  }
  return std::move(shared->scores);
}

}  // namespace

Result<std::vector<double>> EvaluateBatch(ThreadPool& pool, const Objective& objective,
                                          std::span<const Genome> genomes, uint64_t job_seed,
                                          uint64_t generation, const ObjectiveSpec& episodes,
                                          uint64_t first_index, std::stop_token stop) {
  BASE_DEMAND(episodes.repeats >= 1);
  const auto r_count = static_cast<uint64_t>(episodes.repeats);
  // One task per (genome, repeat), seeded by its place in the generation (or, with common random numbers,
  // by the repeat alone).
  std::vector<Task> tasks;
  tasks.reserve(genomes.size() * r_count);
  for (size_t j = 0; j < genomes.size(); ++j) {
    for (uint64_t r = 0; r < r_count; ++r) {
      tasks.push_back({genomes[j].data(), genomes[j].size(),
                       CandidateEpisodeSeed(episodes, job_seed, generation, first_index + j, r)});
    }
  }
  auto raw = RunTasks(pool, objective, std::move(tasks), stop);
  if (!raw.ok()) return raw.error();

  // Average the repeats in repeat order.
  std::vector<double> scores(genomes.size());
  for (size_t j = 0; j < genomes.size(); ++j) {
    if (r_count == 1) {
      scores[j] = raw.value()[j];
      continue;
    }
    double sum = 0.0;
    for (uint64_t r = 0; r < r_count; ++r) sum += raw.value()[j * r_count + r];
    scores[j] = sum / static_cast<double>(r_count);
  }
  return scores;
}

Result<Reevaluation> Reevaluate(ThreadPool& pool, const Objective& objective, std::span<const double> genome,
                                uint64_t job_seed, uint64_t stream, int reeval, std::stop_token stop) {
  BASE_DEMAND(reeval >= 1);
  std::vector<Task> tasks;
  for (int i = 0; i < reeval; ++i) {
    tasks.push_back(
        {genome.data(), genome.size(), ReevaluationSeed(job_seed, stream, static_cast<uint64_t>(i))});
  }
  auto raw = RunTasks(pool, objective, std::move(tasks), stop);
  if (!raw.ok()) return raw.error();

  // Mean, then the sample standard deviation about it, both summed in seed order.
  Reevaluation result;
  result.scores = std::move(raw).value();
  double sum = 0.0;
  for (double s : result.scores) sum += s;
  result.mean = sum / reeval;
  if (reeval > 1) {
    double squares = 0.0;
    for (double s : result.scores) squares += (s - result.mean) * (s - result.mean);
    result.sd = std::sqrt(squares / (reeval - 1));
  }
  return result;
}

}  // namespace optim
