// Concurrency of the store: reads run on their own connections and never wait for the writer.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;
using testing::OpenOrDie;
using testing::TempDir;

// A one-shot signal between threads.
class Signal {
 public:
  void Notify() {
    std::lock_guard lock(mutex_);
    set_ = true;
    cv_.notify_all();
  }
  // Waits until notified or `timeout` passes (a guard against a hang, not a timing); true if notified.
  bool Wait(std::chrono::seconds timeout) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return set_; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool set_ = false;
};

// Generous: only a store whose reads wait for the writer comes near it.
constexpr std::chrono::seconds kHangGuard{20};

TEST(StoreConcurrencyTest, ReadsCompleteWhileAWriteTransactionIsOpen) {
  TempDir dir;
  Signal inside_commit;
  Signal reads_done;
  std::atomic<bool> hold{false};
  std::atomic<bool> released_by_timeout{false};
  StoreOptions options;
  // The hook runs inside the write transaction, with the write mutex held, just before COMMIT.
  options.before_commit_hook = [&](std::string_view operation) {
    if (!hold || operation != "CommitGeneration") return;
    inside_commit.Notify();
    if (!reads_done.Wait(kHangGuard)) released_by_timeout = true;
  };
  auto store = OpenOrDie(dir.File("t.db"), options);
  const int64_t job = store->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store->CommitGeneration(job, MakeCommit(1)).ok());

  // The writer thread commits generation 2 and stops inside its transaction.
  hold = true;
  std::thread writer([&] { EXPECT_TRUE(store->CommitGeneration(job, MakeCommit(2)).ok()); });
  ASSERT_TRUE(inside_commit.Wait(kHangGuard));

  // Meanwhile every read answers, from the last committed state (generation 1).
  EXPECT_EQ(store->GetJob(job).value().progress.generation, 1);
  EXPECT_EQ(store->ListGenerations(job).value().size(), 1u);
  EXPECT_EQ(store->LatestCheckpoint(job).value()->generation, 1);
  EXPECT_EQ(store->BestPolicy(job).value()->generation, 1);
  EXPECT_EQ(store->ListJobs({}).value().items.size(), 1u);
  EXPECT_EQ(store->IntegrityCheck().value(), "ok");
  // Reads from other threads too, several at once (each takes its own connection).
  std::vector<std::thread> readers;
  std::atomic<int> read_ok{0};
  for (int t = 0; t < 4; ++t) {
    readers.emplace_back([&] {
      if (store->GetJob(job).ok() && store->ListEvaluations(job).ok()) ++read_ok;
    });
  }
  for (std::thread& reader : readers) reader.join();
  EXPECT_EQ(read_ok.load(), 4);
  reads_done.Notify();
  writer.join();
  EXPECT_FALSE(released_by_timeout) << "the reads waited for the writer";

  // After the commit, reads see generation 2.
  EXPECT_EQ(store->GetJob(job).value().progress.generation, 2);
}

TEST(StoreConcurrencyTest, ManyReadersAndWritersMakeNoErrors) {
  // Two jobs commit generations on two threads while four threads read; nothing fails or is lost.
  TempDir dir;
  auto store = OpenOrDie(dir.File("t.db"));
  std::vector<int64_t> jobs;
  for (int j = 0; j < 2; ++j) {
    jobs.push_back(store->CreateJob(MakeJob()).value().id);
    ASSERT_TRUE(store->TransitionJob(jobs.back(), Move({JobState::kQueued}, JobState::kRunning)).ok());
  }
  constexpr int64_t kGenerations = 40;
  std::atomic<bool> writing{true};
  std::atomic<int> errors{0};
  std::vector<std::thread> threads;
  for (int64_t job : jobs) {
    threads.emplace_back([&, job] {
      for (int64_t g = 1; g <= kGenerations; ++g) {
        if (!store->CommitGeneration(job, MakeCommit(g)).ok()) ++errors;
      }
    });
  }
  std::vector<std::thread> readers;
  for (int t = 0; t < 4; ++t) {
    readers.emplace_back([&, t] {
      const int64_t job = jobs[static_cast<size_t>(t) % jobs.size()];
      int64_t last_seen = 0;
      while (writing) {
        Result<JobRecord> record = store->GetJob(job);
        Result<std::vector<GenerationStats>> history = store->ListGenerations(job);
        if (!record.ok() || !history.ok()) {
          ++errors;
          continue;
        }
        // Progress never goes back, and history is never behind the progress read before it.
        if (record->progress.generation < last_seen) ++errors;
        last_seen = record->progress.generation;
        if (static_cast<int64_t>(history->size()) < last_seen) ++errors;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  writing = false;
  for (std::thread& reader : readers) reader.join();
  EXPECT_EQ(errors.load(), 0);
  for (int64_t job : jobs) EXPECT_EQ(store->GetJob(job).value().progress.generation, kGenerations);
}

TEST(StoreConcurrencyTest, AWriteLockHeldElsewhereIsBusyNotAHang) {
  // A second Store on the file stands for another process. While the first holds a write transaction
  // open, the second's write fails with "busy" (after its busy timeout, 0 here), its reads still work,
  // and it writes normally once the lock is free.
  TempDir dir;
  const std::string path = dir.File("t.db");
  Signal inside_commit;
  Signal release;
  std::atomic<bool> hold{false};
  StoreOptions holder_options;
  holder_options.before_commit_hook = [&](std::string_view operation) {
    if (!hold || operation != "CreateJob") return;
    inside_commit.Notify();
    release.Wait(kHangGuard);
  };
  auto holder = OpenOrDie(path, holder_options);
  StoreOptions other_options;
  other_options.busy_timeout_ms = 0;
  auto other = OpenOrDie(path, other_options);

  hold = true;
  std::thread writer([&] { EXPECT_TRUE(holder->CreateJob(MakeJob("holder")).ok()); });
  ASSERT_TRUE(inside_commit.Wait(kHangGuard));
  Result<JobRecord> refused = other->CreateJob(MakeJob("other"));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, base::ErrorCode::kBusy) << refused.error().message;
  EXPECT_TRUE(other->ListJobs({}).value().items.empty());
  release.Notify();
  writer.join();

  EXPECT_TRUE(other->CreateJob(MakeJob("other")).ok());
  EXPECT_EQ(other->ListJobs({}).value().items.size(), 2u);
  EXPECT_EQ(other->IntegrityCheck().value(), "ok");
}

}  // namespace
}  // namespace store
