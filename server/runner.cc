#include "server/runner.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <set>
#include <sstream>
#include <stop_token>

#include "jobs/job.h"
#include "jobs/spec.h"
#include "jobs/task.h"
#include "jobs/test_fitness.h"
#include "sim/evaluate.h"
#include "store/store.h"

namespace server {

namespace {

using Clock = std::chrono::steady_clock;
using S = store::JobState;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Sleeps for `duration` unless `stop` is requested first, and then returns at once. Returns whether
// `stop` was requested.
bool SleepUnlessStopped(std::stop_token stop, std::chrono::milliseconds duration) {
  std::mutex mutex;
  std::condition_variable_any wake;
  std::unique_lock lock(mutex);
  return wake.wait_for(lock, stop, duration, [&] { return stop.stop_requested(); });
}

// One job thread's flags. `stop`: abandon the generation in progress and leave (shutdown, pause,
// cancel, delete). `changed`: re-read the job's state and spec at the next safe point.
struct ActiveJob {
  std::stop_source stop;
  std::atomic<bool> changed{false};
  std::atomic<bool> finished{false};
  std::optional<std::string> silent_rank;  // set (under the runner's lock) when the MPI watchdog stopped it
  std::thread thread;
};

}  // namespace

class RunnerImpl {
 public:
  RunnerImpl(const RunnerOptions& options, store::Store& store, Metrics& metrics)
      : options_(options),
        store_(store),
        metrics_(metrics),
        pool_(jobs::MakeEpisodePool(options.threads, options.remote)) {
    // The MPI watchdog's reports (docs/mpi.md).
    if (options_.remote) {
      options_.remote->Watch(
          {[this](const jobs::SilentRank& rank, const std::vector<std::stop_token>& waiting) {
             OnRankSilent(rank, waiting);
           },
           [this](int rank) { OnRankAnswers(rank); }});
    }
  }
  ~RunnerImpl() {
    if (options_.remote) options_.remote->Watch({});
  }

  void Start();
  bool Stop(int grace_ms);
  void Notify(int64_t id);
  // Tells options_.on_change; never throws.
  void Changed(int64_t id, const char* kind) noexcept;
  bool IsActive(int64_t id) const;
  int active() const;
  bool WaitUntilInactive(int64_t id, int timeout_ms) const;
  std::optional<std::string> StoreFault() const;
  void RunOnPool(const std::function<void(std::stop_token)>& work);
  base::Result<nlohmann::json> TestPolicy(const jobs::PolicyTestPlan& plan, std::stop_token stop);
  void JoinAll();

 private:
  void SchedulerLoop();
  // Refreshes the heartbeat of every job a thread is running (the lock is released meanwhile).
  void Heartbeat(std::unique_lock<std::mutex>& lock);
  void StartJob(int64_t id);
  void RunJob(int64_t id, ActiveJob& flags);
  void RunOptimizeJob(const store::JobRecord& job, ActiveJob& flags);
  void RunEvaluateJob(const store::JobRecord& job, ActiveJob& flags);
  // Moves a job to failed with `error`; when even that write fails, logs it (the job then stays
  // running in the store and is recovered at the next start).
  void FailJob(int64_t id, const std::string& error);
  // Moves job `id` by `event` (its rule in store::JobEventRules()), logged; false when the store refused
  // (the job is in another state now) or could not write it.
  bool Transition(int64_t id, store::JobEvent event, const std::string& message,
                  std::optional<std::string> error = std::nullopt,
                  std::optional<store::PolicyTestUpdate> best_test = std::nullopt);
  // The held-out test of job `id`'s reported best (spec.test), to be stored as the job completes: none
  // when the spec disables it or the best has it already (stored once). An error when it was stopped
  // (kStopped: the job is left as it is) or cannot run.
  base::Result<std::optional<store::PolicyTestUpdate>> TestBest(int64_t id, const jobs::JobSpec& spec,
                                                                ActiveJob& flags);
  // A store write of job `id` failed (disk full, I/O error, busy): the job is interrupted, not failed.
  // Records it `interrupted` (retrying with backoff until that is recorded or the job is asked to
  // stop: then it stays `running` in the store and the next start resumes it), holds it until POST
  // /resume or the next start, and reports the store degraded until a write succeeds again.
  void InterruptJob(int64_t id, const std::string& error, ActiveJob& flags);
  // Whether `error` is a storage fault (an interruption) rather than a refusal of the write.
  static bool IsStoreFault(base::ErrorCode code) {
    return code == base::ErrorCode::kIoError || code == base::ErrorCode::kBusy;
  }
  // After a state change could not be recorded: a job still `running` in the store met a store fault.
  void InterruptIfRunning(int64_t id, ActiveJob& flags) {
    auto now = store_.GetJob(id);
    if (now && now->state == S::kRunning) InterruptJob(id, "the job's state could not be recorded", flags);
  }
  void StoreHealthy();
  // The MPI watchdog found `rank` silent: every active job whose stop token is in `waiting` (it waits for
  // an evaluation that rank holds) is stopped, to be recorded `interrupted` by its own thread
  // (InterruptSilent). Called on the evaluator's thread.
  void OnRankSilent(const jobs::SilentRank& rank, const std::vector<std::stop_token>& waiting);
  // A silent rank answers again: the jobs it interrupted are no longer held.
  void OnRankAnswers(int rank);
  // A job stopped by the watchdog: records it `interrupted` (resumable: its last checkpoint stands) and
  // holds it until a rank answers again, POST /resume, or the next start.
  void InterruptSilent(int64_t id, const std::string& reason);

