// Experiment requests (server/experiment.cc): expansion into job specs, seeds, errors naming the request
// field, and the summary and CSV of given runs.
#include "server/experiment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "optim/stats.h"

namespace server {
namespace {

// "field: message" of every error, for failure messages.
std::string Describe(const ApiError& error) {
  std::string text;
  for (const auto& e : error.errors) text += e.field + ": " + e.message + "\n";
  return text;
}

std::set<std::string> Fields(const ApiError& error) {
  std::set<std::string> fields;
  for (const auto& e : error.errors) fields.insert(e.field);
  return fields;
}

// A base spec of a small job.
nlohmann::json Base() {
  return nlohmann::json::parse(R"({"algorithm": {"name": "centralized", "population": 6, "survivors": 3},
    "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 3}, "seed": 10})");
}

TEST(ExperimentTest, VaryIsTheCartesianProductWithSeedsPerRun) {
  nlohmann::json body = {{"name", "noise x survivors"},
                         {"base", Base()},
                         {"vary", {{"condition.noise", {0.0, 0.1}}, {"algorithm.survivors", {1, 2, 3}}}},
                         {"runs", 3}};
  auto plan = ParseExperimentRequest(body);
  ASSERT_TRUE(plan.ok()) << Describe(plan.error());
  ASSERT_EQ(plan->arms.size(), 6u);
  // Keys in sorted order, the last (condition.noise) varying fastest.
  EXPECT_EQ(plan->arms[0].name, "algorithm.survivors=1, condition.noise=0.0");
  EXPECT_EQ(plan->arms[1].name, "algorithm.survivors=1, condition.noise=0.1");
  EXPECT_EQ(plan->arms[5].name, "algorithm.survivors=3, condition.noise=0.1");
  EXPECT_EQ(plan->arms[3].set, (nlohmann::json{{"algorithm.survivors", 2}, {"condition.noise", 0.1}}));
  for (const ExperimentArm& arm : plan->arms) {
    ASSERT_EQ(arm.specs.size(), 3u);
    for (size_t r = 0; r < 3; ++r) {
      EXPECT_EQ(arm.specs[r]["seed"], 10 + r);  // base seed + run
      EXPECT_EQ(arm.specs[r]["episode"]["duration_s"], 2.0);
      EXPECT_EQ(arm.specs[r]["algorithm"]["population"], 6);
      EXPECT_TRUE(arm.specs[r]["name"].get<std::string>().ends_with("run " + std::to_string(r)));
    }
  }
  EXPECT_EQ(plan->arms[3].specs[0]["algorithm"]["survivors"], 2);
  EXPECT_EQ(plan->arms[3].specs[0]["condition"]["noise"], 0.1);
  // The specs have every default filled in (what the job resource echoes).
  EXPECT_TRUE(plan->arms[0].specs[0].contains("robot"));
  EXPECT_TRUE(plan->arms_given.is_null());
}

TEST(ExperimentTest, NamedArmsSetWholeBlocksAndDefaultSeed) {
  nlohmann::json base = Base();
  base.erase("seed");
  base.erase("algorithm");  // the arms give it
  nlohmann::json body = {
      {"base", base},
      {"arms",
       {{{"name", "centralized"},
         {"set", {{"algorithm", {{"name", "centralized"}, {"population", 4}, {"survivors", 2}}}}}},
        {{"name", "cmaes"}, {"set", {{"algorithm", {{"name", "cmaes"}, {"population", 4}}}}}}}},
      {"runs", 2}};
  auto plan = ParseExperimentRequest(body);
  ASSERT_TRUE(plan.ok()) << Describe(plan.error());
  ASSERT_EQ(plan->arms.size(), 2u);
  EXPECT_EQ(plan->arms[1].name, "cmaes");
  EXPECT_EQ(plan->arms[1].specs[1]["algorithm"]["name"], "cmaes");
  EXPECT_EQ(plan->arms[0].specs[0]["seed"], 1);  // the spec's default seed
  EXPECT_EQ(plan->arms[0].specs[1]["seed"], 2);
  EXPECT_TRUE(plan->vary.is_null());
  EXPECT_TRUE(plan->arms_given.is_array());
}

TEST(ExperimentTest, ErrorsNameTheRequestField) {
  // A bad value of a varied field: vary.<field>[i].
  nlohmann::json body = {{"base", Base()}, {"vary", {{"algorithm.name", {"centralized", "nosuch"}}}}};
  auto plan = ParseExperimentRequest(body);
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(plan.error().status, 422);
  EXPECT_TRUE(Fields(plan.error()).contains("vary.algorithm.name[1]")) << *Fields(plan.error()).begin();

  // A bad setting of a named arm: arms[i].set.<field>.
  body = {{"base", Base()},
          {"arms",
           {{{"name", "ok"}, {"set", nlohmann::json::object()}},
            {{"name", "bad"}, {"set", {{"condition.noise", -1}}}}}}};
  plan = ParseExperimentRequest(body);
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(Fields(plan.error()), (std::set<std::string>{"arms[1].set.condition.noise"}));

  // A bad field of the base: base.<field>.
  body = {{"base", Base()}, {"vary", {{"condition.noise", {0.0}}}}};
  body["base"]["algorithm"]["population"] = 0;
  plan = ParseExperimentRequest(body);
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(Fields(plan.error()), (std::set<std::string>{"base.algorithm.population"}));

  // A shorthand condition cannot have a field set.
  body = {{"base", Base()}, {"vary", {{"condition.noise", {0.0, 0.1}}}}};
  body["base"]["condition"] = "nominal";
  plan = ParseExperimentRequest(body);
  ASSERT_FALSE(plan.ok());
  EXPECT_TRUE(Fields(plan.error()).contains("vary.condition.noise[0]"));
}

TEST(ExperimentTest, ShapeAndLimits) {
  const auto fields = [](const nlohmann::json& body) {
    auto plan = ParseExperimentRequest(body);
    EXPECT_FALSE(plan.ok());
    return plan ? std::set<std::string>{} : Fields(plan.error());
  };
  // Exactly one of vary and arms.
  EXPECT_EQ(fields({{"base", Base()}}), (std::set<std::string>{"vary"}));
  EXPECT_EQ(fields({{"base", Base()},
                    {"vary", {{"seed", {1}}}},
                    {"arms", {{{"name", "a"}, {"set", nlohmann::json::object()}}}}}),
            (std::set<std::string>{"arms"}));
  // Required base, runs in range, unknown keys, bad dotted paths, empty value lists, duplicate names.
  EXPECT_TRUE(fields({{"vary", {{"seed", {1}}}}}).contains("base"));
  EXPECT_EQ(fields({{"base", Base()}, {"vary", {{"seed", {1}}}}, {"runs", 0}}),
            (std::set<std::string>{"runs"}));
  EXPECT_EQ(fields({{"base", Base()}, {"vary", {{"seed", {1}}}}, {"bogus", 1}}),
            (std::set<std::string>{"bogus"}));
  EXPECT_EQ(fields({{"base", Base()}, {"vary", {{"a..b", {1}}}}}), (std::set<std::string>{"vary.a..b"}));
  EXPECT_EQ(fields({{"base", Base()}, {"vary", {{"seed", nlohmann::json::array()}}}}),
            (std::set<std::string>{"vary.seed"}));
  EXPECT_EQ(fields({{"base", Base()}, {"arms", {{{"name", "a"}}, {{"name", "a"}}}}}),
            (std::set<std::string>{"arms[1].name"}));
  EXPECT_EQ(fields({{"base", Base()}, {"arms", {{{"set", nlohmann::json::object()}}}}}),
            (std::set<std::string>{"arms[0].name"}));
  // At most kMaxExperimentJobs jobs: 11 arms x 100 runs is too many.
  nlohmann::json seeds = nlohmann::json::array();
  for (int i = 0; i < 11; ++i) seeds.push_back(i * 1000);
  EXPECT_EQ(fields({{"base", Base()}, {"vary", {{"seed", seeds}}}, {"runs", 100}}),
            (std::set<std::string>{"runs"}));
  // At most kMaxExperimentArms arms.
  nlohmann::json many = nlohmann::json::array();
  for (int i = 0; i < 11; ++i) many.push_back(i);
  EXPECT_EQ(fields({{"base", Base()}, {"vary", {{"seed", many}, {"condition.noise", many}}}}),
            (std::set<std::string>{"vary"}));
  // Not an object at all.
  EXPECT_EQ(fields(nlohmann::json::array()), (std::set<std::string>{"body"}));
}

// A run of arm `arm` with final fitness `best` and history rows (evaluations, best so far).
ExperimentRun MakeRun(int64_t arm, int64_t run, const std::string& state, double best,
                      std::vector<std::pair<int64_t, double>> rows) {
  ExperimentRun r;
  r.arm_index = arm;
  r.run = run;
  r.job_id = std::to_string(10 * arm + run + 1);
  r.state = state;
  r.seed = static_cast<uint64_t>(run + 1);
  r.best_fitness_m = best;
  int64_t generation = 0;
  for (const auto& [evaluations, so_far] : rows) {
    base::GenerationStats row;
    row.generation = ++generation;
    row.evaluations = evaluations;
    row.best_so_far_m = so_far;
    row.best_m = so_far;
    row.mean_m = so_far / 2;
    r.history.push_back(row);
    r.generation = row.generation;
    r.evaluations = row.evaluations;
  }
  return r;
}

TEST(ExperimentTest, SummaryOverCompletedRuns) {
  const std::vector<ExperimentArm> arms = {{"a", {{"algorithm.population", 4}}, {}},
                                           {"b", {{"algorithm.population", 8}}, {}}};
  // Arm a commits every 4 evaluations, arm b every 8; arm b's third run is still running.
  const std::vector<ExperimentRun> runs = {
      MakeRun(0, 0, "completed", 3.0, {{4, 1.0}, {8, 2.0}, {12, 3.0}}),
      MakeRun(0, 1, "completed", 5.0, {{4, 2.0}, {8, 5.0}, {12, 5.0}}),
      MakeRun(0, 2, "completed", 4.0, {{4, 4.0}, {8, 4.0}, {12, 4.0}}),
      MakeRun(1, 0, "completed", 6.0, {{8, 6.0}, {16, 6.0}}),
      MakeRun(1, 1, "completed", 9.0, {{8, 7.0}, {16, 9.0}}),
      MakeRun(1, 2, "running", 1.0, {{8, 1.0}}),
  };
  const nlohmann::json summary = ExperimentSummary(arms, runs);
  EXPECT_EQ(summary["completed_runs"], 5);
  EXPECT_EQ(summary["total_runs"], 6);
  const nlohmann::json& a = summary["arms"][0];
  const nlohmann::json& b = summary["arms"][1];
  EXPECT_EQ(a["arm"], "a");
  EXPECT_EQ(a["runs"], 3);
  EXPECT_EQ(a["completed"], 3);
  EXPECT_EQ(b["runs"], 3);
  EXPECT_EQ(b["completed"], 2);
  EXPECT_DOUBLE_EQ(a["final_mean_m"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(a["final_sd_m"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(a["final_median_m"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(b["final_mean_m"].get<double>(), 7.5);  // the running run is left out
  const double half = optim::StudentTQuantile(0.975, 2) / std::sqrt(3.0);
  EXPECT_NEAR(a["ci95_m"][0].get<double>(), 4.0 - half, 1e-12);
  EXPECT_NEAR(a["ci95_m"][1].get<double>(), 4.0 + half, 1e-12);
  // Curve of a against evaluations: every run has rows at 4, 8, 12.
  const nlohmann::json& curve = a["curve"]["evaluations"];
  ASSERT_EQ(curve.size(), 3u);
  EXPECT_EQ(curve[1]["evaluations"], 8);
  EXPECT_EQ(curve[1]["n"], 3);
  EXPECT_NEAR(curve[1]["mean_m"].get<double>(), 11.0 / 3.0, 1e-12);
  EXPECT_EQ(a["curve"]["generations"].size(), 3u);
  EXPECT_EQ(b["curve"]["evaluations"].size(), 2u);
  // The one comparison, a against b: Welch's and Mann-Whitney's figures of the finals.
  ASSERT_EQ(summary["comparisons"].size(), 1u);
  const nlohmann::json& c = summary["comparisons"][0];
  EXPECT_EQ(c["a"], "a");
  EXPECT_EQ(c["b"], "b");
  EXPECT_EQ(c["n_a"], 3);
  EXPECT_EQ(c["n_b"], 2);
  const std::vector<double> fa = {3, 5, 4};
  const std::vector<double> fb = {6, 9};
  const optim::WelchTest welch = optim::Welch(fa, fb);
  EXPECT_DOUBLE_EQ(c["t"].get<double>(), welch.t);
  EXPECT_DOUBLE_EQ(c["df"].get<double>(), welch.df);
  EXPECT_DOUBLE_EQ(c["p_value"].get<double>(), welch.p_value);
  EXPECT_DOUBLE_EQ(c["mean_difference_m"].get<double>(), -3.5);
  EXPECT_EQ(c["mann_whitney_u"], 0.0);  // every a below every b
  EXPECT_EQ(c["mann_whitney_method"], "exact");
  EXPECT_NEAR(c["mann_whitney_p"].get<double>(), 0.2, 1e-12);  // 2 / C(5, 2)
  EXPECT_EQ(c["a12"], 0.0);
  // Paired by run and seed: runs 0 and 1 completed in both arms (3 - 6, 5 - 9); b's run 2 still runs.
  EXPECT_EQ(c["pairs"], 2);
  EXPECT_EQ(c["wilcoxon_w"], 0.0);  // both differences negative
  EXPECT_EQ(c["wilcoxon_method"], "exact");
  EXPECT_DOUBLE_EQ(c["wilcoxon_p"].get<double>(), 0.5);  // 2 P(W <= 0) = 2 / 2^2
}

TEST(ExperimentTest, OnlyRunsWithTheSameSeedArePaired) {
  const std::vector<ExperimentArm> arms = {{"a", {}, {}}, {"b", {{"seed", 100}}, {}}};
  std::vector<ExperimentRun> runs = {
      MakeRun(0, 0, "completed", 3.0, {{4, 3.0}}), MakeRun(0, 1, "completed", 5.0, {{4, 5.0}}),
      MakeRun(1, 0, "completed", 6.0, {{4, 6.0}}), MakeRun(1, 1, "completed", 9.0, {{4, 9.0}})};
  for (ExperimentRun& run : runs) {
    if (run.arm_index == 1) run.seed += 100;  // the arm varies the seed: no run shares its stream
  }
  const nlohmann::json c = ExperimentSummary(arms, runs)["comparisons"][0];
  EXPECT_EQ(c["pairs"], 0);
  EXPECT_TRUE(c["wilcoxon_p"].is_null());
  EXPECT_TRUE(c["wilcoxon_method"].is_null());
  EXPECT_FALSE(c["p_value"].is_null());  // the unpaired tests still compare them
}

TEST(ExperimentTest, SummaryWithoutCompletedRunsIsNull) {
  const std::vector<ExperimentArm> arms = {{"a", {}, {}}, {"b", {}, {}}};
  const std::vector<ExperimentRun> runs = {MakeRun(0, 0, "queued", 0.0, {}),
                                           MakeRun(1, 0, "running", 1.0, {{4, 1.0}})};
  const nlohmann::json summary = ExperimentSummary(arms, runs);
  EXPECT_EQ(summary["completed_runs"], 0);
  EXPECT_TRUE(summary["arms"][0]["final_mean_m"].is_null());
  EXPECT_TRUE(summary["arms"][0]["curve"]["evaluations"].empty());
  EXPECT_TRUE(summary["comparisons"][0]["p_value"].is_null());
  EXPECT_TRUE(summary["comparisons"][0]["mann_whitney_method"].is_null());
  // JSON without NaN: it dumps.
  EXPECT_NO_THROW((void)summary.dump());
}

TEST(ExperimentTest, TidyCsv) {
  const std::vector<ExperimentArm> arms = {{"x=1, y=2", {}, {}}};
  const std::vector<ExperimentRun> runs = {MakeRun(0, 0, "completed", 2.5, {{4, 1.0}, {8, 2.5}}),
                                           MakeRun(0, 1, "running", 0.5, {{4, 0.5}})};
  EXPECT_EQ(ExperimentRunsCsv(arms, runs),
            "arm,arm_index,run,job_id,seed,state,generations,evaluations,final_fitness_m\n"
            "\"x=1, y=2\",0,0,1,1,completed,2,8,2.5\n"
            "\"x=1, y=2\",0,1,2,2,running,1,4,0.5\n");
  EXPECT_EQ(ExperimentCurvesCsv(arms, runs),
            "arm,arm_index,run,job_id,state,generation,evaluations,best_so_far_m,best_m,mean_m\n"
            "\"x=1, y=2\",0,0,1,completed,1,4,1,1,0.5\n"
            "\"x=1, y=2\",0,0,1,completed,2,8,2.5,2.5,1.25\n"
            "\"x=1, y=2\",0,1,2,running,1,4,0.5,0.5,0.25\n");
}

}  // namespace
}  // namespace server
