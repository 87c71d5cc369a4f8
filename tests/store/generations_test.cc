// Tests of store/generations.cc: the one-transaction generation commit and the reads of its parts.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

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

uint64_t Bits(double value) { return std::bit_cast<uint64_t>(value); }

class StoreGenerationsTest : public ::testing::Test {
 protected:
  // A running job in a fresh store opened with `options`.
  void Start(StoreOptions options = {}) {
    store_ = OpenOrDie(path_, std::move(options));
    job_ = store_->CreateJob(MakeJob()).value().id;
    ASSERT_TRUE(store_->TransitionJob(job_, Move({JobState::kQueued}, JobState::kRunning)).ok());
  }

  TempDir dir_;
  std::string path_ = dir_.File("t.db");
  std::unique_ptr<Store> store_;
  int64_t job_ = 0;
};

TEST_F(StoreGenerationsTest, CommitMakesEveryPartVisible) {
  Start();
  const GenerationCommit commit = MakeCommit(1);
  CommitOutcome outcome = store_->CommitGeneration(job_, commit).value();
  EXPECT_FALSE(outcome.replayed);
  ASSERT_TRUE(outcome.best_policy_id);

  // History.
  std::vector<GenerationStats> history = store_->ListGenerations(job_).value();
  ASSERT_EQ(history.size(), 1u);
  EXPECT_EQ(history[0].generation, 1);
  EXPECT_EQ(history[0].evaluations, commit.stats.evaluations);
  EXPECT_EQ(history[0].reevaluations, commit.stats.reevaluations);
  EXPECT_EQ(Bits(history[0].mean_m), Bits(commit.stats.mean_m));
  EXPECT_EQ(Bits(history[0].median_m), Bits(commit.stats.median_m));
  EXPECT_EQ(Bits(history[0].wall_s), Bits(commit.stats.wall_s));

  // Checkpoint.
  std::optional<CheckpointRecord> checkpoint = store_->LatestCheckpoint(job_).value();
  ASSERT_TRUE(checkpoint);
  EXPECT_EQ(checkpoint->generation, 1);
  EXPECT_EQ(checkpoint->schema_version, commit.checkpoint->schema_version);
  EXPECT_EQ(checkpoint->state, commit.checkpoint->state);

  // Best policy.
  std::optional<PolicyRecord> best = store_->BestPolicy(job_).value();
  ASSERT_TRUE(best);
  EXPECT_EQ(best->id, *outcome.best_policy_id);
  EXPECT_EQ(best->job_id, job_);
  EXPECT_EQ(best->generation, 1);
  EXPECT_EQ(best->fitness_m, commit.best_policy->fitness_m);
  EXPECT_EQ(best->policy, commit.best_policy->policy);
  EXPECT_EQ(best->episode, commit.best_policy->episode);

  // Evaluations, bit for bit.
  std::vector<EvaluationRecord> evaluations = store_->ListEvaluations(job_).value();
  ASSERT_EQ(evaluations.size(), commit.evaluations.size());
  for (size_t i = 0; i < evaluations.size(); ++i) {
    EXPECT_EQ(evaluations[i].generation, 1);
    EXPECT_EQ(evaluations[i].idx, commit.evaluations[i].idx);
    EXPECT_EQ(evaluations[i].seed, commit.evaluations[i].seed);
    EXPECT_EQ(Bits(evaluations[i].score), Bits(commit.evaluations[i].score));
    ASSERT_EQ(evaluations[i].genome.size(), commit.evaluations[i].genome.size());
    for (size_t k = 0; k < evaluations[i].genome.size(); ++k) {
      ASSERT_EQ(Bits(evaluations[i].genome[k]), Bits(commit.evaluations[i].genome[k]));
    }
  }

  // Progress and heartbeat.
  JobRecord job = store_->GetJob(job_).value();
  EXPECT_EQ(job.progress.generation, 1);
  EXPECT_EQ(job.progress.evaluations, commit.stats.evaluations);
  EXPECT_EQ(job.progress.reevaluations, commit.stats.reevaluations);
  EXPECT_EQ(job.progress.best_fitness_m, commit.stats.best_so_far_m);
  EXPECT_EQ(job.progress.eta_s, commit.eta_s);
  EXPECT_TRUE(job.heartbeat_at);
}

