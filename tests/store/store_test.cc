// Tests of store/store.cc: opening, pragmas, migrations, schema versions, ids.
#include "store/store.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>

#include "store/migration.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::OpenOrDie;
using testing::RawDb;
using testing::TempDir;

TEST(StoreOpenTest, FreshDatabaseGetsLatestSchemaVersion) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  auto store = OpenOrDie(path);
  ASSERT_EQ(store->SchemaVersion().value(), Store::LatestSchemaVersion());

  // The version is in the file header and in schema_migrations, one row per migration.
  RawDb raw(path);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), Store::LatestSchemaVersion());
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM schema_migrations"), Store::LatestSchemaVersion());
  EXPECT_EQ(raw.Int("SELECT MAX(version) FROM schema_migrations"), Store::LatestSchemaVersion());
  EXPECT_EQ(store->IntegrityCheck().value(), "ok");
}

TEST(StoreOpenTest, ReopenIsANoOp) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  int64_t job_id = 0;
  {
    auto store = OpenOrDie(path);
    job_id = store->CreateJob(testing::MakeJob()).value().id;
  }
  std::string applied_at;
  {
    RawDb raw(path);
    applied_at = raw.Text("SELECT group_concat(applied_at) FROM schema_migrations");
  }

  // A second open applies nothing (the migration rows are untouched) and keeps the data.
  auto store = OpenOrDie(path);
  EXPECT_EQ(store->SchemaVersion().value(), Store::LatestSchemaVersion());
  EXPECT_EQ(store->GetJob(job_id).value().name, "job");
  RawDb raw(path);
  EXPECT_EQ(raw.Text("SELECT group_concat(applied_at) FROM schema_migrations"), applied_at);
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM schema_migrations"), Store::LatestSchemaVersion());
}

TEST(StoreOpenTest, NewerSchemaIsRefused) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  { OpenOrDie(path); }
  {
    RawDb raw(path);
    raw.Exec("PRAGMA user_version = " + std::to_string(Store::LatestSchemaVersion() + 1));
  }
  Result<std::unique_ptr<Store>> store = Store::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.error().code, base::ErrorCode::kUnsupportedSchema);
  EXPECT_NE(store.error().message.find("newer"), std::string::npos) << store.error().message;

  // Refusing changed nothing.
  RawDb raw(path);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), Store::LatestSchemaVersion() + 1);
}

TEST(StoreOpenTest, SchemaVersionOneMigratesKeepingItsRows) {
  // A database as a binary of schema version 1 left it: migration 001 only, one job with history.
  TempDir dir;
  const std::string path = dir.File("old.db");
  { std::ofstream empty(path); }  // an empty file is an empty SQLite database
  {
    RawDb raw(path);
    raw.Exec(std::string(internal::EmbeddedMigrations().front().sql));
    raw.Exec(
        "INSERT INTO schema_migrations VALUES (1, 'initial', '2026-01-01T00:00:00.000Z');"
        "INSERT INTO jobs (id, kind, name, spec, state, generation, evaluations, best_fitness_m, created_at, "
        "updated_at) VALUES (7, 'optimize', 'old', '{}', 'running', 1, 10, 2.5, '2026-01-01T00:00:00.000Z', "
        "'2026-01-01T00:00:00.000Z');"
        "INSERT INTO generations (job_id, generation, evaluations, best_m, best_so_far_m, mean_m, median_m, "
        "worst_m, wall_s) VALUES (7, 1, 10, 2.5, 2.5, 1, 1, 0, 0.5);"
        "PRAGMA user_version = 1;");
  }

  // Opening applies the newer migrations; the old rows read zero re-evaluations.
  auto store = OpenOrDie(path);
  EXPECT_EQ(store->SchemaVersion().value(), Store::LatestSchemaVersion());
  JobRecord job = store->GetJob(7).value();
  EXPECT_EQ(job.progress.evaluations, 10);
  EXPECT_EQ(job.progress.reevaluations, 0);
  std::vector<GenerationStats> history = store->ListGenerations(7).value();
  ASSERT_EQ(history.size(), 1u);
  EXPECT_EQ(history[0].evaluations, 10);
  EXPECT_EQ(history[0].reevaluations, 0);

  // The migrated job takes generations that carry re-evaluations.
  GenerationCommit commit = testing::MakeCommit(2, 5);
  commit.stats.evaluations = 15;
  commit.stats.reevaluations = 10;
  ASSERT_TRUE(store->CommitGeneration(7, commit).ok());
  history = store->ListGenerations(7).value();
  ASSERT_EQ(history.size(), 2u);
  EXPECT_EQ(history[1].evaluations, 15);
  EXPECT_EQ(history[1].reevaluations, 10);
  EXPECT_EQ(store->GetJob(7).value().progress.reevaluations, 10);
  EXPECT_EQ(store->IntegrityCheck().value(), "ok");
  RawDb raw(path);
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM schema_migrations"), Store::LatestSchemaVersion());
}

TEST(StoreOpenTest, WalForeignKeysAndFullSync) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  StoreOptions options;
  options.busy_timeout_ms = 1234;
  auto store = OpenOrDie(path, options);
  ConnectionSettings settings = store->Settings().value();
  EXPECT_EQ(settings.journal_mode, "wal");
  EXPECT_TRUE(settings.foreign_keys);
  EXPECT_EQ(settings.synchronous, 2);  // FULL
  EXPECT_EQ(settings.busy_timeout_ms, 1234);
  // journal_mode persists in the file, so every other connection sees it too.
  EXPECT_EQ(RawDb(path).Text("PRAGMA journal_mode"), "wal");
}

