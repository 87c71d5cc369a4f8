#include "server/mpi.h"

#include <spdlog/spdlog.h>

#include <cstdlib>

#ifdef TENSEGRITY_HAVE_MPI
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <list>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "optim/evaluator.h"
#endif

namespace server {

#ifndef TENSEGRITY_HAVE_MPI

bool MpiBuilt() { return false; }
MpiWorld InitMpi(int*, char***) { return {}; }
void FinalizeMpi(const MpiWorld&) {}
std::shared_ptr<MpiEvaluator> StartMpiEvaluator(const MpiWorld&, double) { return nullptr; }
int ServeMpiTasks(const MpiWorld&, int) {
  spdlog::error("this tensegrityd was built without MPI");
  return 1;
}

#else

namespace {

constexpr int kTag = 11;
// Set-ups a rank holds at most; past it rank 0 tells it to forget them all (TaskMessage::reset).
constexpr size_t kMaxHeldSetups = 256;
// How long a communicator loop sleeps when nothing happened, doubling from the first to the second.
// Rank 0 sleeps no longer than the first while tasks are out: each result it notices late delays the
// slot's next task by as much (at 5 ms, 0.13-0.19 s a generation of 12 tasks; docs/mpi.md).
constexpr auto kIdleFirst = std::chrono::microseconds(50);
constexpr auto kIdleMost = std::chrono::milliseconds(5);
// An evaluator with a free slot looks for its next task every kIdleFirst for this long after it returned
// a result (rank 0 answers a result with the slot's next task, if it has one).
constexpr auto kExpectTaskWithin = std::chrono::milliseconds(20);
// How often rank 0's watchdog looks at the ranks, at most.
constexpr auto kWatchdogTick = std::chrono::milliseconds(20);

using Clock = std::chrono::steady_clock;

// Sends without blocking (a large set-up would otherwise wait for its receiver), each message's bytes
// kept until MPI has sent them. Thread safety: none (the communicator thread's).
class Outbox {
 public:
  void Send(int rank, std::string bytes) {
    pending_.push_back({std::move(bytes), MPI_REQUEST_NULL});
    Pending& p = pending_.back();
    MPI_Isend(p.bytes.data(), static_cast<int>(p.bytes.size()), MPI_BYTE, rank, kTag, MPI_COMM_WORLD,
              &p.request);
  }
  // Forgets the messages sent; true when none is left.
  bool Progress() {
    for (auto it = pending_.begin(); it != pending_.end();) {
      int done = 0;
      MPI_Test(&it->request, &done, MPI_STATUS_IGNORE);
      it = done ? pending_.erase(it) : std::next(it);
    }
    return pending_.empty();
  }
  void Flush() {
    for (Pending& p : pending_) MPI_Wait(&p.request, MPI_STATUS_IGNORE);
    pending_.clear();
  }

