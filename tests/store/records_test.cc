// Tests of store/records.cc: names of states and kinds, and the API shapes of records.
#include "store/records.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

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
  EXPECT_EQ(ParseJobState("Running").error().code, base::ErrorCode::kInvalidField);
  EXPECT_EQ(ParseJobKind("").error().code, base::ErrorCode::kInvalidField);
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
  nlohmann::json j = base::HistoryRowJson(stats, 0.01);
  for (const char* key :
       {"generation", "evaluations", "reevaluations", "best_m", "best_so_far_m", "mean_m", "median_m",
        "worst_m", "wall_s", "best_froude_number", "best_so_far_froude_number"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j.size(), 11u);
  // The Froude numbers: the squared distances times the run's factor.
  EXPECT_EQ(j["best_froude_number"], 9.5 * 9.5 * 0.01);
  EXPECT_EQ(j["best_so_far_froude_number"], 10.0 * 10.0 * 0.01);
  EXPECT_EQ(j["best_so_far_m"], 10.0);
  EXPECT_EQ(j["reevaluations"], 20);
}

TEST(StoreRecordsTest, HistoryCsvWritesTheShortestExactNumbersOfTheJson) {
  // 0.816284179 printed with 17 significant digits is 0.81628417900000005; the shortest form that reads
  // back exactly is the JSON's. A score that is not finite is null in JSON and an empty CSV field.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<GenerationStats> rows = {{1, 6, 0, 0.816284179, 0.816284179, 0.1 + 0.2, 1e-7, -2.5, 3.0},
                                             {2, 9, 4, 1.0 / 3.0, 1.0 / 3.0, -HUGE_VAL, nan, nan, 0.25}};
  const std::string csv = base::HistoryCsv(rows, 2.0);
  EXPECT_EQ(
      csv,
      "generation,evaluations,reevaluations,best_m,best_so_far_m,mean_m,median_m,worst_m,wall_s,"
      "best_froude_number,best_so_far_froude_number\n"
      "1,6,0,0.816284179,0.816284179,0.30000000000000004,1e-07,-2.5,3,1.3326397217714083,1.3326397217714083\n"
      "2,9,4,0.3333333333333333,0.3333333333333333,,,,0.25,0.2222222222222222,0.2222222222222222\n");
  const nlohmann::json j = base::HistoryRowJson(rows[1], 2.0);
  EXPECT_TRUE(j["mean_m"].is_null());
  EXPECT_TRUE(j["median_m"].is_null());
  // The JSON text of every finite number is the CSV's (but for the ".0" JSON gives an integral double).
  EXPECT_EQ(
      base::HistoryRowJson(rows[0], 2.0).dump(),
      "{\"best_froude_number\":1.3326397217714083,\"best_m\":0.816284179,"
      "\"best_so_far_froude_number\":1.3326397217714083,\"best_so_far_m\":0.816284179,\"evaluations\":6,"
      "\"generation\":1,\"mean_m\":0.30000000000000004,\"median_m\":1e-07,\"reevaluations\":0,"
      "\"wall_s\":3.0,\"worst_m\":-2.5}");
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
