// Crash durability of the store: a child process commits generations and is killed with SIGKILL, at a
// random moment (the parent kills it after a random number of acknowledged commits) or at a random
// write step inside a transaction (the child kills itself from the fault hook, i.e. mid-checkpoint).
// After every kill the file passes integrity_check, every acknowledged generation is present, and every
// generation is all-or-nothing: history row, evaluations, checkpoint, best policy and progress agree.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <random>
#include <string>

#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;
using testing::OpenOrDie;
using testing::RawDb;
using testing::TempDir;

// Big enough that a commit spans many pages: 50 evaluations of 96 genes (38 kB) and a checkpoint of
// 4000 doubles (36 kB).
constexpr int kEvaluations = 50;
constexpr int kCheckpointDoubles = 4000;
constexpr int kRetention = 2;
constexpr int64_t kMaxGenerations = 100000;

GenerationCommit CrashCommit(int64_t generation) {
  return MakeCommit(generation, kEvaluations, /*with_policy=*/true, kCheckpointDoubles);
}

StoreOptions CrashOptions() {
  StoreOptions options;
  options.checkpoint_retention = kRetention;
  return options;
}

// The child: commits the job's next generations forever, writing each generation's number to `ack_fd`
// after its commit returned. With kill_at_write > 0 it SIGKILLs itself at that write step.
[[noreturn]] void RunChild(const std::string& path, int64_t job, int ack_fd, int64_t kill_at_write) {
  StoreOptions options = CrashOptions();
  if (kill_at_write > 0) {
    auto writes = std::make_shared<int64_t>(0);
    options.fault_hook = [writes, kill_at_write](std::string_view) {
      if (++*writes == kill_at_write) kill(getpid(), SIGKILL);
      return InjectedFault::kNone;
    };
  }
  Result<std::unique_ptr<Store>> opened = Store::Open(path, options);
  if (!opened.ok()) _exit(2);
  Store& store = **opened;
  // Each commit is built before the previous one is acknowledged, so that a kill right after an
  // acknowledgement tends to land inside the next commit's transaction rather than in building it.
  int64_t acknowledge = 0;
  for (;;) {
    Result<JobRecord> record = store.GetJob(job);
    if (!record.ok()) _exit(3);
    const int64_t generation = record->progress.generation + 1;
    if (generation > kMaxGenerations) _exit(0);
    const GenerationCommit commit = CrashCommit(generation);
    if (acknowledge > 0 && write(ack_fd, &acknowledge, sizeof acknowledge) != sizeof acknowledge) _exit(5);
    if (!store.CommitGeneration(job, commit).ok()) _exit(4);
    acknowledge = generation;
  }
}

// Checks the file after a kill; returns the last committed generation.
int64_t CheckAfterKill(const std::string& path, int64_t job, int64_t last_acknowledged) {
  auto store = OpenOrDie(path, CrashOptions());
  EXPECT_EQ(store->IntegrityCheck().value(), "ok");
  JobRecord record = store->GetJob(job).value();
  const int64_t g = record.progress.generation;
  EXPECT_GE(g, last_acknowledged) << "an acknowledged generation was lost";

  // History: rows 1..g, each exactly as committed.
  std::vector<GenerationStats> history = store->ListGenerations(job).value();
  EXPECT_EQ(static_cast<int64_t>(history.size()), g);
  for (size_t i = 0; i < history.size(); ++i) {
    const GenerationStats expected = CrashCommit(static_cast<int64_t>(i) + 1).stats;
    EXPECT_EQ(history[i].generation, expected.generation);
    EXPECT_EQ(history[i].mean_m, expected.mean_m);
  }

  // Evaluations: all of every committed generation, none of another.
  RawDb raw(path);
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM evaluations"), g * kEvaluations);
  EXPECT_EQ(raw.Int("SELECT COUNT(DISTINCT generation) FROM evaluations"), g);
  EXPECT_EQ(raw.Int("SELECT COALESCE(MAX(generation), 0) FROM evaluations"), g);

  // Checkpoints: the newest is g's, whole; retention holds.
  std::vector<int64_t> checkpoints = store->ListCheckpointGenerations(job).value();
  EXPECT_EQ(static_cast<int64_t>(checkpoints.size()), std::min<int64_t>(g, kRetention + 1));
  if (g > 0) {
    CheckpointRecord latest = store->LatestCheckpoint(job).value().value();
    EXPECT_EQ(latest.generation, g);
    EXPECT_EQ(latest.state, CrashCommit(g).checkpoint->state);
    EXPECT_EQ(store->BestPolicy(job).value()->generation, g);
    EXPECT_EQ(record.progress.evaluations, CrashCommit(g).stats.evaluations);
  }
  return g;
}

// Forks a child, lets it commit, kills it; returns the last generation the child acknowledged.
int64_t RunAndKill(const std::string& path, int64_t job, int acks_before_kill, int64_t kill_at_write,
                   int64_t last_acknowledged) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    RunChild(path, job, fds[1], kill_at_write);
  }
  close(fds[1]);

  // Wait for the acknowledgements (the child may die first when it kills itself).
  int64_t generation = 0;
  for (int i = 0; i < acks_before_kill; ++i) {
    if (read(fds[0], &generation, sizeof generation) != sizeof generation) break;
    last_acknowledged = generation;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child exited with " << status;

  // Acknowledgements written before the kill count too.
  while (read(fds[0], &generation, sizeof generation) == sizeof generation) last_acknowledged = generation;
  close(fds[0]);
  return last_acknowledged;
}

TEST(StoreCrashTest, KillNineLosesNothingAcknowledgedAndNoGenerationIsTorn) {
  TempDir dir(testing::TempFs::kDisk);  // a real file system, as the daemon's
  const std::string path = dir.File("t.db");
  int64_t job = 0;
  {
    // The parent holds no connection across fork().
    auto store = OpenOrDie(path, CrashOptions());
    job = store->CreateJob(MakeJob()).value().id;
    ASSERT_TRUE(store->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  }

  // A commit has about 56 write steps (50 evaluations, history, checkpoint, prune, policy, progress,
  // COMMIT); self-kills land anywhere in the first few commits.
  std::mt19937_64 rng(20130706);  // fixed seed: the kill points are the same on every run
  int64_t last_acknowledged = 0;
  int64_t committed = 0;
  for (int round = 0; round < 40; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    const bool self_kill = round % 2 == 1;
    const int acks = self_kill ? 1000 : static_cast<int>(rng() % 5);
    const int64_t kill_at_write = self_kill ? 1 + static_cast<int64_t>(rng() % 180) : 0;
    last_acknowledged = RunAndKill(path, job, acks, kill_at_write, last_acknowledged);
    committed = CheckAfterKill(path, job, last_acknowledged);
    ASSERT_FALSE(::testing::Test::HasFailure());
  }
  EXPECT_GT(committed, 20);  // the children made progress between kills
}

}  // namespace
}  // namespace store