 private:
  struct Pending {
    std::string bytes;
    MPI_Request request;
  };
  std::list<Pending> pending_;  // stable addresses for MPI
};

struct Received {
  int rank = 0;
  std::optional<jobs::Message> message;  // none: the bytes did not decode
};

Received ReceiveFrom(const MPI_Status& status) {
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  std::string bytes(static_cast<size_t>(count), '\0');
  MPI_Recv(bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, kTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  Received received{status.MPI_SOURCE, jobs::DecodeMessage(bytes)};
  if (!received.message)
    spdlog::error("mpi: an undecodable message of {} bytes from rank {}", count, status.MPI_SOURCE);
  return received;
}

// The next message of any rank if one has arrived.
std::optional<Received> Poll() {
  int flag = 0;
  MPI_Status status;
  MPI_Iprobe(MPI_ANY_SOURCE, kTag, MPI_COMM_WORLD, &flag, &status);
  if (!flag) return std::nullopt;
  return ReceiveFrom(status);
}

// The next message, waiting for it.
Received Receive() {
  MPI_Status status;
  MPI_Probe(MPI_ANY_SOURCE, kTag, MPI_COMM_WORLD, &status);
  return ReceiveFrom(status);
}

// The end of a communicator thread that met an exception: the MPI job cannot go on (its tasks would
// wait for ever), so it ends, as when a rank dies (docs/mpi.md: restart resumes from the checkpoints).
[[noreturn]] void AbortJob(const char* where) {
  try {
    throw;
  } catch (const std::exception& e) {
    spdlog::critical("mpi: {}: {}", where, e.what());
  } catch (...) {
    spdlog::critical("mpi: {}: unknown exception", where);
  }
  spdlog::default_logger()->flush();
  MPI_Abort(MPI_COMM_WORLD, 1);
  std::abort();
}

// ---- rank 0 --------------------------------------------------------------------------------------

class MpiEvaluatorImpl final : public MpiEvaluator {
 public:
  MpiEvaluatorImpl(const MpiWorld& world, std::vector<int> threads, double watchdog_s)
      : world_(world),
        watchdog_s_(watchdog_s),
        free_(std::move(threads)),
        held_(static_cast<size_t>(world.size)),
        heard_(static_cast<size_t>(world.size), Clock::now()),
        pinged_(static_cast<size_t>(world.size), Clock::now()),
        silent_(static_cast<size_t>(world.size), false) {
    for (int t : free_) slots_ += t;
    thread_ = std::thread([this] {
      try {
        Loop();
      } catch (...) {
        AbortJob("the communicator thread");
      }
    });
  }
  ~MpiEvaluatorImpl() override { Shutdown(); }

  int ranks() const override { return world_.size; }
  int slots() const override { return slots_; }
  double watchdog_s() const override { return watchdog_s_; }

  std::vector<jobs::SilentRank> SilentRanks() const override {
    std::lock_guard lock(mutex_);
    const auto now = Clock::now();
    std::vector<jobs::SilentRank> silent;
    for (int rank = 1; rank < world_.size; ++rank) {
      if (silent_[static_cast<size_t>(rank)])
        silent.push_back({rank, Seconds(now - heard_[static_cast<size_t>(rank)])});
    }
    return silent;
  }

  void Watch(jobs::WatchHandlers handlers) override {
    std::lock_guard lock(watch_mutex_);
    handlers_ = std::move(handlers);
  }

  jobs::TaskOutcome Run(const jobs::EncodedSetup& setup, std::span<const double> genome, uint64_t seed,
                        std::stop_token stop) override {
    auto task = std::make_shared<Task>();
    task->setup = setup;
    task->genome.assign(genome.begin(), genome.end());
    task->seed = seed;
    task->stop = stop;
    std::unique_lock lock(mutex_);
    if (stopping_) return Stopped();
    task->id = next_id_++;
    queue_.push_back(task);
    wake_.notify_one();
    done_.wait(lock, stop, [&] { return task->done; });
    if (task->done) return task->outcome;
    // Stopped first: off the queue, or cancelled where it runs (its result is then dropped).
    const auto queued = std::find(queue_.begin(), queue_.end(), task);
    if (queued != queue_.end()) {
      queue_.erase(queued);
    } else {
      cancels_.push_back(task->id);
      wake_.notify_one();
    }
    return Stopped();
  }

  void Shutdown() override {
    {
      std::lock_guard lock(mutex_);
      if (!thread_.joinable()) return;
      stopping_ = true;
      // Whatever still waits ends as stopped: nothing of it is kept, its job resumes at the next start.
      for (auto& task : queue_) Finish(*task, Stopped());
      for (auto& [id, task] : running_) Finish(*task, Stopped());
      queue_.clear();
    }
    wake_.notify_one();
    done_.notify_all();
    thread_.join();
  }

 private:
  struct Task {
    uint64_t id = 0;
    jobs::EncodedSetup setup;
    std::vector<double> genome;
    uint64_t seed = 0;
    std::stop_token stop;  // the caller's: the watchdog names it when the task cannot end by itself
    int rank = 0;
    bool done = false;
    bool reported = false;  // queued while no rank answers, and named to the watcher
    jobs::TaskOutcome outcome;
  };

  // What one watchdog round found, to act on outside the lock.
  struct WatchRound {
    std::vector<int> pings;  // ranks to ask
    std::vector<std::pair<jobs::SilentRank, std::vector<std::stop_token> > > silent;
    std::vector<int> answers;  // ranks silent before that answered again
  };

  static double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

  static jobs::TaskOutcome Stopped() { return jobs::TaskOutcome{jobs::TaskStatus::kStopped, {}, 0.0, 0, ""}; }
  static void Finish(Task& task, jobs::TaskOutcome outcome) {
    if (task.done) return;
    task.outcome = std::move(outcome);
    task.done = true;
  }

  // The free evaluator with the most free slots (-1: none); a silent rank gets nothing.
  int FreeRank() const {
    int best = -1;
    for (int rank = 1; rank < world_.size; ++rank) {
      if (silent_[static_cast<size_t>(rank)]) continue;
      if (free_[rank] > 0 && (best < 0 || free_[rank] > free_[best])) best = rank;
    }
    return best;
  }

  // Under the lock: the watchdog's round at `now`. A rank not heard from for a quarter of the watchdog's
  // time is pinged (at most once a quarter); one not heard from for all of it is silent: it gets no more
  // tasks, and the callers waiting for the tasks it holds are named. While every evaluator is silent,
  // the callers of queued tasks are named too (each task once).
  WatchRound Watchdog(Clock::time_point now) {
    WatchRound round;
    if (watchdog_s_ <= 0) return round;
    const auto limit =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(watchdog_s_));
    const auto interval = limit / 4;
    int first_silent = 0;
    for (int rank = 1; rank < world_.size; ++rank) {
      const auto r = static_cast<size_t>(rank);
      const auto silence = now - heard_[r];
      if (silence >= interval && now - pinged_[r] >= interval) {
        round.pings.push_back(rank);
        pinged_[r] = now;
      }
      if (!silent_[r] && silence >= limit) {
        silent_[r] = true;
        std::vector<std::stop_token> waiting;
        for (const auto& [id, task] : running_) {
          if (task->rank == rank && !task->done) waiting.push_back(task->stop);
        }
        round.silent.push_back({jobs::SilentRank{rank, Seconds(silence)}, std::move(waiting)});
      }
      if (silent_[r] && first_silent == 0) first_silent = rank;
    }
    if (first_silent > 0 && std::find(silent_.begin() + 1, silent_.end(), false) == silent_.end()) {
      std::vector<std::stop_token> waiting;
      for (auto& task : queue_) {
        if (task->reported) continue;
        task->reported = true;
        waiting.push_back(task->stop);
      }
      const auto r = static_cast<size_t>(first_silent);
      if (!waiting.empty())
        round.silent.push_back({jobs::SilentRank{first_silent, Seconds(now - heard_[r])}, waiting});
    }
    return round;
  }

  // Outside the lock: pings the ranks, logs and tells the watcher.
  void Act(WatchRound& round, Outbox& outbox) {
    for (int rank : round.pings) outbox.Send(rank, jobs::EncodeMessage(jobs::PingMessage{}));
    if (round.silent.empty() && round.answers.empty()) return;
    std::lock_guard lock(watch_mutex_);
    for (const auto& [rank, waiting] : round.silent) {
      spdlog::warn(
          "mpi: rank {} has answered nothing for {:.1f} s (watchdog {} s): it gets no more tasks, and "
          "{} waiting evaluation(s) are abandoned",
          rank.rank, rank.silent_s, watchdog_s_, waiting.size());
      if (handlers_.silent) handlers_.silent(rank, waiting);
    }
    for (int rank : round.answers) {
      spdlog::info("mpi: rank {} answers again", rank);
      if (handlers_.answers) handlers_.answers(rank);
    }
  }

  // Under the lock: the messages to send now (cancels, then queued tasks for the free slots).
  std::vector<std::pair<int, std::string> > TakeSends() {
    std::vector<std::pair<int, std::string> > sends;
    for (uint64_t id : cancels_) {
      const auto it = running_.find(id);
      if (it != running_.end())
        sends.emplace_back(it->second->rank, jobs::EncodeMessage(jobs::CancelMessage{id}));
    }
    cancels_.clear();
    for (int rank = FreeRank(); rank > 0 && !queue_.empty(); rank = FreeRank()) {
      std::shared_ptr<Task> task = std::move(queue_.front());
      queue_.pop_front();
      --free_[rank];
      task->rank = rank;
      running_[task->id] = task;
      jobs::TaskMessage message;
      message.id = task->id;
      message.key = task->setup.key;
      message.genome = task->genome;
      message.seed = task->seed;
      std::set<uint64_t>& held = held_[static_cast<size_t>(rank)];
      if (!held.contains(task->setup.key)) {
        if (held.size() >= kMaxHeldSetups) {
          held.clear();
          message.reset = true;
        }
        held.insert(task->setup.key);
        message.setup = task->setup.text;
      }
      sends.emplace_back(rank, jobs::EncodeMessage(message));
    }
    return sends;
  }

  // A message from a rank (any message, even one that does not decode, says it lives); takes the lock.
  void OnMessage(const Received& received, WatchRound& round) {
    std::lock_guard lock(mutex_);
    const auto r = static_cast<size_t>(received.rank);
    if (r < heard_.size()) {
      heard_[r] = Clock::now();
      if (silent_[r]) {
        silent_[r] = false;
        round.answers.push_back(received.rank);
      }
    }
    if (!received.message) return;
    const auto* result = std::get_if<jobs::ResultMessage>(&*received.message);
    if (!result) return;
    const auto it = running_.find(result->id);
    if (it == running_.end()) return;
    ++free_[it->second->rank];
    Finish(*it->second, jobs::TaskOutcome{result->status, result->evaluation, result->seconds, received.rank,
                                          result->error});
    running_.erase(it);
    done_.notify_all();
  }

  void Loop() {
    Outbox outbox;
    Clock::duration idle = kIdleFirst;
    Clock::time_point last_watch = Clock::now();
    for (;;) {
      std::vector<std::pair<int, std::string> > sends;
      bool stopping = false;
      {
        std::lock_guard lock(mutex_);
        stopping = stopping_;
        if (!stopping) sends = TakeSends();
      }
      if (stopping) break;
      for (auto& [rank, bytes] : sends) outbox.Send(rank, std::move(bytes));
      outbox.Progress();
      bool received = false;
      WatchRound round;
      while (auto message = Poll()) {
        received = true;
        OnMessage(*message, round);
      }
      // The watchdog, every kWatchdogTick at most.
      const auto now = Clock::now();
      if (now - last_watch >= kWatchdogTick) {
        last_watch = now;
        std::lock_guard lock(mutex_);
        WatchRound found = Watchdog(now);
        round.pings = std::move(found.pings);
        round.silent = std::move(found.silent);
      }
      Act(round, outbox);
      if (!sends.empty() || received) {
        idle = kIdleFirst;
        continue;
      }
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, idle, [&] { return stopping_ || !queue_.empty() || !cancels_.empty(); });
      idle = running_.empty() ? std::min<Clock::duration>(idle * 2, kIdleMost) : kIdleFirst;
    }
    // The stop message to every evaluator; each answers with one when its tasks have ended. With the
    // watchdog, a rank that has not answered within its time (a stopped process) ends the MPI job: MPI
    // could not finalise with it (the jobs were stopped first and resume at the next start).
    for (int rank = 1; rank < world_.size; ++rank)
      outbox.Send(rank, jobs::EncodeMessage(jobs::StopMessage{}));
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(watchdog_s_));
    std::set<int> left;
    while (static_cast<int>(left.size()) < world_.size - 1) {
      outbox.Progress();
      auto received = Poll();
      if (!received) {
        if (watchdog_s_ > 0 && Clock::now() > deadline) {
          std::string missing;
          for (int rank = 1; rank < world_.size; ++rank) {
            if (!left.contains(rank)) missing += (missing.empty() ? "" : ", ") + std::to_string(rank);
          }
          spdlog::critical(
              "mpi: rank(s) {} did not answer the stop message within {} s (watchdog); ending the "
              "MPI job",
              missing, watchdog_s_);
          spdlog::default_logger()->flush();
          MPI_Abort(MPI_COMM_WORLD, 1);
          std::abort();
        }
        std::this_thread::sleep_for(kIdleFirst);
        continue;
      }
      if (received->message && std::holds_alternative<jobs::StopMessage>(*received->message))
        left.insert(received->rank);
    }
    outbox.Flush();
    spdlog::info("mpi: {} evaluator rank(s) stopped", left.size());
  }