TEST_F(StoreGenerationsTest, ReevaluationsRoundTripApartFromEvaluations) {
  Start();
  GenerationCommit commit = MakeCommit(1);
  commit.stats.reevaluations = 20;  // two re-evaluations of ten episodes, not charged to the budget
  ASSERT_TRUE(store_->CommitGeneration(job_, commit).ok());
  GenerationStats row = store_->ListGenerations(job_).value().at(0);
  EXPECT_EQ(row.evaluations, commit.stats.evaluations);
  EXPECT_EQ(row.reevaluations, 20);
  JobRecord job = store_->GetJob(job_).value();
  EXPECT_EQ(job.progress.evaluations, commit.stats.evaluations);
  EXPECT_EQ(job.progress.reevaluations, 20);

  // A replay of the generation with another count is not the same generation.
  commit.stats.reevaluations = 10;
  Result<CommitOutcome> replay = store_->CommitGeneration(job_, commit);
  ASSERT_FALSE(replay.ok());
  EXPECT_EQ(replay.error().code, base::ErrorCode::kConflict);

  // A negative count is refused, naming the field.
  GenerationCommit negative = MakeCommit(2);
  negative.stats.reevaluations = -1;
  Result<CommitOutcome> refused = store_->CommitGeneration(job_, negative);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, base::ErrorCode::kInvalidField);
  EXPECT_EQ(refused.error().field, "stats.reevaluations");
}

TEST_F(StoreGenerationsTest, CheckpointRetentionKeepsTheNewestNPlusOne) {
  StoreOptions options;
  options.checkpoint_retention = 3;
  Start(options);
  for (int64_t g = 1; g <= 20; ++g) ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(g)).ok());
  EXPECT_EQ(store_->ListCheckpointGenerations(job_).value(), (std::vector<int64_t>{17, 18, 19, 20}));
  EXPECT_EQ(store_->LatestCheckpoint(job_).value()->generation, 20);
  // History and evaluations are not pruned.
  EXPECT_EQ(store_->ListGenerations(job_).value().size(), 20u);
  EXPECT_EQ(store_->ListEvaluations(job_).value().size(), 20u * 3u);
}

TEST_F(StoreGenerationsTest, RetentionZeroKeepsOnlyTheLatest) {
  StoreOptions options;
  options.checkpoint_retention = 0;
  Start(options);
  for (int64_t g = 1; g <= 5; ++g) ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(g)).ok());
  EXPECT_EQ(store_->ListCheckpointGenerations(job_).value(), (std::vector<int64_t>{5}));
}

TEST_F(StoreGenerationsTest, RetentionIsPerJob) {
  StoreOptions options;
  options.checkpoint_retention = 1;
  Start(options);
  const int64_t other = store_->CreateJob(MakeJob("other")).value().id;
  ASSERT_TRUE(store_->TransitionJob(other, Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store_->CommitGeneration(other, MakeCommit(1)).ok());
  for (int64_t g = 1; g <= 4; ++g) ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(g)).ok());
  EXPECT_EQ(store_->ListCheckpointGenerations(job_).value(), (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(store_->ListCheckpointGenerations(other).value(), (std::vector<int64_t>{1}));
}

TEST_F(StoreGenerationsTest, HistoryAfterAndLimit) {
  Start();
  for (int64_t g = 1; g <= 10; ++g) ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(g)).ok());
  std::vector<GenerationStats> tail = store_->ListGenerations(job_, 6).value();
  ASSERT_EQ(tail.size(), 4u);
  EXPECT_EQ(tail.front().generation, 7);
  EXPECT_EQ(tail.back().generation, 10);
  std::vector<GenerationStats> two = store_->ListGenerations(job_, 6, 2).value();
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two.back().generation, 8);
  EXPECT_TRUE(store_->ListGenerations(job_, 10).value().empty());
  EXPECT_EQ(store_->ListGenerations(job_, 0, 0).error().code, base::ErrorCode::kInvalidField);
}

