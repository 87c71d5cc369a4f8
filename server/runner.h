// The job runner and scheduler (DESIGN.md §10): runs up to `concurrent_jobs` queued jobs at once on one
// shared episode pool, commits every generation in one store transaction, and resumes interrupted
// jobs from their last checkpoint.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "jobs/test_fitness.h"
#include "server/metrics.h"

namespace store {
class Store;
}
namespace sim {
class SettledCache;
}

namespace jobs {
class RemoteEvaluator;
}

namespace server {

struct RunnerOptions {
  int threads = 0;                                // evaluation threads; 0 = all cores
  int concurrent_jobs = 2;                        // jobs running at once
  std::shared_ptr<jobs::RemoteEvaluator> remote;  // the MPI evaluator ranks, or null (EpisodePool)
  // How often a running job's heartbeat_at is refreshed between its commits (Store::Heartbeat), so that
  // a generation of many long episodes still shows the job alive.
  std::chrono::milliseconds heartbeat_interval{15000};
  // Called after a job's state changed (kind "job": a transition of the runner, or Notify) or a
  // generation was committed ("generation"), on the thread that did it; must return quickly. What it
  // throws is logged and dropped.
  std::function<void(int64_t id, const char* kind)> on_change;
};

class RunnerImpl;

// State changes requested through the API (pause, cancel, ...) are written to the store by the Service
// with a compare-and-set; the runner notices them through Notify and through the store refusing the
// next commit of a job that is no longer `running`.
// Thread safety: basic (every method may be called from any thread).
class Runner {
 public:
  Runner(const RunnerOptions& options, store::Store& store, Metrics& metrics);
  ~Runner();

  // Marks every job found `running` as `interrupted` (one state change each), then starts the
  // scheduler, which resumes `interrupted` jobs first and then takes `queued` jobs oldest first.
  void Start();

  // Asks every running job to stop at once (the generation in progress is abandoned; the job stays
  // `running` with its last checkpoint) and waits at most `grace_ms` for the job threads. Returns true
  // if every job thread ended; false if some are still inside an evaluation (the caller may then exit
  // the process: nothing they would write is acknowledged).
  bool Stop(int grace_ms);

  // Something changed for job `id` (queued, resumed, paused, cancelled, extended, deleted): the scheduler
  // looks again, and a running job re-reads its state and spec at its next safe point.
  void Notify(int64_t id);

  // Whether a thread of the runner is working on job `id` (so that it may not be deleted or started
  // twice).
  bool IsActive(int64_t id) const;

  // Number of job threads working now.
  int active() const;

  // The last store write of a job that failed (disk full, I/O error, busy), until a later one succeeds;
  // empty while the store is healthy.
  std::optional<std::string> StoreFault() const;

  // Waits at most `timeout_ms` until no thread of the runner works on job `id` (one asked to stop by a
  // pause, cancel or delete leaves within a few milliseconds). Returns whether none does.
  bool WaitUntilInactive(int64_t id, int timeout_ms) const;

  // Runs `work` on one thread of the shared episode pool (not on the caller's, e.g. an HTTP thread)
  // and waits for it. `work` gets the runner's shutdown token: Stop raises it, and the work should end
  // within a few milliseconds then. An exception of `work` is rethrown here.
  void RunOnPool(const std::function<void(std::stop_token)>& work);

  // Runs the held-out test `plan` from the calling thread (not a pool thread), its episodes on the shared
  // episode pool (the MPI ranks under MPI), as a job's completion does: the test block. Ends early,
  // with kStopped, when `stop` or the runner's Stop is raised.
  base::Result<nlohmann::json> TestPolicy(const jobs::PolicyTestPlan& plan, std::stop_token stop);

 private:
  std::unique_ptr<RunnerImpl> impl_;
};

}  // namespace server