  const MpiWorld world_;
  const double watchdog_s_;  // 0: no watchdog
  int slots_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable_any done_;  // a task is done
  std::condition_variable_any wake_;  // the communicator has something to send
  std::deque<std::shared_ptr<Task> > queue_;
  std::map<uint64_t, std::shared_ptr<Task> > running_;  // sent, not returned (cancelled ones too)
  std::vector<uint64_t> cancels_;
  std::vector<int> free_;                  // free slots per rank (rank 0: none)
  std::vector<std::set<uint64_t> > held_;  // the set-up keys each rank holds
  std::vector<Clock::time_point> heard_;   // when each rank's last message arrived
  std::vector<Clock::time_point> pinged_;  // when each rank was last pinged
  std::vector<bool> silent_;               // the ranks the watchdog found silent (until they answer)
  uint64_t next_id_ = 1;
  bool stopping_ = false;
  std::mutex watch_mutex_;  // held while the handlers run, and to replace them
  jobs::WatchHandlers handlers_;
  std::thread thread_;
};

}  // namespace

bool MpiBuilt() { return true; }

MpiWorld InitMpi(int* argc, char*** argv) {
  MpiWorld world;
  if (!std::getenv("OMPI_COMM_WORLD_SIZE") && !std::getenv("PMIX_RANK") && !std::getenv("PMI_RANK"))
    return world;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
  world.initialised = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &world.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &world.size);
  if (provided < MPI_THREAD_SERIALIZED) {
    spdlog::critical("mpi: MPI_Init_thread granted thread level {}, MPI_THREAD_SERIALIZED is needed",
                     provided);
    MPI_Abort(MPI_COMM_WORLD, 1);
    std::exit(1);
  }
  if (world.rank == 0) spdlog::info("mpi: rank 0 of {} (thread level {})", world.size, provided);
  return world;
}