TEST(StoreOpenTest, ForeignKeysAreEnforcedOnTheWriter) {
  // Cascades only work with foreign_keys on: deleting a job must remove its children.
  TempDir dir;
  const std::string path = dir.File("t.db");
  auto store = OpenOrDie(path);
  const int64_t job = store->CreateJob(testing::MakeJob()).value().id;
  ASSERT_TRUE(store->TransitionJob(job, testing::Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store->CommitGeneration(job, testing::MakeCommit(1)).ok());
  ASSERT_TRUE(store->TransitionJob(job, testing::Move({JobState::kRunning}, JobState::kCompleted)).ok());
  ASSERT_TRUE(store->DeleteJob(job).ok());
  RawDb raw(path);
  raw.Exec("PRAGMA foreign_keys = ON");
  EXPECT_EQ(raw.Text("PRAGMA foreign_keys"), "1");
  for (const char* table : {"generations", "checkpoints", "policies", "evaluations", "events"}) {
    EXPECT_EQ(raw.Int(std::string("SELECT COUNT(*) FROM ") + table), 0) << table;
  }
  EXPECT_TRUE(raw.Column("PRAGMA foreign_key_check").empty());
}

TEST(StoreOpenTest, BadPathsAreErrorsNotCrashes) {
  TempDir dir;
  Result<std::unique_ptr<Store>> missing_dir = Store::Open(dir.File("no/such/dir/t.db"));
  ASSERT_FALSE(missing_dir.ok());
  EXPECT_EQ(missing_dir.error().code, base::ErrorCode::kIoError);

  Result<std::unique_ptr<Store>> memory = Store::Open(":memory:");
  ASSERT_FALSE(memory.ok());
  EXPECT_EQ(memory.error().code, base::ErrorCode::kInvalidField);

  Result<std::unique_ptr<Store>> empty = Store::Open("");
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().code, base::ErrorCode::kInvalidField);
}

TEST(StoreOpenTest, NotADatabaseIsCorrupt) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  {
    std::ofstream file(path, std::ios::binary);
    file << std::string(8192, 'x');
  }
  Result<std::unique_ptr<Store>> store = Store::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.error().code, base::ErrorCode::kCorrupt) << store.error().message;
}

TEST(StoreOpenTest, ReadOnlyFileIsAnIoError) {
  if (geteuid() == 0) GTEST_SKIP() << "root writes to write-protected files; run as a user to test this";
  TempDir dir;
  const std::string path = dir.File("t.db");
  { OpenOrDie(path); }
  ASSERT_EQ(chmod(path.c_str(), 0444), 0);
  Result<std::unique_ptr<Store>> store = Store::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.error().code, base::ErrorCode::kIoError) << store.error().message;
}

TEST(StoreOpenTest, BadOptionsAreRefused) {
  TempDir dir;
  StoreOptions options;
  options.checkpoint_retention = -1;
  Result<std::unique_ptr<Store>> store = Store::Open(dir.File("t.db"), options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.error().code, base::ErrorCode::kInvalidField);
  EXPECT_EQ(store.error().field, "checkpoint_retention");
}

TEST(StoreOpenTest, TwoStoresOnOneFileShareIt) {
  // A second process (here: a second Store) sees the first one's commits and migrates nothing again.
  TempDir dir;
  const std::string path = dir.File("t.db");
  auto first = OpenOrDie(path);
  auto second = OpenOrDie(path);
  const int64_t job = first->CreateJob(testing::MakeJob("shared")).value().id;
  EXPECT_EQ(second->GetJob(job).value().name, "shared");
  EXPECT_EQ(RawDb(path).Int("SELECT COUNT(*) FROM schema_migrations"), Store::LatestSchemaVersion());
}

TEST(StoreParseIdTest, AcceptsCanonicalDecimalIds) {
  EXPECT_EQ(ParseId("1").value(), 1);
  EXPECT_EQ(ParseId("42").value(), 42);
  // 18 digits is the longest id: 999...9 (18 nines) = 1e18 - 1 < 2^63.
  EXPECT_EQ(ParseId("999999999999999999").value(), 999999999999999999);
  EXPECT_EQ(FormatId(ParseId("123").value()), "123");
}

TEST(StoreParseIdTest, RejectsEverythingElse) {
  using namespace std::string_literals;
  for (const std::string& text : {""s,
                                  "0"s,
                                  "00"s,
                                  "007"s,
                                  "0x1"s,
                                  "-1"s,
                                  "+1"s,
                                  "1 "s,
                                  " 1"s,
                                  "1.0"s,
                                  "1e3"s,
                                  "../1"s,
                                  "1/2"s,
                                  ".."s,
                                  "%2e%2e"s,
                                  "%31"s,
                                  "1\0"s,
                                  "\0"s + "1",
                                  "1;DROP TABLE jobs"s,
                                  "１"s /* full-width digit */,
                                  "1000000000000000000"s /* 19 digits */,
                                  "9223372036854775808"s,
                                  "99999999999999999999"s,
                                  "1\n"s,
                                  "abc"s}) {
    Result<int64_t> id = ParseId(text);
    ASSERT_FALSE(id.ok()) << "accepted \"" << text << "\"";
    EXPECT_EQ(id.error().code, base::ErrorCode::kInvalidId);
    EXPECT_EQ(id.error().field, "id");
  }
}

}  // namespace
}  // namespace store