TEST_F(StoreGenerationsTest, ReplayingACommittedGenerationIsANoOp) {
  Start();
  for (int64_t g = 1; g <= 3; ++g) ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(g)).ok());
  const int64_t policy_id = store_->BestPolicy(job_).value()->id;

  // The runner recomputes generations 2 and 3 after a crash: same statistics, other wall time.
  for (int64_t g = 2; g <= 3; ++g) {
    GenerationCommit again = MakeCommit(g);
    again.stats.wall_s = 99.0;
    CommitOutcome outcome = store_->CommitGeneration(job_, again).value();
    EXPECT_TRUE(outcome.replayed);
    EXPECT_EQ(outcome.best_policy_id, policy_id);
  }
  std::vector<GenerationStats> history = store_->ListGenerations(job_).value();
  ASSERT_EQ(history.size(), 3u);
  EXPECT_EQ(history[2].wall_s, MakeCommit(3).stats.wall_s);  // the first commit's row stays
  EXPECT_EQ(store_->GetJob(job_).value().progress.generation, 3);
  EXPECT_EQ(store_->ListEvaluations(job_).value().size(), 9u);
}

TEST_F(StoreGenerationsTest, ReplayWithOtherStatisticsIsAConflict) {
  Start();
  ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(1)).ok());
  GenerationCommit other = MakeCommit(1);
  other.stats.mean_m = std::nextafter(other.stats.mean_m, 1e9);  // one ulp apart
  Result<CommitOutcome> outcome = store_->CommitGeneration(job_, other);
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, base::ErrorCode::kConflict);
  EXPECT_EQ(store_->ListGenerations(job_).value()[0].mean_m, MakeCommit(1).stats.mean_m);
}

TEST_F(StoreGenerationsTest, AGapIsAConflict) {
  Start();
  Result<CommitOutcome> outcome = store_->CommitGeneration(job_, MakeCommit(2));
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, base::ErrorCode::kConflict);
  EXPECT_TRUE(store_->ListGenerations(job_).value().empty());
  EXPECT_FALSE(store_->LatestCheckpoint(job_).value());
}

TEST_F(StoreGenerationsTest, OnlyARunningJobTakesACommit) {
  Start();
  ASSERT_TRUE(store_->TransitionJob(job_, Move({JobState::kRunning}, JobState::kCancelled)).ok());
  Result<CommitOutcome> outcome = store_->CommitGeneration(job_, MakeCommit(1));
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, base::ErrorCode::kConflict);
  EXPECT_TRUE(store_->ListGenerations(job_).value().empty());

  // The caller may allow other states.
  GenerationCommit commit = MakeCommit(1);
  commit.allowed_states = {JobState::kCancelled};
  EXPECT_TRUE(store_->CommitGeneration(job_, commit).ok());
}

TEST_F(StoreGenerationsTest, BestPolicyKeepsItsIdAcrossImprovements) {
  Start();
  const int64_t id = *store_->CommitGeneration(job_, MakeCommit(1)).value().best_policy_id;
  // Generation 2 did not improve: no policy in its commit, the best stays generation 1's.
  ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(2, 3, /*with_policy=*/false)).ok());
  EXPECT_EQ(store_->BestPolicy(job_).value()->generation, 1);
  // Generation 3 improved: same row, new content.
  CommitOutcome outcome = store_->CommitGeneration(job_, MakeCommit(3)).value();
  EXPECT_EQ(outcome.best_policy_id, id);
  PolicyRecord best = store_->BestPolicy(job_).value().value();
  EXPECT_EQ(best.id, id);
  EXPECT_EQ(best.generation, 3);
  EXPECT_EQ(best.fitness_m, 3.0);
  EXPECT_EQ(store_->GetPolicy(id).value().generation, 3);
  EXPECT_EQ(RawDb(path_).Int("SELECT COUNT(*) FROM policies"), 1);
}