  const RunnerOptions options_;
  store::Store& store_;
  Metrics& metrics_;
  std::unique_ptr<jobs::EpisodePool> pool_;
  sim::SettledCache cache_;  // shared by every job (settled states depend on robot and broken cables)

  std::stop_source shutdown_;  // raised by Stop: ends work run through RunOnPool
  mutable std::mutex mutex_;
  mutable std::condition_variable wake_;
  bool stopping_ = false;
  bool started_ = false;
  std::map<int64_t, std::shared_ptr<ActiveJob>> active_;
  std::set<int64_t> held_;                  // interrupted by a store fault: not resumed until asked
  std::set<int64_t> held_for_mpi_;          // the part of held_ interrupted by the MPI watchdog
  std::optional<std::string> store_fault_;  // the last failed store write, until one succeeds
  std::thread scheduler_;
};

bool RunnerImpl::Transition(int64_t id, store::JobEvent event, const std::string& message,
                            std::optional<std::string> error,
                            std::optional<store::PolicyTestUpdate> best_test) {
  store::JobTransition transition = store::JobTransition::Of(event, message);
  const S to = transition.to;
  transition.error = std::move(error);
  transition.best_test = std::move(best_test);
  auto before = store_.GetJob(id);
  // A failed disk write is retried a few times (a transient I/O error must not strand the job).
  auto after = store_.TransitionJob(id, transition);
  for (int attempt = 1;
       attempt < 4 && !after &&
       (after.error().code == base::ErrorCode::kIoError || after.error().code == base::ErrorCode::kBusy);
       ++attempt) {
    spdlog::warn("job {}: state {} not recorded ({}); retrying", id, store::ToString(to),
                 after.error().message);
    std::this_thread::sleep_for(std::chrono::milliseconds(20 * attempt));
    after = store_.TransitionJob(id, transition);
  }
  if (!after) {
    if (after.error().code != base::ErrorCode::kConflict &&
        after.error().code != base::ErrorCode::kNotFound) {
      spdlog::error("job {}: cannot record state {}: {}", id, store::ToString(to), after.error().message);
    }
    if (IsStoreFault(after.error().code)) {
      std::lock_guard lock(mutex_);
      store_fault_ = std::string(store::ToString(after.error().code)) + ": " + after.error().message;
    }
    return false;
  }
  StoreHealthy();
  spdlog::info("job {}: {} -> {} ({})", id, before ? store::ToString(before->state) : "?",
               store::ToString(to), message);
  Changed(id, "job");
  return true;
}

void RunnerImpl::FailJob(int64_t id, const std::string& error) {
  spdlog::error("job {}: {}", id, error);
  if (!Transition(id, store::JobEvent::kFail, "failed", error)) {
    spdlog::error("job {}: could not be marked failed; it stays as it is and is retried at the next start",
                  id);
  }
}

void RunnerImpl::InterruptJob(int64_t id, const std::string& error, ActiveJob& flags) {
  spdlog::error("job {}: store write failed ({}); the job is interrupted", id, error);
  {
    std::lock_guard lock(mutex_);
    store_fault_ = error;
  }
  const auto transition =
      store::JobTransition::Of(store::JobEvent::kInterrupt, "store write failed: " + error);
  for (int attempt = 0;; ++attempt) {
    auto after = store_.TransitionJob(id, transition);
    if (after) {
      std::lock_guard lock(mutex_);
      held_.insert(id);
      spdlog::info("job {}: running -> interrupted (store write failed; POST /resume continues it)", id);
      return;
    }
    // Paused, cancelled or deleted meanwhile: that state stands.
    if (!IsStoreFault(after.error().code)) return;
    // Still failing: try again after 50 ms, doubling up to 2 s, until asked to stop.
    const auto backoff = std::chrono::milliseconds(std::min(2000, 50 << std::min(attempt, 6)));
    if (SleepUnlessStopped(flags.stop.get_token(), backoff)) {
      spdlog::warn("job {}: stopping with its interruption unrecorded; the next start resumes it", id);
      return;
    }
  }
}

void RunnerImpl::StoreHealthy() {
  std::lock_guard lock(mutex_);
  store_fault_.reset();
}

std::optional<std::string> RunnerImpl::StoreFault() const {
  std::lock_guard lock(mutex_);
  return store_fault_;
}

void RunnerImpl::Start() {
  // Start-up recovery: a job found running was interrupted by a crash or a stop.
  const S running[] = {S::kRunning};
  auto found = store_.ListJobsInStates(running);
  if (found) {
    for (const auto& job : *found)
      Transition(job.id, store::JobEvent::kInterrupt, "found running at start-up");
  } else {
    spdlog::error("start-up recovery: cannot list running jobs: {}", found.error().message);
  }
  std::lock_guard lock(mutex_);
  started_ = true;
  scheduler_ = std::thread([this] { SchedulerLoop(); });
}

void RunnerImpl::SchedulerLoop() {
  std::unique_lock lock(mutex_);
  Clock::time_point next_heartbeat = Clock::now() + options_.heartbeat_interval;
  while (!stopping_) {
    // Reap finished job threads.
    for (auto it = active_.begin(); it != active_.end();) {
      if (it->second->finished) {
        it->second->thread.join();
        it = active_.erase(it);
      } else {
        ++it;
      }
    }
    // Fill free slots: interrupted jobs first, then queued ones, oldest first.
    if (static_cast<int>(active_.size()) < options_.concurrent_jobs) {
      lock.unlock();
      std::vector<int64_t> candidates;
      for (S state : {S::kInterrupted, S::kQueued}) {
        const S states[] = {state};
        auto jobs = store_.ListJobsInStates(states);
        if (!jobs) continue;
        for (const auto& job : *jobs) {
          if (state == S::kQueued || !held_.count(job.id)) candidates.push_back(job.id);
        }
      }
      lock.lock();
      for (int64_t id : candidates) {
        if (stopping_ || static_cast<int>(active_.size()) >= options_.concurrent_jobs) break;
        if (active_.count(id)) continue;
        StartJob(id);
      }
    }
    if (Clock::now() >= next_heartbeat) {
      Heartbeat(lock);
      next_heartbeat = Clock::now() + options_.heartbeat_interval;
    }
    // Sleep until notified; the timeout is a safety net, not the mechanism.
    wake_.wait_for(lock, std::min<Clock::duration>(std::chrono::seconds(1), options_.heartbeat_interval));
  }
}

void RunnerImpl::Heartbeat(std::unique_lock<std::mutex>& lock) {
  std::vector<int64_t> running;
  for (const auto& [id, job] : active_) {
    if (!job->finished) running.push_back(id);
  }
  lock.unlock();
  for (int64_t id : running) {
    // A job that has just left `running` is refused (conflict), and a store fault here is met again by
    // the job's next commit, which interrupts it: neither needs more than a log line.
    if (base::Status beat = store_.Heartbeat(id); !beat && beat.error().code != base::ErrorCode::kConflict) {
      spdlog::debug("job {}: heartbeat not recorded: {}", id, beat.error().message);
    }
  }
  lock.lock();
}

void RunnerImpl::StartJob(int64_t id) {
  auto flags = std::make_shared<ActiveJob>();
  active_[id] = flags;
  flags->thread = std::thread([this, id, flags] {
    // No exception leaves a job thread: whatever escapes the run fails the job with its message (a
    // failed job is never resumed, so a throwing job cannot become a crash loop).
    std::optional<std::string> failure;
    try {
      RunJob(id, *flags);
    } catch (const std::exception& e) {
      failure = std::string("internal error: ") + e.what();
    } catch (...) {
      failure = "internal error: unknown exception";
    }
    if (failure) {
      try {
        FailJob(id, *failure);
      } catch (...) {
        spdlog::error("job {}: {}; it could not be marked failed", id, *failure);
      }
    }
    // `finished` is set under the lock, which the thread then never takes again: the scheduler joins
    // finished threads while holding it, so a thread still waiting for the lock after setting
    // `finished` would deadlock the scheduler (and every request that takes the lock after it).
    {
      std::lock_guard lock(mutex_);
      flags->finished = true;
    }
    wake_.notify_all();
  });
}

void RunnerImpl::RunJob(int64_t id, ActiveJob& flags) {
  auto job = store_.GetJob(id);
  if (!job) return;
  const store::JobEvent start =
      job->state == S::kInterrupted ? store::JobEvent::kResumeRun : store::JobEvent::kStart;
  if (!store::Allows(start, job->state)) return;
  if (!Transition(id, start,
                  start == store::JobEvent::kResumeRun ? "resumed from last checkpoint" : "started")) {
    return;
  }
  auto running = store_.GetJob(id);
  if (!running) return;
  if (running->kind == store::JobKind::kEvaluate) {
    RunEvaluateJob(*running, flags);
  } else {
    RunOptimizeJob(*running, flags);
  }
  // Stopped by the MPI watchdog: interrupted, not left `running` with no thread.
  std::optional<std::string> silent;
  {
    std::lock_guard lock(mutex_);
    silent = flags.silent_rank;
  }
  if (silent) InterruptSilent(id, *silent);
}

void RunnerImpl::OnRankSilent(const jobs::SilentRank& rank, const std::vector<std::stop_token>& waiting) {
  std::ostringstream reason;
  reason << "MPI rank " << rank.rank << " answered nothing for " << std::fixed << std::setprecision(1)
         << rank.silent_s << " s (--mpi-watchdog-s " << options_.remote->watchdog_s() << ")";
  std::lock_guard lock(mutex_);
  for (auto& [id, flags] : active_) {
    if (flags->finished || flags->silent_rank) continue;
    if (std::find(waiting.begin(), waiting.end(), flags->stop.get_token()) == waiting.end()) continue;
    spdlog::warn("job {}: {}; interrupting it", id, reason.str());
    flags->silent_rank = reason.str();
    flags->stop.request_stop();
  }
}

void RunnerImpl::OnRankAnswers(int rank) {
  std::lock_guard lock(mutex_);
  if (held_for_mpi_.empty()) return;
  spdlog::info("MPI rank {} answers again: resuming {} job(s) it interrupted", rank, held_for_mpi_.size());
  for (int64_t id : held_for_mpi_) held_.erase(id);
  held_for_mpi_.clear();
  wake_.notify_all();
}

void RunnerImpl::InterruptSilent(int64_t id, const std::string& reason) {
  if (!Transition(
          id, store::JobEvent::kInterrupt,
          "interrupted: " + reason +
              "; it resumes from its last checkpoint when the rank answers again, on POST /resume, or "
              "at the next start")) {
    return;  // paused, cancelled or deleted meanwhile: that state stands
  }
  std::lock_guard lock(mutex_);
  held_.insert(id);
  held_for_mpi_.insert(id);
}

void RunnerImpl::RunOptimizeJob(const store::JobRecord& job, ActiveJob& flags) {
  const int64_t id = job.id;
  auto spec = jobs::JobSpecFromStored(job.spec);
  if (!spec) return FailJob(id, "the stored spec is invalid: " + base::Describe(spec.error()));

  // The optimiser: fresh, or loaded from the latest checkpoint and the evaluations recorded up to it (NLopt
  // replays them; the other algorithms record none). The lost part of a generation is recomputed with
  // the same seeds.
  auto checkpoint = store_.LatestCheckpoint(id);
  if (!checkpoint) return FailJob(id, "cannot read the checkpoint: " + checkpoint.error().message);
  std::optional<nlohmann::json> state;
  std::vector<base::EvaluationRecord> evaluations;
  int64_t checkpoint_generation = 0;
  if (checkpoint->has_value()) {
    state = (*checkpoint)->state;
    checkpoint_generation = (*checkpoint)->generation;
    auto recorded = store_.ListEvaluations(id, 0, checkpoint_generation);
    if (!recorded) return FailJob(id, "cannot read the evaluations: " + recorded.error().message);
    evaluations = std::move(recorded).value();
  }
  auto run =
      jobs::JobRun::Create(*spec, *pool_, &cache_, state, evaluations, flags.stop.get_token(),
                           [this](double seconds, int rank) { metrics_.ObserveEvaluation(seconds, rank); });
  if (!run) return FailJob(id, "cannot build the optimiser: " + run.error().message);
  evaluations.clear();
  if (checkpoint_generation > 0) {
    spdlog::info("job {}: resuming after generation {}", id, checkpoint_generation);
  }

  // The budget the store holds now: extensions write it there, under the limits of their time (decoded,
  // not judged again).
  const auto stored_budget = [](const store::JobRecord& now) {
    return optim::BudgetFromJson(now.spec.value("budget", nlohmann::json::object()), "budget",
                                 base::Limits::kStored);
  };
  optim::Budget budget = spec->budget;
  // A safe point, before the first generation and after each: take extensions and notice
  // pause/cancel/delete. False ends the run (having said why, if anything needs saying).
  const auto safe_point = [&]() -> bool {
    if (flags.changed.exchange(false)) {
      auto now = store_.GetJob(id);
      if (!now || now->state != S::kRunning) return false;
      auto extended = stored_budget(*now);
      if (!extended) {
        FailJob(id, "the extended budget is invalid: " + extended.error().message);
        return false;
      }
      if (*extended != budget) {
        budget = *extended;
        (*run)->UpdateBudget(budget);
      }
    }
    return !flags.stop.stop_requested();
  };
  // Each generation's single commit. False ends the run (having recorded why).
  const auto commit = [&](store::GenerationCommit&& generation) -> bool {
    const auto commit_start = Clock::now();
    auto outcome = store_.CommitGeneration(id, generation);
    metrics_.ObserveCommit(SecondsSince(commit_start));
    if (!outcome) {
      if (outcome.error().code == base::ErrorCode::kConflict ||
          outcome.error().code == base::ErrorCode::kNotFound) {
        // Paused, cancelled or deleted while the generation ran: the generation is not taken.
        spdlog::info("job {}: generation {} not committed ({})", id, generation.stats.generation,
                     outcome.error().message);
        return false;
      }
      if (IsStoreFault(outcome.error().code)) {
        InterruptJob(id, std::string(store::ToString(outcome.error().code)) + ": " + outcome.error().message,
                     flags);
        return false;
      }
      FailJob(id, "store write failed (" + std::string(store::ToString(outcome.error().code)) +
                      "): " + outcome.error().message);
      return false;
    }
    StoreHealthy();
    Changed(id, "generation");
    return true;
  };
  auto ran = (*run)->Run(commit, safe_point);
  if (!ran) {
    // Stopped: abandoned, the checkpoint of the last generation stays.
    if (ran.error().code == base::ErrorCode::kCancelled) return;
    return FailJob(id, ran.error().message);
  }
  if (!*ran) return;  // a safe point or a commit ended it

  // Completed (the budget spent, or the algorithm ended by itself: say which); an extension that
  // raced with the completion re-queues the job.
  const std::string reason = jobs::EndedByItself(spec->algorithm, spec->objective.repeats, budget,
                                                 (*run)->generation(), (*run)->evaluations())
                                 .value_or("budget spent");
  // The held-out test of the reported best first, stored in the transaction that completes the job.
  // Stopped (pause, cancel, shutdown): nothing is kept, and the resumed job tests again on the same
  // seeds.
  auto test = TestBest(id, *spec, flags);
  if (!test) {
    if (test.error().code == base::ErrorCode::kCancelled) return;
    return FailJob(id, "the held-out test failed: " + test.error().message);
  }
  if (!Transition(id, store::JobEvent::kComplete, reason, std::nullopt, std::move(test).value())) {
    return InterruptIfRunning(id, flags);
  }
  auto now = store_.GetJob(id);
  const auto extended = now ? stored_budget(*now) : base::Result<optim::Budget>(budget);
  if (extended && *extended != budget &&
      !Transition(id, store::JobEvent::kExtendCompleted, "extended while completing")) {
    spdlog::error("job {}: extended while completing, but could not be queued again", id);
  }
}

base::Result<std::optional<store::PolicyTestUpdate>> RunnerImpl::TestBest(int64_t id,
                                                                          const jobs::JobSpec& spec,
                                                                          ActiveJob& flags) {
  using Update = std::optional<store::PolicyTestUpdate>;
  if (spec.test.seeds == 0) return Update();
  auto best = store_.BestPolicy(id);
  if (!best) {
    return base::Error{base::ErrorCode::kObjectiveFailed, "",
                       "cannot read the best policy: " + best.error().message};
  }
  if (!best->has_value()) return Update();
  auto plan = jobs::PlanPolicyTest(**best, spec.seed, spec.test);
  if (!plan) return base::Error{base::ErrorCode::kInvalidField, "", base::Describe(plan.error())};
  if (jobs::StoredTest(**best, *plan)) return Update();
  spdlog::info("job {}: testing its best on {} held-out seeds", id, spec.test.seeds);
  auto test =
      jobs::RunPolicyTest(*plan, *pool_, &cache_, flags.stop.get_token(),
                          [this](double seconds, int rank) { metrics_.ObserveEvaluation(seconds, rank); });
  if (!test) return test.error();
  return Update(jobs::TestUpdate(*plan, std::move(test).value()));
}

base::Result<nlohmann::json> RunnerImpl::TestPolicy(const jobs::PolicyTestPlan& plan, std::stop_token stop) {
  // Either the caller's stop (its client went) or the daemon's stop ends the episodes.
  std::stop_source both;
  const std::stop_callback on_stop(stop, [&] { both.request_stop(); });
  const std::stop_callback on_shutdown(shutdown_.get_token(), [&] { both.request_stop(); });
  return jobs::RunPolicyTest(plan, *pool_, &cache_, both.get_token(),
                             [this](double seconds, int rank) { metrics_.ObserveEvaluation(seconds, rank); });
}

void RunnerImpl::RunEvaluateJob(const store::JobRecord& job, ActiveJob& flags) {
  const int64_t id = job.id;
  auto spec = jobs::EvaluationSpecFromStored(job.spec);
  if (!spec) return FailJob(id, "the stored evaluation spec is invalid");
  auto done = store_.ListEvaluationResults(id);
  if (!done) return FailJob(id, "cannot read results: " + done.error().message);
  std::set<int64_t> have;
  for (const auto& r : *done) have.insert(r.idx);

  // The episodes (levels x seeds) not yet evaluated, in chunks of one pool's width, each chunk one
  // transaction.
  std::vector<int64_t> todo;
  for (int64_t i = 0; i < static_cast<int64_t>(spec->EpisodeCount()); ++i) {
    if (!have.count(i)) todo.push_back(i);
  }
  const size_t chunk = static_cast<size_t>(std::max(1, pool_->size()));
  for (size_t start = 0; start < todo.size(); start += chunk) {
    if (flags.stop.stop_requested()) return;
    std::vector<int64_t> indices(
        todo.begin() + static_cast<std::ptrdiff_t>(start),
        todo.begin() + static_cast<std::ptrdiff_t>(std::min(todo.size(), start + chunk)));
    auto results =
        jobs::EvaluateSeeds(*spec, indices, *pool_, &cache_, flags.stop.get_token(),
                            [this](double seconds, int rank) { metrics_.ObserveEvaluation(seconds, rank); });
    if (flags.stop.stop_requested()) return;
    if (!results) return FailJob(id, results.error().message);
    std::vector<store::EvaluationResult> rows;
    for (size_t i = 0; i < indices.size(); ++i) {
      rows.push_back({indices[i], spec->SeedOf(static_cast<size_t>(indices[i])), (*results)[i]});
    }
    auto added = store_.AddEvaluationResults(id, rows);
    if (!added && IsStoreFault(added.error().code)) {
      return InterruptJob(id, std::string(store::ToString(added.error().code)) + ": " + added.error().message,
                          flags);
    }
    if (!added)
      return FailJob(id, "store write failed (" + std::string(store::ToString(added.error().code)) +
                             "): " + added.error().message);
    StoreHealthy();
  }
  if (!Transition(id, store::JobEvent::kComplete,
                  "evaluated " + std::to_string(spec->EpisodeCount()) + " episodes (" +
                      std::to_string(spec->LevelCount()) + " levels x " + std::to_string(spec->seeds.size()) +
                      " seeds)")) {
    InterruptIfRunning(id, flags);
  }
}

bool RunnerImpl::Stop(int grace_ms) {
  std::vector<std::shared_ptr<ActiveJob>> jobs;
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return true;
    stopping_ = true;
    shutdown_.request_stop();
    for (auto& [id, flags] : active_) {
      flags->stop.request_stop();
      jobs.push_back(flags);
    }
    wake_.notify_all();
  }
  if (scheduler_.joinable()) scheduler_.join();
  // Wait for the job threads up to the grace period (the simulation loop sees the stop within a few
  // milliseconds; the threads then leave at once).
  std::unique_lock lock(mutex_);
  return wake_.wait_for(lock, std::chrono::milliseconds(grace_ms), [&] {
    for (auto& flags : jobs) {
      if (!flags->finished) return false;
    }
    return true;
  });
}

