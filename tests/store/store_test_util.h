// Shared helpers of the store tests: a fresh temporary directory per test, raw SQLite access to check
// what the store wrote, and small builders of jobs and generation commits.
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "base/demand.h"
#include "store/store.h"

namespace store::testing {

// Where a TempDir lives. kMemory: /dev/shm when it is a writable directory (else as kDisk), because
// the tests commit thousands of transactions and each fsyncs (synchronous=FULL); on a shared, busy disk
// that made the suite ten times slower, and no test here can observe power-loss durability anyway
// (the code paths are the same on tmpfs). kDisk: the system temp dir (TMPDIR, else /tmp).
enum class TempFs { kMemory, kDisk };

// A unique directory, removed with everything in it on destruction.
class TempDir {
 public:
  explicit TempDir(TempFs fs = TempFs::kMemory) {
    std::filesystem::path base = std::filesystem::temp_directory_path();
    if (fs == TempFs::kMemory && access("/dev/shm", W_OK | X_OK) == 0) base = "/dev/shm";
    std::string pattern = (base / "tensegrity-store-XXXXXX").string();
    BASE_DEMAND(mkdtemp(pattern.data()) != nullptr);
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  // A path inside the directory.
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// The size of file `path` in bytes, 0 when it does not exist.
inline int64_t SizeOrZero(const std::string& path) {
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  return ec ? 0 : static_cast<int64_t>(size);
}

// Opens `path` or fails the test.
inline std::unique_ptr<Store> OpenOrDie(const std::string& path, StoreOptions options = {}) {
  Result<std::unique_ptr<Store>> store = Store::Open(path, std::move(options));
  if (!store)
    std::fprintf(stderr, "%s: %s\n", store::ToString(store.error().code), store.error().message.c_str());
  BASE_DEMAND(store.ok());
  return std::move(store).value();
}

// The fixture of the store tests that need only a fresh store: a temporary directory and the store of
// its file t.db (path_), opened with the default options.
class FreshStoreTest : public ::testing::Test {
 protected:
  TempDir dir_;
  std::string path_ = dir_.File("t.db");
  std::unique_ptr<Store> store_ = OpenOrDie(path_);
};

// A raw SQLite connection of the test's own, to look at the file independently of the store.
class RawDb {
 public:
  explicit RawDb(const std::string& path) {
    BASE_DEMAND(sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK);
    sqlite3_busy_timeout(db_, 5000);
  }
  ~RawDb() { sqlite3_close_v2(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;

  // Runs statements; fails the test on error.
  void Exec(const std::string& sql) {
    char* message = nullptr;
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message);
    EXPECT_EQ(rc, SQLITE_OK) << sql << ": " << (message != nullptr ? message : "");
    sqlite3_free(message);
  }

  // The first column of every row of `sql`, as text ("NULL" for NULL).
  std::vector<std::string> Column(const std::string& sql) {
    std::vector<std::string> values;
    sqlite3_stmt* statement = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, sql.c_str(), -1, &statement, nullptr), SQLITE_OK) << sql;
    while (statement != nullptr && sqlite3_step(statement) == SQLITE_ROW) {
      const unsigned char* text = sqlite3_column_text(statement, 0);
      values.push_back(text != nullptr ? reinterpret_cast<const char*>(text) : "NULL");
    }
    sqlite3_finalize(statement);
    return values;
  }

  // The first column of the first row of `sql` ("" when there is none).
  std::string Text(const std::string& sql) {
    std::vector<std::string> values = Column(sql);
    return values.empty() ? "" : values.front();
  }

  int64_t Int(const std::string& sql) { return std::stoll(Text(sql)); }

 private:
  sqlite3* db_ = nullptr;
};

// A queued optimisation job named `name`.
inline NewJob MakeJob(const std::string& name = "job") {
  NewJob job;
  job.kind = JobKind::kOptimize;
  job.name = name;
  job.spec = {
      {"name", name}, {"algorithm", {{"name", "ccea"}}}, {"budget", {{"generations", 10}}}, {"seed", 1}};
  return job;
}

// A commit of generation `generation` whose every number is a function of the generation, so that a
// test can tell exactly what a stored row must hold: `evaluations_per_generation` evaluations of
// `genes` genes each (and `generation` re-evaluations in all), a checkpoint of `checkpoint_doubles`
// doubles, and a best policy when `with_policy`. Fitness values (m): best = g, mean = g / 2, median = g / 3,
// worst = 0.
inline GenerationCommit MakeCommit(int64_t generation, int evaluations_per_generation = 3,
                                   bool with_policy = true, int checkpoint_doubles = 16, int genes = 96) {
  GenerationCommit commit;
  const double g = static_cast<double>(generation);
  commit.stats = GenerationStats{
      generation, generation * evaluations_per_generation, generation, g, g, g / 2, g / 3, 0.0, 0.01};
  std::vector<double> population(static_cast<size_t>(checkpoint_doubles));
  for (size_t i = 0; i < population.size(); ++i) population[i] = g + static_cast<double>(i) / 7.0;
  commit.checkpoint = Checkpoint{1, {{"generation", generation}, {"population", population}}};
  if (with_policy) {
    NewPolicy policy;
    policy.policy = {{"genome", std::vector<double>(static_cast<size_t>(genes), g / 1000.0)}};
    policy.fitness_m = g;
    policy.condition = {{"noise", 0.0}};
    policy.robot = nlohmann::json::object();
    policy.episode = {{"duration_s", 60}};
    commit.best_policy = policy;
  }
  for (int i = 0; i < evaluations_per_generation; ++i) {
    EvaluationRecord row;
    row.generation = generation;
    row.idx = i;
    row.genome.assign(static_cast<size_t>(genes), g / 1000.0 + i / 100000.0);
    row.score = g - i;
    row.seed = static_cast<uint64_t>(generation) * 1000003u + static_cast<uint64_t>(i);
    commit.evaluations.push_back(row);
  }
  commit.eta_s = 100.0 - g;
  return commit;
}

// A transition from `from` to `to`.
inline JobTransition Move(std::vector<JobState> from, JobState to, std::string message = "") {
  JobTransition transition;
  transition.allowed_from = std::move(from);
  transition.to = to;
  transition.message = std::move(message);
  return transition;
}

}  // namespace store::testing