void FinalizeMpi(const MpiWorld& world) {
  if (world.initialised) MPI_Finalize();
}

std::shared_ptr<MpiEvaluator> StartMpiEvaluator(const MpiWorld& world, double watchdog_s) {
  if (world.size <= 1) return nullptr;
  std::vector<int> threads(static_cast<size_t>(world.size), 0);
  for (int hellos = 0; hellos < world.size - 1;) {
    const Received received = Receive();
    const auto* hello = received.message ? std::get_if<jobs::HelloMessage>(&*received.message) : nullptr;
    if (!hello || threads[static_cast<size_t>(received.rank)] != 0) continue;
    threads[static_cast<size_t>(received.rank)] = hello->threads;
    ++hellos;
  }
  auto evaluator = std::make_shared<MpiEvaluatorImpl>(world, threads, watchdog_s);
  spdlog::info("mpi: {} evaluator rank(s), {} evaluation slots, watchdog {}", world.size - 1,
               evaluator->slots(), watchdog_s > 0 ? std::to_string(watchdog_s) + " s" : std::string("off"));
  return evaluator;
}

// ---- ranks 1..N-1 --------------------------------------------------------------------------------

int ServeMpiTasks(const MpiWorld& world, int threads) {
  // Declared before the pool: its tasks use them until the pool has joined.
  sim::SettledCache cache;
  std::map<uint64_t, base::Result<std::shared_ptr<const jobs::TaskSetup> > > setups;
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<jobs::ResultMessage> done;                            // guarded by mutex
  std::map<uint64_t, std::shared_ptr<std::stop_source> > running;  // the communicator's
  Outbox outbox;
  bool stopping = false;
  try {
    // Declared before the pool, whose tasks call it until the pool has joined.
    auto finished = [&](jobs::ResultMessage result) {
      std::lock_guard lock(mutex);
      done.push_back(std::move(result));
      wake.notify_one();
    };
    optim::ThreadPool pool(threads);
    outbox.Send(0, jobs::EncodeMessage(jobs::HelloMessage{pool.size()}));
    auto on_task = [&](jobs::TaskMessage& task) {
      if (task.reset) setups.clear();
      if (!task.setup.empty()) {
        auto setup = jobs::DecodeSetup(task.setup);
        if (setup) {
          setups.insert_or_assign(task.key,
                                  std::make_shared<const jobs::TaskSetup>(std::move(setup).value()));
        } else {
          setups.insert_or_assign(task.key, setup.error());
        }
      }
      const auto it = setups.find(task.key);
      std::string error = it == setups.end() ? "rank " + std::to_string(world.rank) + " holds no such set-up"
                          : !it->second.ok() ? "the set-up is invalid: " + it->second.error().field + ": " +
                                                   it->second.error().message
                                             : jobs::TaskGenomeError(**it->second, task.genome).value_or("");
      if (!error.empty()) {
        finished(jobs::ResultMessage{task.id, jobs::TaskStatus::kFailed, {}, 0.0, std::move(error)});
        return;
      }
      auto stop = std::make_shared<std::stop_source>();
      running[task.id] = stop;
      pool.Submit([&finished, &cache, setup = *it->second, stop, id = task.id,
                   genome = std::move(task.genome), seed = task.seed] {
        jobs::ResultMessage result{id, jobs::TaskStatus::kOk, {}, 0.0, ""};
        const auto start = Clock::now();
        try {
          result.evaluation = jobs::RunTask(*setup, genome, seed, &cache, stop->get_token());
          if (result.evaluation.stopped) result.status = jobs::TaskStatus::kStopped;
        } catch (const std::exception& e) {
          result.status = jobs::TaskStatus::kFailed;
          result.error = e.what();
        } catch (...) {
          result.status = jobs::TaskStatus::kFailed;
          result.error = "unknown exception";
        }
        result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
        try {
          finished(std::move(result));
        } catch (...) {
          AbortJob("an evaluator thread");
        }
      });
    };

    Clock::duration idle = kIdleFirst;
    Clock::time_point last_result;
    for (;;) {
      bool active = false;
      while (auto received = Poll()) {
        active = true;
        if (!received->message) continue;
        if (auto* task = std::get_if<jobs::TaskMessage>(&*received->message)) {
          on_task(*task);
        } else if (const auto* cancel = std::get_if<jobs::CancelMessage>(&*received->message)) {
          const auto it = running.find(cancel->id);
          if (it != running.end()) it->second->request_stop();
        } else if (std::holds_alternative<jobs::PingMessage>(*received->message)) {
          outbox.Send(0,
                      jobs::EncodeMessage(jobs::PingMessage{}));  // the watchdog's question, answered at once
        } else if (std::holds_alternative<jobs::StopMessage>(*received->message)) {
          stopping = true;
          for (auto& [id, stop] : running) stop->request_stop();
        }
      }
      std::deque<jobs::ResultMessage> results;
      {
        std::lock_guard lock(mutex);
        results.swap(done);
      }
      for (jobs::ResultMessage& result : results) {
        running.erase(result.id);
        outbox.Send(0, jobs::EncodeMessage(result));
        active = true;
        last_result = Clock::now();
      }
      outbox.Progress();
      if (stopping && running.empty()) break;
      if (active) {
        idle = kIdleFirst;
        continue;
      }
      std::unique_lock lock(mutex);
      wake.wait_for(lock, idle, [&] { return !done.empty(); });
      // A free slot soon after a result: rank 0 is sending the next task; look for it no later than
      // kIdleFirst. Otherwise back off (a finished task wakes this loop at once).
      const bool expecting =
          static_cast<int>(running.size()) < pool.size() && Clock::now() - last_result < kExpectTaskWithin;
      idle = expecting ? kIdleFirst : std::min<Clock::duration>(idle * 2, kIdleMost);
    }
    outbox.Send(0, jobs::EncodeMessage(jobs::StopMessage{}));
    outbox.Flush();
  } catch (...) {
    AbortJob("an evaluator rank");
  }
  return 0;
}

#endif

}  // namespace server
