// Anomaly tests of the store in SQLite's style (STYLE.md §7): fail the Nth write step with an I/O
// error or a full disk, for N = 1, 2, 3, ... until a whole sequence of operations runs without reaching
// the Nth write. After every failure the error is io_error, the file passes integrity_check, every
// generation is all-or-nothing, and the same store carries on.
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;
using testing::RawDb;
using testing::TempDir;

// Which write to fail. Writes are counted only while `armed`; the Nth fails once.
struct FaultPlan {
  bool armed = false;
  int64_t fail_at = 0;
  InjectedFault kind = InjectedFault::kIoError;
  int64_t writes = 0;
  bool fired = false;
  std::string failed_sql;
};

// The store's hook for a plan. The store calls it with its write mutex held, so plain fields suffice.
FaultHook HookFor(std::shared_ptr<FaultPlan> plan) {
  return [plan](std::string_view sql) {
    if (!plan->armed) return InjectedFault::kNone;
    ++plan->writes;
    if (plan->fired || plan->writes != plan->fail_at) return InjectedFault::kNone;
    plan->fired = true;
    plan->failed_sql = std::string(sql);
    return plan->kind;
  };
}

// What the test expects the store to hold, updated after each successful operation.
struct Expected {
  int64_t job = 0;
  JobState state = JobState::kQueued;
  int64_t generation = 0;
  int64_t state_events = 0;
  int64_t policies_imported = 0;
  int64_t experiments = 0;
  int64_t experiment_id = 0;  // the last one created
};

constexpr int kEvaluationsPerGeneration = 3;
constexpr int kRetention = 2;

// Checks that the store's content is what `expected` says, all-or-nothing per generation.
void CheckConsistent(Store& store, const std::string& path, const Expected& expected,
                     const std::string& where) {
  SCOPED_TRACE(where);
  ASSERT_EQ(store.IntegrityCheck().value(), "ok");
  RawDb raw(path);
  ASSERT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
  ASSERT_TRUE(raw.Column("PRAGMA foreign_key_check").empty());

  // Imports and experiments are there exactly when their operation succeeded.
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM policies WHERE job_id IS NULL"), expected.policies_imported);
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM experiments"), expected.experiments);
  if (expected.job == 0) {
    EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM jobs"), 0);
    return;
  }

  JobRecord job = store.GetJob(expected.job).value();
  EXPECT_EQ(job.state, expected.state);
  const int64_t g = expected.generation;

  // Progress, history, checkpoints and evaluations agree on the last committed generation.
  EXPECT_EQ(job.progress.generation, g);
  std::vector<GenerationStats> history = store.ListGenerations(expected.job).value();
  ASSERT_EQ(static_cast<int64_t>(history.size()), g);
  for (int64_t i = 0; i < g; ++i) EXPECT_EQ(history[static_cast<size_t>(i)].generation, i + 1);
  std::vector<int64_t> checkpoints = store.ListCheckpointGenerations(expected.job).value();
  std::vector<int64_t> kept;
  for (int64_t c = std::max<int64_t>(1, g - kRetention); c <= g; ++c) kept.push_back(c);
  EXPECT_EQ(checkpoints, kept);
  EXPECT_EQ(static_cast<int64_t>(store.ListEvaluations(expected.job).value().size()),
            g * kEvaluationsPerGeneration);
  if (g > 0) {
    EXPECT_EQ(job.progress.evaluations, MakeCommit(g).stats.evaluations);
    EXPECT_EQ(store.LatestCheckpoint(expected.job).value()->state, MakeCommit(g).checkpoint->state);
  }

  // The best policy is that of the newest odd generation (the commits of odd generations carry one).
  std::optional<PolicyRecord> best = store.BestPolicy(expected.job).value();
  if (g == 0) {
    EXPECT_FALSE(best);
  } else {
    ASSERT_TRUE(best);
    EXPECT_EQ(best->generation, g % 2 == 1 ? g : g - 1);
  }

  // Exactly one state event per successful state change (creation included).
  EXPECT_EQ(
      raw.Int("SELECT COUNT(*) FROM events WHERE kind = 'state' AND job_id = " + FormatId(expected.job)),
      expected.state_events);
}

// One step of the sequence: runs an operation and, when it succeeds, updates the expectations.
using Step = std::function<Status(Store&, Expected&)>;

Step Transition(std::vector<JobState> from, JobState to) {
  return [from, to](Store& store, Expected& expected) -> Status {
    Result<JobRecord> job = store.TransitionJob(expected.job, Move(from, to));
    if (!job) return job.error();
    expected.state = to;
    ++expected.state_events;
    return Done{};
  };
}

