// Experiment requests (jobs/experiment.cc): expansion into job specs, seeds, errors naming the request
// field, and the summary and CSV of given runs.
#include "jobs/experiment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "base/wire.h"
#include "optim/stats.h"
#include "tests/base/record_schema.h"

namespace jobs {
namespace {

std::set<std::string> Fields(const Error& error) {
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

TEST(ExperimentTest, ASeedGivenAsItsDigitsCountsRunsOnLikeAnInteger) {
  // 2^53 + 1 and 2^64 - runs: past a double, exact; each run its own seed (a string seed once gave every
  // run the same one).
  for (const auto& [given, first] :
       {std::pair<nlohmann::json, uint64_t>{"9007199254740993", 9007199254740993u},
        {"18446744073709551613", UINT64_MAX - 2},
        {uint64_t{9007199254740993}, 9007199254740993u}}) {
    nlohmann::json base = Base();
    base["seed"] = given;
    auto plan =
        ParseExperimentRequest({{"base", base}, {"vary", {{"condition.noise", {0, 0.1}}}}, {"runs", 3}});
    ASSERT_TRUE(plan.ok()) << Describe(plan.error());
    for (const ExperimentArm& arm : plan->arms) {
      ASSERT_EQ(arm.specs.size(), 3u);
      for (uint64_t r = 0; r < 3; ++r) EXPECT_EQ(arm.specs[r]["seed"].get<uint64_t>(), first + r) << given;
    }
  }
  // One past what 3 runs can count to, and seeds that are no seeds: named.
  for (const nlohmann::json& bad :
       {nlohmann::json("18446744073709551614"), nlohmann::json(-1), nlohmann::json("1x")}) {
    nlohmann::json base = Base();
    base["seed"] = bad;
    auto plan = ParseExperimentRequest({{"base", base}, {"vary", {{"condition.noise", {0}}}}, {"runs", 3}});
    ASSERT_FALSE(plan.ok()) << bad;
    EXPECT_TRUE(Fields(plan.error()).contains("base.seed")) << bad << ": " << *Fields(plan.error()).begin();
  }
}

TEST(ExperimentTest, ErrorsNameTheRequestField) {
  // A bad value of a varied field: vary.<field>[i].
  nlohmann::json body = {{"base", Base()}, {"vary", {{"algorithm.name", {"centralized", "nosuch"}}}}};
  auto plan = ParseExperimentRequest(body);
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(plan.error().code, ErrorCode::kInvalidField);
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
  const std::vector<ExperimentArm> arms = {{"a", {{"episode.duration_s", 4}}, {}},
                                           {"b", {{"episode.duration_s", 8}}, {}}};
  // Arm a commits every 4 evaluations, arm b every 8 (same algorithm and seeds: real pairs); arm b's
  // third run is still running.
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
  // Paired by run: runs 0 and 1 completed in both arms (3 - 6, 5 - 9); b's run 2 still runs.
  EXPECT_EQ(c["pairs"], 2);
  EXPECT_EQ(c["wilcoxon_w"], 0.0);  // both differences negative
  EXPECT_EQ(c["wilcoxon_method"], "exact");
  EXPECT_DOUBLE_EQ(c["wilcoxon_p"].get<double>(), 0.5);  // 2 P(W <= 0) = 2 / 2^2
  EXPECT_TRUE(c["wilcoxon_absent"].is_null());
  // A family of one comparison: Holm leaves each p as it is.
  EXPECT_EQ(c["p_value_holm"], c["p_value"]);
  EXPECT_EQ(c["mann_whitney_p_holm"], c["mann_whitney_p"]);
  EXPECT_EQ(c["wilcoxon_p_holm"], c["wilcoxon_p"]);
  EXPECT_EQ(summary["holm_family_sizes"],
            (nlohmann::json{{"welch", 1}, {"mann_whitney", 1}, {"wilcoxon", 1}}));
  EXPECT_EQ(a["n_eff"], 3);
  EXPECT_EQ(b["n_eff"], 2);
}

// Runs of two arms `a` and `b` with the given finals, run r of each with seed r + 1 and the given
// algorithm blocks.
std::vector<ExperimentRun> TwoArms(const std::vector<double>& a, const std::vector<double>& b,
                                   const nlohmann::json& algorithm_a, const nlohmann::json& algorithm_b) {
  std::vector<ExperimentRun> runs;
  for (size_t r = 0; r < a.size(); ++r) {
    runs.push_back(MakeRun(0, static_cast<int64_t>(r), "completed", a[r], {{4, a[r]}}));
    runs.back().algorithm = algorithm_a;
  }
  for (size_t r = 0; r < b.size(); ++r) {
    runs.push_back(MakeRun(1, static_cast<int64_t>(r), "completed", b[r], {{4, b[r]}}));
    runs.back().algorithm = algorithm_b;
  }
  return runs;
}

const std::vector<ExperimentArm> kTwoArms = {{"a", {}, {}}, {"b", {}, {}}};

TEST(ExperimentTest, PairsOnlyRunsThatShareTheirRandomStreams) {
  const nlohmann::json ccea = {{"name", "ccea"}, {"population", 10}};
  const nlohmann::json cmaes = {{"name", "cmaes"}, {"population", 4}};
  const std::vector<double> fa = {3.0, 5.0, 4.5, 7.0};
  const std::vector<double> fb = {6.0, 9.0, 4.0, 8.5};
  // The same algorithm block and seeds (arms that differ in, say, the condition): real pairs.
  nlohmann::json c = ExperimentSummary(kTwoArms, TwoArms(fa, fb, ccea, ccea))["comparisons"][0];
  EXPECT_EQ(c["pairs"], 4);
  EXPECT_EQ(c["wilcoxon_p"], optim::Wilcoxon(fa, fb).p_value);
  EXPECT_TRUE(c["wilcoxon_absent"].is_null());
  // Two algorithms: each draws from its own seed domain, so run r of one shares nothing with run r of
  // the other. No pairs, no signed-rank figures, and the reason; the unpaired tests still compare them.
  c = ExperimentSummary(kTwoArms, TwoArms(fa, fb, ccea, cmaes))["comparisons"][0];
  EXPECT_EQ(c["pairs"], 0);
  EXPECT_TRUE(c["wilcoxon_w"].is_null());
  EXPECT_TRUE(c["wilcoxon_p"].is_null());
  EXPECT_TRUE(c["wilcoxon_p_holm"].is_null());
  EXPECT_TRUE(c["wilcoxon_method"].is_null());
  EXPECT_EQ(c["wilcoxon_absent"], "algorithm_differs");
  EXPECT_FALSE(c["p_value"].is_null());
  EXPECT_FALSE(c["mann_whitney_p"].is_null());
  // One algorithm with other parameters draws differently from the same seed too.
  nlohmann::json bigger = ccea;
  bigger["population"] = 20;
  c = ExperimentSummary(kTwoArms, TwoArms(fa, fb, ccea, bigger))["comparisons"][0];
  EXPECT_EQ(c["wilcoxon_absent"], "algorithm_differs");
  // The same algorithm with other seeds (an arm that sets "seed").
  std::vector<ExperimentRun> runs = TwoArms(fa, fb, ccea, ccea);
  for (ExperimentRun& run : runs) {
    if (run.arm_index == 1) run.seed += 100;
  }
  c = ExperimentSummary(kTwoArms, runs)["comparisons"][0];
  EXPECT_EQ(c["pairs"], 0);
  EXPECT_EQ(c["wilcoxon_absent"], "seed_differs");
  // Real pairs by design, but no run index completed in both arms yet.
  runs = TwoArms(fa, fb, ccea, ccea);
  for (ExperimentRun& run : runs) run.state = run.arm_index == 0 ? "completed" : "running";
  c = ExperimentSummary(kTwoArms, runs)["comparisons"][0];
  EXPECT_EQ(c["wilcoxon_absent"], "no_pairs");
  // Every paired difference zero: the signed-rank test has nothing to rank.
  c = ExperimentSummary(kTwoArms, TwoArms(fa, fa, ccea, ccea))["comparisons"][0];
  EXPECT_EQ(c["pairs"], 4);
  EXPECT_TRUE(c["wilcoxon_p"].is_null());
  EXPECT_EQ(c["wilcoxon_absent"], "no_difference");
}

TEST(ExperimentTest, IdenticalRunsAreOneObservation) {
  // Arm "grid" is deterministic: its three runs end on the same final (as a grid search does, whatever
  // its seed). Arms "x" and "y" vary.
  const std::vector<ExperimentArm> arms = {{"grid", {}, {}}, {"x", {}, {}}, {"y", {}, {}}};
  const std::vector<double> grid = {5.0, 5.0, 5.0};
  const std::vector<double> x = {3.0, 4.0, 4.5};
  const std::vector<double> y = {6.0, 7.5, 9.0};
  std::vector<ExperimentRun> runs;
  const std::vector<std::vector<double>> finals = {grid, x, y};
  for (size_t arm = 0; arm < finals.size(); ++arm) {
    for (size_t r = 0; r < finals[arm].size(); ++r) {
      runs.push_back(MakeRun(static_cast<int64_t>(arm), static_cast<int64_t>(r), "completed", finals[arm][r],
                             {{4, finals[arm][r]}}));
    }
  }
  const nlohmann::json summary = ExperimentSummary(arms, runs);
  EXPECT_EQ(summary["arms"][0]["completed"], 3);
  EXPECT_EQ(summary["arms"][0]["n_eff"], 1);
  EXPECT_EQ(summary["arms"][0]["final_sd_m"], 0.0);
  EXPECT_EQ(summary["arms"][1]["n_eff"], 3);
  // grid vs x and grid vs y: described (difference, U, A12) but not tested as if grid had 3 independent
  // runs (Welch's t against a zero spread is a one-sample test with df 2).
  for (int k : {0, 1}) {
    const nlohmann::json& c = summary["comparisons"][k];
    EXPECT_EQ(c["a"], "grid");
    EXPECT_FALSE(c["mean_difference_m"].is_null());
    EXPECT_FALSE(c["a12"].is_null());
    for (const char* key :
         {"p_value", "p_value_holm", "mann_whitney_p", "mann_whitney_p_holm", "mann_whitney_method",
          "wilcoxon_p", "wilcoxon_p_holm", "wilcoxon_method", "runs_for_80_power"}) {
      EXPECT_TRUE(c[key].is_null()) << key << " " << c.dump();
    }
    for (const char* key :
         {"welch_absent", "mann_whitney_absent", "wilcoxon_absent", "runs_for_80_power_absent"}) {
      EXPECT_EQ(c[key], "identical_runs") << key;
    }
  }
  // x vs y is tested, alone in each family: its Holm p's are the raw ones.
  const nlohmann::json& xy = summary["comparisons"][2];
  EXPECT_EQ(xy["p_value"], optim::Welch(x, y).p_value);
  EXPECT_EQ(xy["p_value_holm"], xy["p_value"]);
  EXPECT_EQ(xy["mann_whitney_p_holm"], xy["mann_whitney_p"]);
  EXPECT_EQ(xy["wilcoxon_p_holm"], xy["wilcoxon_p"]);
  EXPECT_TRUE(xy["welch_absent"].is_null());
  EXPECT_EQ(summary["holm_family_sizes"],
            (nlohmann::json{{"welch", 1}, {"mann_whitney", 1}, {"wilcoxon", 1}}));
}

TEST(ExperimentTest, HolmAdjustsEachTestAcrossAllPairs) {
  // Four arms, six comparisons: every test's p's form one family of m = 6.
  const std::vector<ExperimentArm> arms = {{"a", {}, {}}, {"b", {}, {}}, {"c", {}, {}}, {"d", {}, {}}};
  const std::vector<std::vector<double>> finals = {{3.0, 4.0, 4.5, 3.5, 4.2},
                                                   {6.0, 7.5, 9.0, 6.5, 8.0},
                                                   {4.1, 5.0, 3.9, 4.8, 4.4},
                                                   {10.0, 12.5, 9.5, 11.0, 10.2}};
  std::vector<ExperimentRun> runs;
  for (size_t arm = 0; arm < finals.size(); ++arm) {
    for (size_t r = 0; r < finals[arm].size(); ++r) {
      runs.push_back(MakeRun(static_cast<int64_t>(arm), static_cast<int64_t>(r), "completed", finals[arm][r],
                             {{4, finals[arm][r]}}));
    }
  }
  const nlohmann::json summary = ExperimentSummary(arms, runs);
  ASSERT_EQ(summary["comparisons"].size(), 6u);
  EXPECT_EQ(summary["holm_family_sizes"],
            (nlohmann::json{{"welch", 6}, {"mann_whitney", 6}, {"wilcoxon", 6}}));
  for (const char* key : {"p_value", "mann_whitney_p", "wilcoxon_p"}) {
    std::vector<double> raw;
    for (const nlohmann::json& c : summary["comparisons"]) raw.push_back(c[key].get<double>());
    const std::vector<double> adjusted = optim::HolmAdjusted(raw);
    bool changed = false;
    for (size_t i = 0; i < raw.size(); ++i) {
      const double holm = summary["comparisons"][i][std::string(key) + "_holm"].get<double>();
      EXPECT_EQ(holm, adjusted[i]) << key << " " << i;
      EXPECT_GE(holm, raw[i]);
      changed = changed || holm > raw[i];
    }
    EXPECT_TRUE(changed) << key;  // six tests: the smallest p is multiplied by 6
  }
  // The smallest raw Welch p of the six, recomputed from the finals, is multiplied by m = 6.
  const double smallest =
      std::min({optim::Welch(finals[0], finals[1]).p_value, optim::Welch(finals[0], finals[2]).p_value,
                optim::Welch(finals[0], finals[3]).p_value, optim::Welch(finals[1], finals[2]).p_value,
                optim::Welch(finals[1], finals[3]).p_value, optim::Welch(finals[2], finals[3]).p_value});
  double smallest_holm = 1.0;
  for (const nlohmann::json& c : summary["comparisons"])
    smallest_holm = std::min(smallest_holm, c["p_value_holm"].get<double>());
  EXPECT_DOUBLE_EQ(smallest_holm, std::min(1.0, 6.0 * smallest));
}

TEST(ExperimentTest, RunsForEightyPercentPower) {
  // Observed d = (mean_a - mean_b) / pooled sd: a = {3, 4, 5} (mean 4, sd 1), b = {4, 5, 6} (mean 5, sd
  // 1): d = -1, which needs 17 runs per arm (Cohen 1988, Table 2.4.1; tests/optim/stats_test.cc).
  nlohmann::json c = ExperimentSummary(kTwoArms, TwoArms({3, 4, 5}, {4, 5, 6}, {}, {}))["comparisons"][0];
  EXPECT_DOUBLE_EQ(c["effect_size"].get<double>(), -1.0);
  EXPECT_EQ(c["runs_for_80_power"], optim::RunsForPower(-1.0, 0.8, 0.05));
  EXPECT_EQ(c["runs_for_80_power"], 17);
  EXPECT_TRUE(c["runs_for_80_power_absent"].is_null());
  // Equal means: no effect to detect.
  c = ExperimentSummary(kTwoArms, TwoArms({3, 4, 5}, {5, 4, 3}, {}, {}))["comparisons"][0];
  EXPECT_TRUE(c["runs_for_80_power"].is_null());
  EXPECT_EQ(c["runs_for_80_power_absent"], "no_effect");
  // d = 0.1 / 1 needs about 2 (1.96 + 0.84)^2 / 0.01 = 1570 runs, past the cap of 1000.
  c = ExperimentSummary(kTwoArms, TwoArms({3, 4, 5}, {2.9, 3.9, 4.9}, {}, {}))["comparisons"][0];
  EXPECT_NEAR(c["effect_size"].get<double>(), 0.1, 1e-12);
  EXPECT_TRUE(c["runs_for_80_power"].is_null());
  EXPECT_EQ(c["runs_for_80_power_absent"], "beyond_cap");
  // One run in an arm: no spread, no d, no Welch test (Mann-Whitney still ranks them).
  c = ExperimentSummary(kTwoArms, TwoArms({3}, {4, 5, 6}, {}, {}))["comparisons"][0];
  EXPECT_EQ(c["runs_for_80_power_absent"], "too_few_runs");
  EXPECT_EQ(c["welch_absent"], "too_few_runs");
  EXPECT_TRUE(c["mann_whitney_absent"].is_null());
  EXPECT_FALSE(c["mann_whitney_p"].is_null());
}

TEST(ExperimentTest, ComparisonsHaveTheDeclaredColumns) {
  const nlohmann::json summary = ExperimentSummary(kTwoArms, TwoArms({3, 4, 5}, {4, 5, 7}, {}, {}));
  std::set<std::string> declared;
  for (const std::string& name : ExperimentComparisonFields().Names())
    EXPECT_TRUE(declared.insert(name).second);
  std::set<std::string> keys;
  for (const auto& [key, _] : summary["comparisons"][0].items()) keys.insert(key);
  EXPECT_EQ(keys, declared);
  // Every reason given is one the column declares (its schema's enum).
  const nlohmann::json schema = ExperimentComparisonFields().RecordSchema();
  for (const char* column :
       {"welch_absent", "mann_whitney_absent", "wilcoxon_absent", "runs_for_80_power_absent"}) {
    const nlohmann::json& reasons = schema.at("properties").at(column).at("enum");
    EXPECT_NE(std::find(reasons.begin(), reasons.end(), summary["comparisons"][0][column]), reasons.end())
        << column;
  }
  EXPECT_EQ(schema.at("properties").at("wilcoxon_absent").at("enum"),
            (nlohmann::json{"algorithm_differs", "seed_differs", "no_pairs", "identical_runs",
                            "no_difference", nullptr}));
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
  EXPECT_TRUE(summary["comparisons"][0]["p_value_holm"].is_null());
  EXPECT_TRUE(summary["comparisons"][0]["mann_whitney_method"].is_null());
  EXPECT_EQ(summary["comparisons"][0]["welch_absent"], "too_few_runs");
  EXPECT_EQ(summary["comparisons"][0]["mann_whitney_absent"], "too_few_runs");
  EXPECT_EQ(summary["comparisons"][0]["wilcoxon_absent"], "no_pairs");
  EXPECT_EQ(summary["arms"][0]["n_eff"], 0);
  EXPECT_EQ(summary["holm_family_sizes"],
            (nlohmann::json{{"welch", 0}, {"mann_whitney", 0}, {"wilcoxon", 0}}));
  // JSON without NaN: it dumps.
  EXPECT_NO_THROW((void)summary.dump());
}

TEST(ExperimentTest, TidyCsv) {
  const std::vector<ExperimentArm> arms = {{"x=1, y=2", {}, {}}};
  std::vector<ExperimentRun> runs = {MakeRun(0, 0, "completed", 2.5, {{4, 1.0}, {8, 2.5}}),
                                     MakeRun(0, 1, "running", 0.5, {{4, 0.5}})};
  runs[0].test_mean_m = 1.25;  // the completed run's held-out test; the running one has none yet
  EXPECT_EQ(ExperimentRunsCsv(arms, runs),
            "arm,arm_index,run,job_id,seed,state,generation,evaluations,best_fitness_m,test_mean_m,"
            "generations,final_fitness_m\n"
            "\"x=1, y=2\",0,0,1,1,completed,2,8,2.5,1.25,2,2.5\n"
            "\"x=1, y=2\",0,1,2,2,running,1,4,0.5,,1,0.5\n");
  EXPECT_EQ(ExperimentCurvesCsv(arms, runs),
            "arm,arm_index,run,job_id,state,generation,evaluations,best_so_far_m,best_m,mean_m\n"
            "\"x=1, y=2\",0,0,1,completed,1,4,1,1,0.5\n"
            "\"x=1, y=2\",0,0,1,completed,2,8,2.5,2.5,1.25\n"
            "\"x=1, y=2\",0,1,2,running,1,4,0.5,0.5,0.25\n");
}

TEST(ExperimentTest, ComparisonsCsv) {
  // One row per comparison, the declared columns in order; null cells empty, names quoted as needed.
  const std::vector<ExperimentArm> arms = {{"x=1, y=2", {}, {}}, {"b", {}, {}}};
  const nlohmann::json summary = ExperimentSummary(arms, TwoArms({3, 4, 5}, {4, 5, 6}, {}, {}));
  const std::string csv = ExperimentComparisonsCsv(summary);
  std::string header;
  for (const std::string& name : ExperimentComparisonFields().Names()) {
    if (!header.empty()) header += ',';
    header += name;
  }
  ASSERT_TRUE(csv.starts_with(header + "\n")) << csv;
  const std::string row = csv.substr(header.size() + 1);
  ASSERT_EQ(std::ranges::count(row, '\n'), 1) << csv;
  const nlohmann::json& c = summary["comparisons"][0];
  // a, b, n_a, n_b, the difference -1 and d -1; p_value and p_value_holm (equal, one comparison);
  // welch_absent empty.
  const std::string p = base::ShortestNumber(c["p_value"].get<double>());
  EXPECT_TRUE(row.starts_with("\"x=1, y=2\",b,3,3,-1,-1,")) << row;
  EXPECT_NE(row.find("," + p + "," + p + ",,"), std::string::npos) << row;
  EXPECT_TRUE(row.ends_with(",17,\n")) << row;  // runs_for_80_power, and no reason
  // No comparisons (one arm): the header alone.
  EXPECT_EQ(ExperimentComparisonsCsv(ExperimentSummary({{"only", {}, {}}}, {})), header + "\n");
}

// The runs of a real small plan (2 x 2 arms varied over the base, 3 runs each) as the service would list
// them: the plan's seeds and algorithm blocks, every kind of state, an arm whose runs are all identical,
// some runs with a held-out test and some without.
std::pair<ExperimentPlan, std::vector<ExperimentRun>> SmallExperiment() {
  auto plan =
      ParseExperimentRequest({{"name", "small"},
                              {"base", Base()},
                              {"vary", {{"algorithm.survivors", {1, 2}}, {"condition.noise", {0.0, 0.1}}}},
                              {"runs", 3}});
  EXPECT_TRUE(plan.ok()) << Describe(plan.error());
  std::vector<ExperimentRun> runs;
  const std::vector<std::vector<double>> finals = {
      {3.0, 4.5, 5.25}, {2.0, 2.0, 2.0}, {6.5, 1.0, 4.0}, {7.0, 8.5, 6.0}};
  const std::vector<std::string> states = {"completed", "completed", "failed", "running"};
  for (size_t a = 0; a < plan->arms.size(); ++a) {
    const ExperimentArm& arm = plan->arms[a];
    for (size_t r = 0; r < arm.specs.size(); ++r) {
      const double final = finals[a][r];
      const std::string& state = a == 2 && r == 1 ? states[2] : a == 3 && r == 2 ? states[3] : states[0];
      ExperimentRun run =
          MakeRun(static_cast<int64_t>(a), static_cast<int64_t>(r), state, final,
                  {{6, final / 2}, {12, final * 0.75}, {18 + 6 * static_cast<int64_t>(r), final}});
      run.arm = arm.name;
      run.seed = arm.specs[r].at("seed").get<uint64_t>();
      run.algorithm = {{"algorithm", arm.specs[r].at("algorithm")},
                       {"objective", arm.specs[r].value("objective", nlohmann::json())}};
      if (r != 1 || a == 1) run.test_mean_m = final * 0.9 - 0.1 * static_cast<double>(a);
      runs.push_back(std::move(run));
    }
  }
  return {std::move(*plan), std::move(runs)};
}

// The summary of SmallExperiment, as the hand-written writer before the declarations wrote it (captured
// from it once: TENSEGRITY_WRITE_GOLDEN=1 rewrites the file).
TEST(ExperimentTest, SummaryOfASmallPlanIsTheCapturedOne) {
  const auto [plan, runs] = SmallExperiment();
  const std::string written = ExperimentSummary(plan.arms, runs).dump(1) + "\n";
  const std::string path = std::string(TENSEGRITY_FIXTURES_DIR) + "/experiment_summary.json";
  if (std::getenv("TENSEGRITY_WRITE_GOLDEN") != nullptr) std::ofstream(path) << written;
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::stringstream captured;
  captured << in.rdbuf();
  EXPECT_EQ(written, captured.str());
}

// The summary's records and their schemas come from one declaration each: the summary of a real plan
// conforms to its RecordSchema, arm by arm and comparison by comparison, and each record's keys are its
// schema's (a training arm with its curve, a test arm without).
TEST(ExperimentTest, SummaryOfASmallPlanConformsToItsRecordSchemas) {
  const auto [plan, runs] = SmallExperiment();
  const nlohmann::json summary = ExperimentSummary(plan.arms, runs);
  const nlohmann::json schema = ExperimentSummaryFields().RecordSchema();
  EXPECT_EQ(base::testing::SchemaMismatches(schema, summary), std::vector<std::string>{});
  EXPECT_EQ(base::testing::Keys(summary), base::testing::Keys(schema.at("properties")));
  EXPECT_EQ(base::testing::Keys(summary["test"]),
            base::testing::Keys(schema["properties"]["test"]["properties"]));
  const nlohmann::json arm = ExperimentArmSummaryFields().RecordSchema();
  const nlohmann::json comparison = ExperimentComparisonFields().RecordSchema();
  // The curve is the one member that is not required: absent in the test's arms.
  std::vector<std::string> required = ExperimentArmSummaryFields().Names();
  std::erase(required, "curve");
  EXPECT_EQ(arm.at("required"), nlohmann::json(required));
  EXPECT_EQ(comparison.at("required"), nlohmann::json(ExperimentComparisonFields().Names()));
  ASSERT_EQ(summary["arms"].size(), 4u);
  ASSERT_EQ(summary["comparisons"].size(), 6u);
  for (const char* level : {"training", "test"}) {
    const nlohmann::json& at = std::string(level) == "test" ? summary["test"] : summary;
    for (const nlohmann::json& a : at["arms"]) {
      EXPECT_EQ(base::testing::SchemaMismatches(arm, a), std::vector<std::string>{}) << level;
      EXPECT_EQ(a.contains("curve"), std::string(level) == "training");
      std::vector<std::string> keys = base::testing::Keys(arm.at("properties"));
      if (!a.contains("curve")) std::erase(keys, "curve");
      EXPECT_EQ(base::testing::Keys(a), keys) << level;
    }
    for (const nlohmann::json& c : at["comparisons"]) {
      EXPECT_EQ(base::testing::SchemaMismatches(comparison, c), std::vector<std::string>{}) << level;
      EXPECT_EQ(base::testing::Keys(c), base::testing::Keys(comparison.at("properties"))) << level;
    }
  }
  // The plan has a failed and a running run, a deterministic arm and untested runs: nulls, reasons and
  // numbers are all there.
  EXPECT_EQ(summary["completed_runs"], 10);
  EXPECT_EQ(summary["test"]["tested_runs"], 8);
  EXPECT_EQ(summary["arms"][1]["n_eff"], 1);
  // The checker sees a mismatch (so that its silence above means something): a curve in null, a key more.
  nlohmann::json bad = summary;
  bad["arms"][0]["curve"] = nullptr;
  bad["test"]["comparisons"][0]["extra"] = 1;
  EXPECT_EQ(base::testing::SchemaMismatches(schema, bad).size(), 2u);
}

TEST(ExperimentTest, AJobRowIsItsDeclarationsWriteAndConformsToItsSchema) {
  ExperimentRun run = MakeRun(1, 2, "running", 3.5, {{4, 3.5}});
  run.arm = "b";
  const nlohmann::json schema = ExperimentRunFields().RecordSchema();
  for (int pass = 0; pass < 2; ++pass) {
    SCOPED_TRACE(pass);
    const nlohmann::json row = ExperimentRunFields().Write(run);
    EXPECT_EQ(base::testing::Keys(row), base::testing::Keys(schema.at("properties")));
    EXPECT_EQ(schema.at("required").size(), row.size());
    EXPECT_EQ(base::testing::SchemaMismatches(schema, row), std::vector<std::string>{});
    // The same object as the resource's hand-written rows before the declaration (the reference).
    const auto or_null = [](const std::optional<double>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json();
    };
    EXPECT_EQ(row.dump(), (nlohmann::json{{"job_id", run.job_id},
                                          {"arm", run.arm},
                                          {"arm_index", run.arm_index},
                                          {"run", run.run},
                                          {"seed", run.seed},
                                          {"state", run.state},
                                          {"generation", run.generation},
                                          {"evaluations", run.evaluations},
                                          {"best_fitness_m", or_null(run.best_fitness_m)},
                                          {"test_mean_m", or_null(run.test_mean_m)},
                                          {"test_froude_number", or_null(run.test_froude_number)}})
                              .dump());
    run.state = "completed";
    run.test_mean_m = 2.5;
    run.test_froude_number = 0.125;
    run.best_fitness_m.reset();
  }
}

}  // namespace
}  // namespace jobs
