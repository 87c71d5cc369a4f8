// Tests of store/records.cc: names of states and kinds, and the API shapes of records.
#include "store/records.h"

#include <gtest/gtest.h>

#include "store/store.h"

namespace store {
namespace {

TEST(StoreRecordsTest, StateAndKindNamesRoundTrip) {
  for (JobState state : {JobState::kQueued, JobState::kRunning, JobState::kPaused, JobState::kInterrupted,
                         JobState::kCompleted, JobState::kFailed, JobState::kCancelled}) {
    EXPECT_EQ(ParseJobState(ToString(state)).value(), state);
  }
  for (JobKind kind : {JobKind::kOptimize, JobKind::kEvaluate})
    EXPECT_EQ(ParseJobKind(ToString(kind)).value(), kind);
  EXPECT_EQ(ParseJobState("Running").error().code, "invalid_argument");
  EXPECT_EQ(ParseJobKind("").error().code, "invalid_argument");
}

TEST(StoreRecordsTest, PolicyJsonHasTheBodyAndStringIds) {
  PolicyRecord policy;
  policy.id = 7;
  policy.job_id = 3;
  policy.generation = 12;
  policy.fitness_m = 4.5;
  policy.policy = {{"genome", {0.25, 0.5}}, {"cables", nlohmann::json::array()}};
  policy.condition = {{"noise", 0.1}};
  policy.created_at = "2024-01-01T00:00:00.000Z";
  nlohmann::json j = policy;
  EXPECT_EQ(j["id"], "7");
  EXPECT_EQ(j["job_id"], "3");
  EXPECT_EQ(j["generation"], 12);
  EXPECT_EQ(j["fitness_m"], 4.5);
  EXPECT_EQ(j["genome"], nlohmann::json({0.25, 0.5}));
  EXPECT_TRUE(j.contains("cables"));
  EXPECT_EQ(j["condition"]["noise"], 0.1);

  // An imported policy has no job and may have no fitness.
  policy.job_id.reset();
  policy.fitness_m.reset();
  j = policy;
  EXPECT_TRUE(j["job_id"].is_null());
  EXPECT_TRUE(j["fitness_m"].is_null());
}

TEST(StoreRecordsTest, HistoryRowHasTheDesignFields) {
  GenerationStats stats{3, 150, 20, 9.5, 10.0, 4.0, 3.5, 0.5, 12.25};
  nlohmann::json j = stats;
  for (const char* key : {"generation", "evaluations", "reevaluations", "best_m", "best_so_far_m", "mean_m",
                          "median_m", "worst_m", "wall_s"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j.size(), 9u);
  EXPECT_EQ(j["best_so_far_m"], 10.0);
  EXPECT_EQ(j["reevaluations"], 20);
}

TEST(StoreRecordsTest, JobResourceHasTheDesignFields) {
  JobRecord job;
  job.id = 99;
  job.name = "n";
  job.state = JobState::kPaused;
  job.progress.generation = 4;
  job.progress.reevaluations = 30;
  job.progress.best_fitness_m = 2.0;
  nlohmann::json j = job;
  for (const char* key : {"id", "name", "state", "spec", "progress", "created_at", "updated_at", "error"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["id"], "99");
  EXPECT_EQ(j["state"], "paused");
  EXPECT_EQ(j["progress"]["generation"], 4);
  EXPECT_EQ(j["progress"]["best_fitness_m"], 2.0);
  EXPECT_EQ(j["progress"]["reevaluations"], 30);
  EXPECT_TRUE(j["progress"]["eta_s"].is_null());
}

}  // namespace
}  // namespace store