Step Commit(int64_t generation) {
  return [generation](Store& store, Expected& expected) -> Status {
    Result<CommitOutcome> outcome = store.CommitGeneration(
        expected.job, MakeCommit(generation, kEvaluationsPerGeneration, generation % 2 == 1));
    if (!outcome) return outcome.error();
    expected.generation = generation;
    return Done{};
  };
}

// Create, start, commit, heartbeat, pause, extend, resume, commit, complete, import, experiment, delete it.
std::vector<Step> Sequence() {
  std::vector<Step> steps;
  steps.push_back([](Store& store, Expected& expected) -> Status {
    Result<JobRecord> job = store.CreateJob(MakeJob());
    if (!job) return job.error();
    expected.job = job->id;
    expected.state_events = 1;
    return Done{};
  });
  steps.push_back(Transition({JobState::kQueued}, JobState::kRunning));
  for (int64_t g = 1; g <= 4; ++g) steps.push_back(Commit(g));
  steps.push_back([](Store& store, Expected& expected) { return store.Heartbeat(expected.job); });
  steps.push_back(Transition({JobState::kRunning}, JobState::kPaused));
  steps.push_back([](Store& store, Expected& expected) -> Status {
    Result<JobRecord> job =
        store.UpdateJobSpec(expected.job, [](const JobRecord& stored) -> Result<SpecUpdate> {
          if (stored.state != JobState::kPaused) return Conflict("state", "not paused");
          SpecUpdate update;
          update.spec = stored.spec;
          update.spec["budget"]["generations"] = 20;
          return update;
        });
    if (!job) return job.error();
    return Done{};
  });
  steps.push_back(Transition({JobState::kPaused}, JobState::kRunning));
  steps.push_back(Commit(5));
  steps.push_back(Commit(6));
  steps.push_back(Transition({JobState::kRunning}, JobState::kCompleted));
  steps.push_back([](Store& store, Expected& expected) -> Status {
    NewPolicy policy;
    policy.policy = {{"genome", std::vector<double>(96, 0.25)}};
    Result<PolicyRecord> imported = store.ImportPolicy(policy);
    if (!imported) return imported.error();
    ++expected.policies_imported;
    return Done{};
  });
  steps.push_back([](Store& store, Expected& expected) -> Status {
    NewExperiment experiment;
    experiment.base = MakeJob().spec;
    experiment.runs = 2;
    experiment.arms.push_back(NewExperimentArm{{{"algorithm.name", "ccea"}}, {MakeJob("r0"), MakeJob("r1")}});
    Result<ExperimentRecord> created = store.CreateExperiment(experiment);
    if (!created) return created.error();
    ++expected.experiments;
    expected.experiment_id = created->id;
    return Done{};
  });
  // Deleting it frees its pages (incremental vacuum) in the same transaction.
  steps.push_back([](Store& store, Expected& expected) -> Status {
    if (Status deleted = store.DeleteExperiment(expected.experiment_id); !deleted) return deleted;
    --expected.experiments;
    return Done{};
  });
  return steps;
}

TEST(StoreFaultInjectionTest, EveryFailedWriteRollsBackAndTheStoreCarriesOn) {
  int64_t failures = 0;
  for (int64_t n = 1;; ++n) {
    SCOPED_TRACE("failing write " + std::to_string(n));
    ASSERT_LT(n, 10000) << "the sequence never completes";
    TempDir dir;
    const std::string path = dir.File("t.db");
    auto plan = std::make_shared<FaultPlan>();
    plan->fail_at = n;
    plan->kind = n % 2 == 1 ? InjectedFault::kIoError : InjectedFault::kDiskFull;
    StoreOptions options;
    options.checkpoint_retention = kRetention;
    options.fault_hook = HookFor(plan);
    auto store = testing::OpenOrDie(path, options);
    plan->armed = true;

    Expected expected;
    const std::vector<Step> steps = Sequence();
    for (size_t s = 0; s < steps.size(); ++s) {
      Status status = steps[s](*store, expected);
      if (status.ok()) continue;

      // The injected fault, reported as an I/O error; nothing of the operation is stored.
      ++failures;
      ASSERT_TRUE(plan->fired) << "step " << s << " failed on its own: " << status.error().message;
      EXPECT_EQ(status.error().code, base::ErrorCode::kIoError) << status.error().message;
      CheckConsistent(*store, path, expected,
                      "after failing step " + std::to_string(s) + " at " + plan->failed_sql);

      // The same store carries on: the step succeeds when retried.
      Status retried = steps[s](*store, expected);
      ASSERT_TRUE(retried.ok()) << retried.error().message;
    }
    CheckConsistent(*store, path, expected, "at the end");
    EXPECT_EQ(expected.generation, 6);
    EXPECT_EQ(expected.state, JobState::kCompleted);
    if (!plan->fired) break;  // the sequence has fewer than n writes: every write has been failed once
  }
  EXPECT_GT(failures, 20);  // the sequence has dozens of write steps, each one failed once
}

