// Robustness evaluation requests (count, seeds, sweep) and the per-level summaries and CSV of their
// results (jobs/evaluation_job.h).
#include "jobs/evaluation_job.h"

#include <gtest/gtest.h>

#include <set>
#include <sstream>

#include "base/task.h"
#include "jobs/spec.h"
#include "sim/policy.h"

namespace jobs {
namespace {

std::set<std::string> ErrorFields(const Error& error) {
  std::set<std::string> fields;
  for (const auto& e : error.errors) fields.insert(e.field);
  return fields;
}

// A stored policy: the default robot, no condition or episode of its own.
const nlohmann::json& Policy() {
  static const nlohmann::json policy = [] {
    nlohmann::json p;
    p["genome"] = std::vector<double>(96, 0.5);
    return p;
  }();
  return policy;
}

Result<EvaluationSpec> Parse(const char* body) {
  return ParseEvaluationRequest("7", Policy(), nlohmann::json::parse(body));
}

TEST(EvaluationRequestTest, CountGivesConsecutiveSeedsFromSeed) {
  auto spec = Parse(R"({"count": 3, "seed": 10})");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  EXPECT_EQ(spec->seeds, (std::vector<uint64_t>{10, 11, 12}));
  EXPECT_TRUE(spec->levels.empty());
  EXPECT_EQ(spec->EpisodeCount(), 3u);
  auto from_zero = Parse(R"({"count": 2})");
  ASSERT_TRUE(from_zero.ok());
  EXPECT_EQ(from_zero->seeds, (std::vector<uint64_t>{0, 1}));
  // A plain evaluation is stored without levels (as before sweeps existed).
  EXPECT_FALSE(ToJson(*spec).contains("levels"));
}

TEST(EvaluationRequestTest, CountAndSeedsErrorsNameTheirField) {
  auto both = Parse(R"({"count": 3, "seeds": [1]})");
  ASSERT_FALSE(both.ok());
  EXPECT_EQ(ErrorFields(both.error()), std::set<std::string>{"count"});
  auto seed_alone = Parse(R"({"seed": 4})");
  ASSERT_FALSE(seed_alone.ok());
  EXPECT_EQ(ErrorFields(seed_alone.error()), std::set<std::string>{"seed"});
  auto too_many = Parse(R"({"count": 1001})");
  ASSERT_FALSE(too_many.ok());
  EXPECT_EQ(ErrorFields(too_many.error()), std::set<std::string>{"count"});
  auto zero = Parse(R"({"count": 0})");
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(ErrorFields(zero.error()), std::set<std::string>{"count"});
  auto overflow = Parse(R"({"count": 2, "seed": 18446744073709551615})");
  ASSERT_FALSE(overflow.ok());
  EXPECT_EQ(ErrorFields(overflow.error()), std::set<std::string>{"seed"});
}

TEST(EvaluationRequestTest, ASweepDerivesOneLevelPerValueFromTheBaseCondition) {
  auto spec = Parse(
      R"({"condition": {"max_speed_m_s": 3, "broken_cables": [5]}, "seeds": [1, 2],
          "sweep": {"noise": [0, 0.1], "start_jitter_m": [0.05], "obstacles": [0.6],
                    "broken_cable": [3, 7]}})");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  ASSERT_EQ(spec->levels.size(), 6u);
  EXPECT_EQ(spec->EpisodeCount(), 12u);
  const std::vector<std::string> fields = {"noise",     "noise",        "start_jitter_m",
                                           "obstacles", "broken_cable", "broken_cable"};
  for (size_t k = 0; k < fields.size(); ++k) {
    EXPECT_EQ(spec->levels[k].field, fields[k]) << k;
    EXPECT_EQ(spec->levels[k].condition.max_speed_m_s, 3.0) << k;  // the base, one field changed
  }
  EXPECT_EQ(spec->levels[1].condition.noise, 0.1);
  EXPECT_EQ(spec->levels[1].condition.broken_cables, std::vector<int>{5});
  EXPECT_EQ(spec->levels[2].condition.start_jitter_m, 0.05);
  ASSERT_TRUE(spec->levels[3].condition.obstacles.has_value());
  EXPECT_EQ(spec->levels[3].condition.obstacles->density_per_100m2, 0.6);
  EXPECT_EQ(spec->levels[4].condition.broken_cables, std::vector<int>{3});
  EXPECT_EQ(spec->levels[5].condition.broken_cables, std::vector<int>{7});
  EXPECT_FALSE(spec->levels[0].condition.obstacles.has_value());
  // Episode k: level k / seeds on seed k % seeds.
  EXPECT_EQ(spec->SeedOf(5), 2u);
  EXPECT_EQ(spec->ConditionOf(5).start_jitter_m, 0.05);
  // Stored and read back unchanged.
  auto stored = EvaluationSpecFromStored(ToJson(*spec));
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(ToJson(*stored), ToJson(*spec));
}

TEST(EvaluationRequestTest, BrokenCableEachBreaksEveryCableInTurn) {
  auto spec = Parse(R"({"sweep": {"broken_cable": "each"}})");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  ASSERT_EQ(spec->levels.size(), 24u);
  for (int i = 0; i < 24; ++i) EXPECT_EQ(spec->levels[i].condition.broken_cables, std::vector<int>{i});
}

TEST(EvaluationRequestTest, SweepErrorsNameTheLevel) {
  auto bad = Parse(
      R"({"sweep": {"noise": [0, 0.1, -1, 11], "start_jitter_m": [9], "broken_cable": [3, 24, 3],
                    "obstacles": [], "wind": [1]}})");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(ErrorFields(bad.error()),
            (std::set<std::string>{"sweep.noise[2]", "sweep.noise[3]", "sweep.start_jitter_m[0]",
                                   "sweep.broken_cable[1]", "sweep.broken_cable[2]", "sweep.obstacles",
                                   "sweep.wind"}));
  // The message is the condition's.
  for (const auto& e : bad.error().errors) {
    if (e.field == "sweep.noise[2]") {
      EXPECT_NE(e.message.find("[0, 10]"), std::string::npos) << e.message;
    }
  }
  auto not_a_number = Parse(R"({"sweep": {"noise": [0, "x"]}})");
  ASSERT_FALSE(not_a_number.ok());
  EXPECT_EQ(ErrorFields(not_a_number.error()), std::set<std::string>{"sweep.noise[1]"});
  // A sweep over a bad base condition is named on the base only.
  auto bad_base = Parse(R"({"condition": {"noise": -1}, "sweep": {"noise": [0.1]}})");
  ASSERT_FALSE(bad_base.ok());
  EXPECT_EQ(ErrorFields(bad_base.error()), std::set<std::string>{"condition.noise"});
  auto empty = Parse(R"({"sweep": {}})");
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(ErrorFields(empty.error()), std::set<std::string>{"sweep"});
  auto each = Parse(R"({"sweep": {"broken_cable": "all"}})");
  ASSERT_FALSE(each.ok());
  EXPECT_EQ(ErrorFields(each.error()), std::set<std::string>{"sweep.broken_cable"});
}