TEST_F(StoreGenerationsTest, CheckpointStateKeepsEveryBit) {
  Start();
  // Values JSON text cannot carry (infinities, NaN) or could round badly, plus raw bytes.
  const double kValues[] = {-std::numeric_limits<double>::infinity(),
                            std::numeric_limits<double>::infinity(),
                            0.1 + 0.2,
                            std::numeric_limits<double>::denorm_min(),
                            -0.0,
                            1e308,
                            1.0 / 3.0};
  GenerationCommit commit = MakeCommit(1);
  nlohmann::json values = nlohmann::json::array();
  for (double value : kValues) values.push_back(value);
  values.push_back(std::numeric_limits<double>::quiet_NaN());
  commit.checkpoint->state = {
      {"fitness", values}, {"rng", nlohmann::json::binary({0x00, 0xff, 0x10, 0x7f})}, {"seed", UINT64_MAX}};
  commit.checkpoint->schema_version = 7;
  ASSERT_TRUE(store_->CommitGeneration(job_, commit).ok());

  CheckpointRecord stored = store_->LatestCheckpoint(job_).value().value();
  EXPECT_EQ(stored.schema_version, 7);
  const nlohmann::json& fitness = stored.state["fitness"];
  ASSERT_EQ(fitness.size(), std::size(kValues) + 1);
  for (size_t i = 0; i < std::size(kValues); ++i)
    EXPECT_EQ(Bits(fitness[i].get<double>()), Bits(kValues[i])) << i;
  EXPECT_TRUE(std::isnan(fitness.back().get<double>()));
  EXPECT_EQ(stored.state["rng"], commit.checkpoint->state["rng"]);
  EXPECT_EQ(stored.state["seed"].get<uint64_t>(), UINT64_MAX);
}

TEST_F(StoreGenerationsTest, EvaluationsComeBackInReplayOrder) {
  Start();
  for (int64_t g = 1; g <= 4; ++g) {
    GenerationCommit commit = MakeCommit(g, 5);
    std::reverse(commit.evaluations.begin(), commit.evaluations.end());  // order of arrival is irrelevant
    commit.evaluations[0].seed = UINT64_MAX - static_cast<uint64_t>(g);
    ASSERT_TRUE(store_->CommitGeneration(job_, commit).ok());
  }
  std::vector<EvaluationRecord> all = store_->ListEvaluations(job_).value();
  ASSERT_EQ(all.size(), 20u);
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].generation, static_cast<int64_t>(i / 5) + 1);
    EXPECT_EQ(all[i].idx, static_cast<int64_t>(i % 5));
  }
  EXPECT_EQ(all[4].seed, UINT64_MAX - 1);  // generation 1, idx 4 (was first in its commit)
  std::vector<EvaluationRecord> after = store_->ListEvaluations(job_, 2).value();
  ASSERT_EQ(after.size(), 10u);
  EXPECT_EQ(after.front().generation, 3);
  // Up to a checkpoint's generation (what a resumed NLopt job replays).
  std::vector<EvaluationRecord> through = store_->ListEvaluations(job_, 0, 3).value();
  ASSERT_EQ(through.size(), 15u);
  EXPECT_EQ(through.back().generation, 3);
}

TEST_F(StoreGenerationsTest, NanStatisticsReadBackAsNanAndReplayEqual) {
  Start();
  GenerationCommit commit = MakeCommit(1);
  commit.stats.worst_m = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(store_->CommitGeneration(job_, commit).ok());
  EXPECT_TRUE(std::isnan(store_->ListGenerations(job_).value()[0].worst_m));
  EXPECT_TRUE(store_->CommitGeneration(job_, commit).value().replayed);
}