// The same file-level hook for a plan: counts the writer's file writes, syncs and truncates.
FileFaultHook FileHookFor(std::shared_ptr<FaultPlan> plan) { return HookFor(std::move(plan)); }

TEST(StoreFaultInjectionTest, FailedFileWritesAndSyncsInsideSqliteLeaveTheDatabaseConsistent) {
  // Deeper than the step hook: the Nth write, sync or truncate of a file fails inside SQLite (WAL frame
  // writes, the commit's fsync, checkpoints), so SQLite's own error paths run. An operation either
  // succeeds with all its effects (a failed checkpoint after a commit does not fail the commit) or
  // fails with io_error and none of them; the store carries on, and a fresh open sees the same.
  int64_t failures = 0;
  for (int64_t n = 1;; ++n) {
    SCOPED_TRACE("failing file operation " + std::to_string(n));
    ASSERT_LT(n, 10000) << "the sequence never completes";
    TempDir dir;
    const std::string path = dir.File("t.db");
    auto plan = std::make_shared<FaultPlan>();
    plan->fail_at = n;
    plan->kind = n % 2 == 1 ? InjectedFault::kIoError : InjectedFault::kDiskFull;
    StoreOptions options;
    options.checkpoint_retention = kRetention;
    options.file_fault_hook = FileHookFor(plan);
    Expected expected;
    {
      auto store = testing::OpenOrDie(path, options);
      plan->armed = true;
      const std::vector<Step> steps = Sequence();
      for (size_t s = 0; s < steps.size(); ++s) {
        Status status = steps[s](*store, expected);
        if (status.ok()) continue;
        ++failures;
        ASSERT_TRUE(plan->fired) << "step " << s << " failed on its own: " << status.error().message;
        EXPECT_EQ(status.error().code, base::ErrorCode::kIoError) << status.error().message;
        CheckConsistent(*store, path, expected,
                        "after failing step " + std::to_string(s) + " at " + plan->failed_sql);
        Status retried = steps[s](*store, expected);
        ASSERT_TRUE(retried.ok()) << retried.error().message;
      }
      CheckConsistent(*store, path, expected, "at the end");
      // Still armed: the fault may hit the checkpoint at close, leaving the WAL for the next open.
    }
    auto reopened = testing::OpenOrDie(path, StoreOptions{.checkpoint_retention = kRetention});
    CheckConsistent(*reopened, path, expected, "after reopening");
    if (!plan->fired) break;
  }
  EXPECT_GT(failures, 10);
}

TEST(StoreFaultInjectionTest, FailedMigrationLeavesAnEmptyFileThatOpensLater) {
  // The migrations are one transaction: a failed write inside them leaves the file at version 0 with
  // no tables, and the next open migrates it completely.
  for (int64_t n = 1;; ++n) {
    SCOPED_TRACE("failing write " + std::to_string(n));
    ASSERT_LT(n, 1000);
    TempDir dir;
    const std::string path = dir.File("t.db");
    auto plan = std::make_shared<FaultPlan>();
    plan->armed = true;
    plan->fail_at = n;
    StoreOptions options;
    options.fault_hook = HookFor(plan);
    Result<std::unique_ptr<Store>> store = Store::Open(path, options);
    if (store.ok()) {
      EXPECT_FALSE(plan->fired);
      EXPECT_GT(n, 10);  // the first migration has more than ten statements
      break;
    }
    EXPECT_EQ(store.error().code, base::ErrorCode::kIoError) << store.error().message;
    {
      RawDb raw(path);
      EXPECT_EQ(raw.Int("PRAGMA user_version"), 0);
      EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM sqlite_master"), 0);
      EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
    }
    auto reopened = testing::OpenOrDie(path);
    EXPECT_EQ(reopened->SchemaVersion().value(), Store::LatestSchemaVersion());
  }
}

}  // namespace
}  // namespace store