// A stored policy without a genome (a hand-coded best keeps its reduced genome; an imported policy may
// give only cables) is evaluated from its cables, not from a genome derived from them.
TEST(EvaluationRequestTest, APolicyWithoutAGenomeRunsOnItsStoredCables) {
  const sim::RobotSpec robot;
  const sim::Policy handcoded = sim::HandcodedPolicy(robot, 4.39822971502571, 0.0);
  const nlohmann::json cables = sim::ToJson(handcoded, robot).at("cables");
  const nlohmann::json stored = {{"cables", cables}, {"reduced_genome", {0.35, 0.625}}};
  auto spec = ParseEvaluationRequest("17", stored, nlohmann::json::object());
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  EXPECT_FALSE(spec->policy.contains("genome")) << spec->policy.dump();
  auto run = sim::PolicyFromJson(spec->policy, robot);
  ASSERT_TRUE(run.ok());
  EXPECT_EQ(sim::ToJson(*run, robot).at("cables"), cables);
  // A stored genome (the optimiser's exact one) is kept as it is.
  auto with_genome = ParseEvaluationRequest("7", Policy(), nlohmann::json::object());
  ASSERT_TRUE(with_genome.ok());
  EXPECT_EQ(with_genome->policy.at("genome"), Policy().at("genome"));
}

TEST(EvaluationRequestTest, TheEpisodesOfARequestAreBounded) {
  // 24 levels x 1000 seeds = 24000 episodes > 10000.
  auto many = Parse(R"({"count": 1000, "sweep": {"broken_cable": "each"}})");
  ASSERT_FALSE(many.ok());
  EXPECT_EQ(ErrorFields(many.error()), std::set<std::string>{"sweep"});
  auto ok = Parse(R"({"count": 400, "sweep": {"broken_cable": "each"}})");
  EXPECT_TRUE(ok.ok());
  // 10 levels x 1000 seeds of the longest episode: 2e10 steps, within the steps of a job.
  auto longest = Parse(
      R"({"count": 1000, "episode": {"duration_s": 1995, "settle_s": 5},
          "sweep": {"noise": [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]}})");
  EXPECT_TRUE(longest.ok());
  auto eleven =
      Parse(R"({"count": 1000, "sweep": {"noise": [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1]}})");
  ASSERT_FALSE(eleven.ok());
  EXPECT_EQ(ErrorFields(eleven.error()), std::set<std::string>{"sweep"});
}