void RunnerImpl::JoinAll() {
  std::map<int64_t, std::shared_ptr<ActiveJob>> jobs;
  {
    std::lock_guard lock(mutex_);
    jobs.swap(active_);
  }
  for (auto& [id, flags] : jobs) {
    flags->stop.request_stop();
    if (flags->thread.joinable()) flags->thread.join();
  }
}

void RunnerImpl::Notify(int64_t id) {
  std::shared_ptr<ActiveJob> flags;
  {
    std::lock_guard lock(mutex_);
    auto it = active_.find(id);
    if (it != active_.end()) flags = it->second;
    held_.erase(id);  // resumed (or otherwise changed) by request: no longer held after a store fault
    held_for_mpi_.erase(id);
    wake_.notify_all();
  }
  Changed(id, "job");
  if (!flags) return;
  // A job that is no longer running (paused, cancelled, deleted) abandons its generation at once. One
  // still queued (or interrupted) is being started by its thread right now: stopping it would leave it
  // `running` in the store with no thread (the thread's own transition decides whether it runs).
  auto job = store_.GetJob(id);
  if (!job || (job->state != S::kRunning && job->state != S::kQueued && job->state != S::kInterrupted)) {
    flags->stop.request_stop();
  }
  flags->changed = true;
}

void RunnerImpl::Changed(int64_t id, const char* kind) noexcept {
  if (!options_.on_change) return;
  try {
    options_.on_change(id, kind);
  } catch (const std::exception& e) {
    spdlog::warn("job {}: publishing a {} event: {}", id, kind, e.what());
  } catch (...) {
    spdlog::warn("job {}: publishing a {} event failed", id, kind);
  }
}

