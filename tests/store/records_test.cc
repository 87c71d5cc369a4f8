// Tests of store/records.cc: names of states and kinds, and the API shapes of records.
#include "store/records.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "store/store.h"
#include "tests/base/record_schema.h"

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
  EXPECT_EQ(j.dump(),
            "{\"best_froude_number\":0.2222222222222222,\"best_m\":0.3333333333333333,"
            "\"best_so_far_froude_number\":0.2222222222222222,\"best_so_far_m\":0.3333333333333333,"
            "\"evaluations\":9,\"generation\":2,\"mean_m\":null,\"median_m\":null,\"reevaluations\":4,"
            "\"wall_s\":0.25,\"worst_m\":null}");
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

// Each record's Write has exactly the keys of its RecordSchema, in order, and conforms to it.
void ExpectWriteConforms(const nlohmann::json& schema, const nlohmann::json& written) {
  EXPECT_EQ(base::testing::Keys(written), base::testing::Keys(schema.at("properties")));
  EXPECT_EQ(schema.at("required").size(), schema.at("properties").size());
  EXPECT_EQ(base::testing::SchemaMismatches(schema, written), std::vector<std::string>{});
}

TEST(StoreRecordsTest, TheHistoryRowsJsonAndCsvAreItsOneDeclarationsAndConformToItsSchema) {
  const nlohmann::json schema = base::HistoryRowFields().RecordSchema();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const GenerationStats& stats : {GenerationStats{3, 150, 20, 9.5, 10.0, 4.0, 3.5, 0.5, 12.25},
                                       GenerationStats{1, 6, 0, nan, HUGE_VAL, -HUGE_VAL, nan, nan, 0.0}}) {
    SCOPED_TRACE(stats.best_m);
    ExpectWriteConforms(schema, base::HistoryRowJson(stats, 0.01));
  }
  // The columns are the declared names, in order: the CSV header, the JSON keys.
  const std::vector<std::string> names = base::HistoryRowFields().Names();
  EXPECT_EQ(names, (std::vector<std::string>{"generation", "evaluations", "reevaluations", "best_m",
                                             "best_so_far_m", "mean_m", "median_m", "worst_m", "wall_s",
                                             "best_froude_number", "best_so_far_froude_number"}));
  EXPECT_EQ(base::HistoryCsvHeader(), base::Join(names, ",") + "\n");
  // Units and descriptions come along into the schema.
  EXPECT_EQ(schema.at("properties").at("best_m").at("description"),
            "the best fitness of this generation [m]");
  EXPECT_EQ(schema.at("properties").at("wall_s").at("description"),
            "wall-clock seconds the generation took [s]");
  EXPECT_EQ(schema.at("properties").at("generation").at("minimum"), 1);
}

TEST(StoreRecordsTest, ProgressAndEventWritesConformToTheirSchemas) {
  JobRecord job;
  job.state = JobState::kPaused;
  job.spec = {{"budget", {{"generations", 10}}}};
  job.progress.generation = 4;
  job.progress.eta_s = 30.0;  // not shown: the job does not run
  ShownProgress shown = ShowProgress(job);
  EXPECT_FALSE(shown.progress.eta_s.has_value());
  EXPECT_EQ(shown.fraction, 0.4);
  const nlohmann::json progress_schema = ProgressFields().RecordSchema();
  ExpectWriteConforms(progress_schema, ProgressFields().Write(shown));
  job.state = JobState::kRunning;
  job.progress.best_fitness_m = -1.5;
  shown = ShowProgress(job);
  EXPECT_EQ(shown.progress.eta_s, 30.0);
  ExpectWriteConforms(progress_schema, ProgressFields().Write(shown));
  // The job resource's progress is that record.
  EXPECT_EQ(nlohmann::json(job)["progress"], ProgressFields().Write(shown));
  EXPECT_EQ(progress_schema.at("properties").at("eta_s").at("type"), (nlohmann::json{"number", "null"}));

  EventRecord event{12, 3, "2024-01-01T00:00:00.000Z", "state", "queued -> running: started"};
  const nlohmann::json j = event;
  ExpectWriteConforms(EventFields().RecordSchema(), j);
  EXPECT_EQ(j.dump(),
            "{\"at\":\"2024-01-01T00:00:00.000Z\",\"id\":\"12\",\"job_id\":\"3\",\"kind\":\"state\","
            "\"message\":\"queued -> running: started\"}");
  // An id is a decimal string; its read takes the API's spelling only.
  base::FieldErrors errors;
  EXPECT_EQ(EventFields().Read(j, "", errors).id, 12);
  EXPECT_TRUE(errors.empty());
  EventFields().Read({{"id", "012"}}, "", errors);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors.front().field, "id");
}

TEST(StoreRecordsTest, TheJobResourceIsItsDeclarationsWriteAndConformsToItsSchema) {
  JobRecord job;
  job.id = 7;
  job.kind = JobKind::kEvaluate;
  job.name = "a, \"name\"";
  job.spec = {{"budget", {{"evaluations", 100}}}};
  job.state = JobState::kRunning;
  job.progress = {2, 50, 3, 4, 1.25, 9.0};
  job.created_at = "2024-01-01T00:00:00.000Z";
  job.updated_at = "2024-01-01T00:00:01.000Z";
  const nlohmann::json schema = JobFields().RecordSchema();
  for (int pass = 0; pass < 2; ++pass) {
    SCOPED_TRACE(pass);
    const nlohmann::json j = job;
    ExpectWriteConforms(schema, j);
    // The same object as the resource's hand-written writer before its declaration (the reference).
    const auto or_null = [](const std::optional<std::string>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json();
    };
    nlohmann::json progress = job.progress;
    if (job.state != JobState::kRunning) progress["eta_s"] = nullptr;
    progress["fraction"] = ProgressFraction(job);
    EXPECT_EQ(j.dump(), (nlohmann::json{{"id", FormatId(job.id)},
                                        {"name", job.name},
                                        {"kind", ToString(job.kind)},
                                        {"state", ToString(job.state)},
                                        {"spec", job.spec},
                                        {"progress", progress},
                                        {"created_at", job.created_at},
                                        {"updated_at", job.updated_at},
                                        {"heartbeat_at", or_null(job.heartbeat_at)},
                                        {"error", or_null(job.error)}})
                            .dump());
    job.state = JobState::kFailed;
    job.kind = JobKind::kOptimize;
    job.heartbeat_at = "2024-01-01T00:00:02.000Z";
    job.error = "diverged";
    job.progress.best_fitness_m.reset();
  }
  EXPECT_EQ(schema.at("properties").at("state").at("enum"), nlohmann::json(JobStateNames()));
  EXPECT_EQ(schema.at("properties").at("kind").at("enum"), (nlohmann::json{"optimize", "evaluate"}));
  EXPECT_EQ(schema.at("properties").at("created_at").at("format"), "date-time");
}

}  // namespace
}  // namespace store