TEST(EvaluationRequestTest, TheSchemaComesFromTheDeclarations) {
  const nlohmann::json schema = EvaluationRequestSchema();
  EXPECT_EQ(schema.at("properties").at("count").at("maximum"), kMaxEvaluationSeeds);
  EXPECT_TRUE(schema.at("properties").at("sweep").contains("properties") ||
              schema.at("properties").at("sweep").contains("anyOf") ||
              schema.at("properties").at("sweep").contains("oneOf"))
      << schema.at("properties").at("sweep").dump();
}

// Results of a 2-level x 2-seed job, as the store lists them.
std::vector<store::EvaluationResult> Results() {
  std::vector<store::EvaluationResult> results;
  const double distances[] = {1.0, 3.0, 10.0, 20.0};
  const double tensions[] = {5.0, 7.0, 50.0, 40.0};
  for (int k = 0; k < 4; ++k) {
    results.push_back({k,
                       static_cast<uint64_t>(1 + k % 2),
                       {{"distance_m", distances[k]},
                        {"path_length_m", 2.5},
                        {"rotation_rad", 1.0 * k},
                        {"face_changes", k},
                        {"rod_axial_spin_rad_s", 0.0},
                        {"airborne_fraction", 0.25},
                        {"energy_J", 100.0},
                        {"peak_tension_N", tensions[k]},
                        {"peak_motor_speed_m_s", 0.5 * k},
                        {"stretch_blocked_fraction", 0.0},
                        {"obstacles_touched", 0},
                        {"noise_rest_length_dev_rel", 0.0},
                        {"stable", k != 3}}});
  }
  return results;
}

TEST(EvaluationSummaryTest, EachLevelSummarisesItsSeeds) {
  auto spec = Parse(R"({"seeds": [1, 2], "sweep": {"noise": [0, 0.5]}})");
  ASSERT_TRUE(spec.ok());
  const nlohmann::json levels = EvaluationLevelSummaries(*spec, Results());
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_EQ(levels[0].at("field"), "noise");
  EXPECT_EQ(levels[1].at("value"), 0.5);
  EXPECT_EQ(levels[0].at("runs"), 2);
  EXPECT_EQ(levels[0].at("distance_m").at("mean"), 2.0);
  EXPECT_NEAR(levels[0].at("distance_m").at("sd").get<double>(), std::sqrt(2.0), 1e-15);
  // mean -+ t(0.975, 1) sd / sqrt(2) = 2 -+ 12.7062047 x 1 = [-10.7062, 14.7062].
  EXPECT_NEAR(levels[0].at("distance_m").at("ci95_low").get<double>(), 2.0 - 12.706204736174698, 1e-9);
  EXPECT_EQ(levels[1].at("distance_m").at("median"), 15.0);
  EXPECT_EQ(levels[1].at("peak_tension_N_mean"), 45.0);
  EXPECT_EQ(levels[1].at("peak_tension_N_max"), 50.0);
  EXPECT_EQ(levels[1].at("peak_motor_speed_m_s_max"), 1.5);
  EXPECT_EQ(levels[1].at("face_changes_mean"), 2.5);
  EXPECT_EQ(levels[1].at("stable_fraction"), 0.5);
  // A level without runs yet has null figures.
  const std::vector<store::EvaluationResult> first = {Results().front()};
  const nlohmann::json partial = EvaluationLevelSummaries(*spec, first);
  EXPECT_EQ(partial[0].at("runs"), 1);
  EXPECT_TRUE(partial[0].at("distance_m").at("sd").is_null());
  EXPECT_EQ(partial[1].at("runs"), 0);
  EXPECT_TRUE(partial[1].at("distance_m").at("mean").is_null());
}