TEST_F(StoreGenerationsTest, InvalidCommitsAreRefusedBeforeAnyWrite) {
  Start();
  GenerationCommit zero = MakeCommit(1);
  zero.stats.generation = 0;
  EXPECT_EQ(store_->CommitGeneration(job_, zero).error().field, "stats.generation");

  GenerationCommit duplicate = MakeCommit(1);
  duplicate.evaluations[1].idx = duplicate.evaluations[0].idx;
  EXPECT_EQ(store_->CommitGeneration(job_, duplicate).error().code, base::ErrorCode::kInvalidField);

  GenerationCommit negative = MakeCommit(1);
  negative.evaluations[2].idx = -1;
  EXPECT_EQ(store_->CommitGeneration(job_, negative).error().field, "evaluations[2].idx");

  GenerationCommit elsewhere = MakeCommit(1);
  elsewhere.evaluations[1].generation = 2;  // an evaluation of another generation
  EXPECT_EQ(store_->CommitGeneration(job_, elsewhere).error().field, "evaluations[1].generation");

  GenerationCommit bad_policy = MakeCommit(1);
  bad_policy.best_policy->policy = "not an object";
  EXPECT_EQ(store_->CommitGeneration(job_, bad_policy).error().field, "best_policy.policy");

  EXPECT_TRUE(store_->ListGenerations(job_).value().empty());
  EXPECT_EQ(store_->GetJob(job_).value().progress.generation, 0);
}

TEST_F(StoreGenerationsTest, DatabaseSizeIsBoundedByCheckpointRetention) {
  // Checkpoints of 2000 doubles are about 2000 x 9 B = 18 kB of MessagePack each. 100 generations would
  // hold 1.8 MB of them without pruning; with retention 3 only 4 are live, and SQLite reuses the pages
  // the pruned ones free. The rest grows by a history row and a few small updates per generation.
  StoreOptions options;
  options.checkpoint_retention = 3;
  Start(options);
  for (int64_t g = 1; g <= 100; ++g) {
    ASSERT_TRUE(store_->CommitGeneration(job_, MakeCommit(g, 0, false, 2000)).ok());
  }
  RawDb raw(path_);
  const int64_t bytes = raw.Int("PRAGMA page_count") * raw.Int("PRAGMA page_size");
  // Bound: 4 live checkpoints (72 kB) + as many again in pages not yet reused + 100 rows + schema pages
  // (~ 25 pages, 100 kB): well under 400 kB, and far under the 1.8 MB of an unpruned table.
  EXPECT_LT(bytes, 400 * 1024) << bytes;
}

TEST_F(StoreGenerationsTest, FullDatabaseFailsTheCommitCleanly) {
  // max_page_count makes SQLite report SQLITE_FULL as a full disk would: 60 pages (240 kB) hold the
  // schema and a few 18 kB checkpoints, then a commit fails.
  StoreOptions options;
  options.max_page_count = 60;
  options.checkpoint_retention = 1000;  // nothing pruned, so the file must fill up
  Start(options);
  int64_t committed = 0;
  Error failure;
  for (int64_t g = 1; g <= 100; ++g) {
    Result<CommitOutcome> outcome = store_->CommitGeneration(job_, MakeCommit(g, 0, false, 2000));
    if (!outcome.ok()) {
      failure = outcome.error();
      break;
    }
    committed = g;
  }
  ASSERT_GT(committed, 0);
  ASSERT_LT(committed, 100) << "the database never filled up";
  EXPECT_EQ(failure.code, base::ErrorCode::kIoError) << failure.message;
  EXPECT_NE(failure.message.find("full"), std::string::npos) << failure.message;

  // The failed generation is absent, the rest whole, the file sound, the store still serves.
  EXPECT_EQ(store_->IntegrityCheck().value(), "ok");
  EXPECT_EQ(store_->GetJob(job_).value().progress.generation, committed);
  EXPECT_EQ(store_->ListGenerations(job_).value().size(), static_cast<size_t>(committed));
  EXPECT_EQ(store_->LatestCheckpoint(job_).value()->generation, committed);
  JobTransition fail = Move({JobState::kRunning}, JobState::kFailed, "database full");
  fail.error = failure.message;
  EXPECT_EQ(store_->TransitionJob(job_, fail).value().state, JobState::kFailed);
}

}  // namespace
}  // namespace store