bool RunnerImpl::IsActive(int64_t id) const {
  std::lock_guard lock(mutex_);
  auto it = active_.find(id);
  return it != active_.end() && !it->second->finished;
}

bool RunnerImpl::WaitUntilInactive(int64_t id, int timeout_ms) const {
  std::unique_lock lock(mutex_);
  return wake_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
    auto it = active_.find(id);
    return it == active_.end() || it->second->finished;
  });
}

void RunnerImpl::RunOnPool(const std::function<void(std::stop_token)>& work) {
  const std::stop_token stop = shutdown_.get_token();
  pool_->ParallelFor(1, [&](size_t) { work(stop); });
}

int RunnerImpl::active() const {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (const auto& [id, flags] : active_) n += flags->finished ? 0 : 1;
  return n;
}

Runner::Runner(const RunnerOptions& options, store::Store& store, Metrics& metrics)
    : impl_(std::make_unique<RunnerImpl>(options, store, metrics)) {}

Runner::~Runner() {
  impl_->Stop(0);
  impl_->JoinAll();
}

void Runner::Start() { impl_->Start(); }
bool Runner::Stop(int grace_ms) { return impl_->Stop(grace_ms); }
void Runner::Notify(int64_t id) { impl_->Notify(id); }
bool Runner::IsActive(int64_t id) const { return impl_->IsActive(id); }
int Runner::active() const { return impl_->active(); }
bool Runner::WaitUntilInactive(int64_t id, int timeout_ms) const {
  return impl_->WaitUntilInactive(id, timeout_ms);
}
std::optional<std::string> Runner::StoreFault() const { return impl_->StoreFault(); }
void Runner::RunOnPool(const std::function<void(std::stop_token)>& work) { impl_->RunOnPool(work); }
base::Result<nlohmann::json> Runner::TestPolicy(const jobs::PolicyTestPlan& plan, std::stop_token stop) {
  return impl_->TestPolicy(plan, std::move(stop));
}

}  // namespace server