TEST(EvaluationSummaryTest, TheCsvHasOneRowPerLevelAndSeed) {
  auto spec = Parse(R"({"seeds": [1, 2], "sweep": {"noise": [0, 0.5]}})");
  ASSERT_TRUE(spec.ok());
  const std::string csv = EvaluationCsv(*spec, Results());
  std::istringstream lines(csv);
  std::vector<std::string> rows;
  for (std::string line; std::getline(lines, line);) rows.push_back(line);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].substr(0, 30), "level,field,value,seed,distanc");
  // Results without the cap fractions, Froude number and rotation rate, or the goal's figures and the
  // fitness (stored before they were measured) leave their cells empty.
  EXPECT_EQ(rows[1], "0,noise,0,1,1,2.5,0,0,0,0.25,100,5,0,0,,,,,0,0,,,,,true");
  EXPECT_EQ(rows[4], "1,noise,0.5,2,20,2.5,3,3,0,0.25,100,40,1.5,0,,,,,0,0,,,,,false");
  // A plain evaluation: field and value empty.
  auto plain = Parse(R"({"seeds": [1, 2, 3, 4]})");
  ASSERT_TRUE(plain.ok());
  EXPECT_NE(EvaluationCsv(*plain, Results()).find("\n0,,,2,3,"), std::string::npos);
}

TEST(EvaluationSummaryTest, TheFitnessSummaryIsTheTasksAndOldRowsMeasuredTheDistance) {
  auto spec = Parse(R"({"seeds": [1, 2], "sweep": {"noise": [0, 0.5]}})");
  ASSERT_TRUE(spec.ok());
  // Without a fitness in its rows (stored before tasks existed), the fitness is the distance.
  std::vector<store::EvaluationResult> results = Results();
  nlohmann::json levels = EvaluationLevelSummaries(*spec, results);
  EXPECT_EQ(levels[0].at("fitness_m"), levels[0].at("distance_m"));
  EXPECT_EQ(levels[1].at("fitness_m"), levels[1].at("distance_m"));
  // With one: its summary, the distance's unchanged; a row of a level without one falls back alone.
  for (size_t k = 0; k < 3; ++k) results[k].evaluation["fitness_m"] = -1.0 * static_cast<double>(k + 1);
  levels = EvaluationLevelSummaries(*spec, results);
  EXPECT_EQ(levels[0].at("fitness_m").at("mean"), -1.5);
  EXPECT_EQ(levels[0].at("distance_m").at("mean"), 2.0);
  // Level 1: fitness -3 and the distance 20 of the row without one.
  EXPECT_EQ(levels[1].at("fitness_m").at("mean"), 8.5);
}

TEST(EvaluationRequestTest, TheTaskIsTheRequestsElseThePolicysElseDistance) {
  auto plain = Parse(R"({"seeds": [1]})");
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->task, base::Task{});
  // Stored as before tasks existed, and read back so.
  EXPECT_FALSE(ToJson(*plain).contains("task"));
  EXPECT_EQ(EvaluationSpecFromStored(ToJson(*plain)).value().task, base::Task{});

  auto given = Parse(R"({"seeds": [1], "task": {"kind": "target", "target_distance_m": 15}})");
  ASSERT_TRUE(given.ok()) << given.error().message;
  EXPECT_EQ(given->task.kind, base::TaskKind::kTarget);
  EXPECT_EQ(given->task.target_distance_m, 15.0);
  EXPECT_EQ(EvaluationSpecFromStored(ToJson(*given)).value().task, given->task);

  // A policy trained for a heading task is evaluated on it unless the request says otherwise.
  nlohmann::json trained = Policy();
  trained["task"] = {{"kind", "heading"}, {"heading_rad", 1.0}, {"goal_headings", 2}};
  auto own = ParseEvaluationRequest("7", trained, {{"seeds", {1}}});
  ASSERT_TRUE(own.ok()) << own.error().message;
  EXPECT_EQ(own->task.kind, base::TaskKind::kHeading);
  EXPECT_EQ(own->task.goal_headings, 2);
  auto over = ParseEvaluationRequest("7", trained, {{"task", {{"goal_headings", 1}}}});
  ASSERT_TRUE(over.ok());
  EXPECT_EQ(over->task.kind, base::TaskKind::kHeading);  // the request's keys over the policy's task
  EXPECT_EQ(over->task.goal_headings, 1);
  auto distance = ParseEvaluationRequest("7", trained, {{"task", {{"kind", "distance"}}}});
  ASSERT_TRUE(distance.ok());
  EXPECT_EQ(distance->task.kind, base::TaskKind::kDistance);

  auto bad = Parse(R"({"task": {"kind": 3, "goal_headings": 100000}})");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(ErrorFields(bad.error()), (std::set<std::string>{"task.kind", "task.goal_headings"}));
}

}  // namespace
}  // namespace jobs
