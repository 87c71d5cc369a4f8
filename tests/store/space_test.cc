// Tests of the store's disk space (docs/store.md, "Disk space"): a delete gives its pages back to the
// file system, the -wal file stays under kWalLimitBytes between writes, a file from before incremental
// auto-vacuum is converted at open, and only the latest checkpoint of a job is kept.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "base/demand.h"
#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;
using testing::OpenOrDie;
using testing::RawDb;
using testing::SizeOrZero;
using testing::TempDir;

// A checkpoint of 300,000 doubles is about 2.7 MB of MessagePack (9 bytes a double).
constexpr int kBigCheckpointDoubles = 300000;

// A running job of `store` with `generations` generations committed, each with a checkpoint of
// `checkpoint_doubles` doubles; returns its id.
int64_t JobWithCheckpoints(Store& store, int64_t generations, int checkpoint_doubles) {
  const int64_t job = store.CreateJob(MakeJob()).value().id;
  BASE_DEMAND(store.TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  for (int64_t g = 1; g <= generations; ++g) {
    BASE_DEMAND(store.CommitGeneration(job, MakeCommit(g, 3, true, checkpoint_doubles)).ok());
  }
  return job;
}

TEST(StoreSpaceTest, DeletingABigJobShrinksTheFileToWhatRemains) {
  // Two jobs, one with big checkpoints kept 4 at a time (about 11 MB); deleting it leaves a file of
  // exactly the pages still in use (no free page), and an empty WAL.
  TempDir dir;
  const std::string path = dir.File("t.db");
  std::unique_ptr<Store> store = OpenOrDie(path, StoreOptions{.checkpoint_retention = 3});
  const int64_t small = JobWithCheckpoints(*store, 3, 16);
  const int64_t big = JobWithCheckpoints(*store, 6, kBigCheckpointDoubles);
  ASSERT_TRUE(store->TransitionJob(big, Move({JobState::kRunning}, JobState::kPaused)).ok());
  const int64_t used_before = store->Size().value().used_bytes;
  ASSERT_GT(used_before, 10'000'000);

  ASSERT_TRUE(store->DeleteJob(big).ok());
  const StoreSize after = store->Size().value();
  EXPECT_EQ(after.free_bytes, 0);
  EXPECT_LT(after.used_bytes, 200'000);  // the small job: a few dozen pages
  EXPECT_EQ(SizeOrZero(path), after.used_bytes);
  EXPECT_EQ(SizeOrZero(path + "-wal"), 0);
  EXPECT_EQ(store->GetJob(small).value().progress.generation, 3);
  EXPECT_EQ(store->IntegrityCheck().value(), "ok");
}

TEST(StoreSpaceTest, DeletingAnExperimentShrinksTheFile) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  std::unique_ptr<Store> store = OpenOrDie(path);
  NewExperiment experiment;
  experiment.base = MakeJob().spec;
  experiment.runs = 2;
  experiment.arms.push_back(NewExperimentArm{{{"name", "a"}}, {MakeJob(), MakeJob()}});
  const ExperimentRecord created = store->CreateExperiment(experiment).value();
  for (const ExperimentJob& link : created.jobs) {
    ASSERT_TRUE(store->TransitionJob(link.job_id, Move({JobState::kQueued}, JobState::kRunning)).ok());
    for (int64_t g = 1; g <= 2; ++g) {
      ASSERT_TRUE(store->CommitGeneration(link.job_id, MakeCommit(g, 3, true, kBigCheckpointDoubles)).ok());
    }
    ASSERT_TRUE(store->TransitionJob(link.job_id, Move({JobState::kRunning}, JobState::kCompleted)).ok());
  }
  ASSERT_GT(SizeOrZero(path) + SizeOrZero(path + "-wal"), 5'000'000);
  ASSERT_TRUE(store->DeleteExperiment(created.id).ok());
  EXPECT_EQ(store->Size().value().free_bytes, 0);
  EXPECT_LT(SizeOrZero(path), 200'000);
  EXPECT_EQ(SizeOrZero(path + "-wal"), 0);
}

TEST(StoreSpaceTest, TheWalStaysUnderItsBoundBetweenWrites) {
  // Commits of about 2.7 MB each: without a bound the WAL grows past kWalLimitBytes (and stays at its
  // high-water mark); with it, it is at most kWalLimitBytes after every write. One commit larger than
  // the bound (a 10 MB checkpoint) is truncated right after it.
  TempDir dir;
  const std::string path = dir.File("t.db");
  std::unique_ptr<Store> store = OpenOrDie(path);
  const int64_t job = store->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  int64_t largest = 0;
  for (int64_t g = 1; g <= 12; ++g) {
    const int doubles = g == 7 ? 4 * kBigCheckpointDoubles : kBigCheckpointDoubles;
    ASSERT_TRUE(store->CommitGeneration(job, MakeCommit(g, 3, true, doubles)).ok());
    const int64_t wal = SizeOrZero(path + "-wal");
    EXPECT_LE(wal, kWalLimitBytes) << "after generation " << g;
    largest = std::max(largest, wal);
  }
  EXPECT_GT(largest, kWalLimitBytes / 4);  // the WAL was in use, not bypassed
  RawDb raw(path);
  EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
  EXPECT_EQ(raw.Int("SELECT max(generation) FROM generations"), 12);
}

TEST(StoreSpaceTest, OnlyTheLatestCheckpointIsKeptAndItReusesThePagesOfTheOneBefore) {
  // Each commit replaces the job's checkpoint in its transaction: the database holds one checkpoint's
  // pages (about 2.7 MB), with no free page left behind, after every generation.
  TempDir dir;
  std::unique_ptr<Store> store = OpenOrDie(dir.File("t.db"));
  const int64_t job = JobWithCheckpoints(*store, 1, kBigCheckpointDoubles);
  const StoreSize first = store->Size().value();
  for (int64_t g = 2; g <= 5; ++g) {
    ASSERT_TRUE(store->CommitGeneration(job, MakeCommit(g, 3, true, kBigCheckpointDoubles)).ok());
    const StoreSize now = store->Size().value();
    EXPECT_EQ(now.free_bytes, 0) << "generation " << g;
    EXPECT_LT(now.used_bytes, first.used_bytes + 100'000) << "generation " << g;  // history rows only
  }
  EXPECT_EQ(store->ListCheckpointGenerations(job).value(), (std::vector<int64_t>{5}));
  EXPECT_EQ(store->LatestCheckpoint(job).value()->generation, 5);
}

TEST(StoreSpaceTest, OpeningPrunesCheckpointsAnEarlierVersionKept) {
  // A file written with 4 checkpoints per job (the retention before issue 18) keeps only each job's
  // latest once opened with the default, and its pages are given back.
  TempDir dir;
  const std::string path = dir.File("t.db");
  int64_t first = 0, second = 0;
  {
    std::unique_ptr<Store> store = OpenOrDie(path, StoreOptions{.checkpoint_retention = 3});
    first = JobWithCheckpoints(*store, 6, kBigCheckpointDoubles / 4);
    second = JobWithCheckpoints(*store, 2, 16);
    ASSERT_EQ(store->ListCheckpointGenerations(first).value(), (std::vector<int64_t>{3, 4, 5, 6}));
  }
  const int64_t before = SizeOrZero(path);
  std::unique_ptr<Store> store = OpenOrDie(path);
  EXPECT_EQ(store->ListCheckpointGenerations(first).value(), (std::vector<int64_t>{6}));
  EXPECT_EQ(store->ListCheckpointGenerations(second).value(), (std::vector<int64_t>{2}));
  EXPECT_EQ(store->Size().value().free_bytes, 0);
  ASSERT_TRUE(store->Close().ok());
  EXPECT_LT(SizeOrZero(path), before / 2);
}

TEST(StoreSpaceTest, AFileWithoutAutoVacuumIsConvertedAtOpen) {
  // A file as earlier versions made it (auto_vacuum = NONE), with free pages left by a delete: opening
  // it converts it (one VACUUM) and keeps every row.
  TempDir dir;
  const std::string path = dir.File("t.db");
  int64_t kept = 0;
  {
    std::unique_ptr<Store> store = OpenOrDie(path);
    kept = JobWithCheckpoints(*store, 3, 16);
    ASSERT_TRUE(store->Close().ok());
  }
  {
    RawDb raw(path);
    raw.Exec("PRAGMA auto_vacuum = NONE; VACUUM");
    raw.Exec(
        "CREATE TABLE filler (x BLOB); INSERT INTO filler VALUES (zeroblob(4000000)); DROP TABLE filler");
    ASSERT_EQ(raw.Int("PRAGMA auto_vacuum"), 0);
    ASSERT_GT(raw.Int("PRAGMA freelist_count"), 900);
  }
  std::unique_ptr<Store> store = OpenOrDie(path);
  EXPECT_EQ(store->Size().value().free_bytes, 0);
  EXPECT_EQ(store->GetJob(kept).value().progress.generation, 3);
  EXPECT_EQ(store->IntegrityCheck().value(), "ok");
  ASSERT_TRUE(store->Close().ok());
  RawDb raw(path);
  EXPECT_EQ(raw.Int("PRAGMA auto_vacuum"), 2);  // incremental
  EXPECT_LT(SizeOrZero(path), 1'000'000);
}

}  // namespace
}  // namespace store
