#include "optim/config.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "optim/optimizer.h"
#include "optim/registry.h"

namespace optim {
namespace {

using nlohmann::json;

// The field named by the error of parsing `j`, or "" when it parses.
std::string ErrorField(const json& j, const std::string& prefix = "algorithm") {
  auto config = AlgorithmFromJson(j, prefix);
  return config.ok() ? "" : config.error().field;
}

TEST(AlgorithmConfigTest, DefaultsAreThoseOfDesignSection8) {
  // DESIGN.md §8 fixes these defaults; the echo must show every one of them.
  const json ccea = ToJson(AlgorithmFromJson({{"name", "ccea"}}).value());
  EXPECT_EQ(ccea, json({{"name", "ccea"},
                        {"reeval", 10},
                        {"agents", 24},
                        {"genes_per_agent", 4},
                        {"population", 10},
                        {"survivors", 5},
                        {"samples", 50},
                        {"mutation_scale", 0.1},
                        {"mutation_rate", 1.0},
                        {"fitness", "historical"}}));
  const json centralized = ToJson(AlgorithmFromJson({{"name", "centralized"}}).value());
  EXPECT_EQ(centralized, json({{"name", "centralized"},
                               {"reeval", 10},
                               {"population", 10},
                               {"survivors", 5},
                               {"mutation_scale", 0.1},
                               {"mutation_rate", 1.0},
                               {"crossover", false},
                               {"reevaluate_survivors", true}}));
  const json nlopt = ToJson(AlgorithmFromJson({{"name", "nlopt"}}).value());
  EXPECT_EQ(nlopt["nlopt_algorithm"], "GN_CRS2_LM");
  EXPECT_EQ(nlopt["samples"], 50);
  const json wave_grid = ToJson(AlgorithmFromJson({{"name", "wave_grid"}}).value());
  EXPECT_EQ(wave_grid["grid"], json({16, 8}));
}

TEST(AlgorithmConfigTest, EchoRoundTripsForEveryAlgorithm) {
  for (const auto& name : AlgorithmNames()) {
    const json echo = ToJson(AlgorithmFromJson({{"name", name}}).value());
    auto again = AlgorithmFromJson(echo);
    ASSERT_TRUE(again.ok()) << name << ": " << again.error().field << " " << again.error().message;
    EXPECT_EQ(ToJson(again.value()), echo) << name;
  }
  const json custom = {{"name", "ccea"}, {"fitness", "historical"}, {"samples", 1000}, {"reeval", 3},
                       {"agents", 2},    {"genes_per_agent", 3},    {"population", 7}, {"survivors", 3}};
  const json echo = ToJson(AlgorithmFromJson(custom).value());
  for (const auto& [key, value] : custom.items()) EXPECT_EQ(echo[key], value) << key;
}

TEST(AlgorithmConfigTest, UnknownAlgorithmNamesTheNameField) {
  EXPECT_EQ(ErrorField({{"name", "simulated_annealing"}}), "algorithm.name");
  EXPECT_EQ(ErrorField(json::object()), "algorithm.name");
  EXPECT_EQ(ErrorField({{"name", 3}}), "algorithm.name");
}

TEST(AlgorithmConfigTest, UnknownKeyIsNamed) {
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"sample", 50}}), "algorithm.sample");
  // A key of another algorithm is unknown too.
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"crossover", true}}), "algorithm.crossover");
  EXPECT_EQ(ErrorField({{"name", "random"}, {"population", 10}}), "algorithm.population");
}

TEST(AlgorithmConfigTest, WrongTypeIsNamed) {
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"samples", "50"}}), "algorithm.samples");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"samples", 50.5}}), "algorithm.samples");
  EXPECT_EQ(ErrorField({{"name", "centralized"}, {"crossover", 1}}), "algorithm.crossover");
  EXPECT_EQ(ErrorField({{"name", "centralized"}, {"mutation_scale", "big"}}), "algorithm.mutation_scale");
  EXPECT_EQ(ErrorField({{"name", "wave_grid"}, {"grid", {16, "8"}}}), "algorithm.grid[1]");
  EXPECT_EQ(ErrorField({{"name", "nlopt"}, {"nlopt_algorithm", 7}}), "algorithm.nlopt_algorithm");
  EXPECT_EQ(ErrorField(json::array()), "algorithm");
}

TEST(AlgorithmConfigTest, OutOfRangeIsNamed) {
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"samples", 0}}), "algorithm.samples");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"samples", kMaxSamples + 1}}), "algorithm.samples");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"samples", kMaxSamples}}), "");
  EXPECT_EQ(ErrorField({{"name", "centralized"}, {"population", kMaxPopulation + 1}}),
            "algorithm.population");
  EXPECT_EQ(ErrorField({{"name", "centralized"}, {"population", 1}}), "algorithm.population");
  // k <= n / 2: the best k and worst k must not overlap.
  EXPECT_EQ(ErrorField({{"name", "centralized"}, {"survivors", 6}}), "algorithm.survivors");
  EXPECT_EQ(ErrorField({{"name", "centralized"}, {"survivors", 5}}), "");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"population", 4}, {"survivors", 3}}), "algorithm.survivors");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"mutation_rate", 1.5}}), "algorithm.mutation_rate");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"mutation_scale", -0.1}}), "algorithm.mutation_scale");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"fitness", "greedy"}}), "algorithm.fitness");
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"agents", 1000}, {"genes_per_agent", 11}}),
            "algorithm.genes_per_agent");
  // repeats moved to the objective block: the algorithm block says where.
  EXPECT_EQ(ErrorField({{"name", "random"}, {"repeats", 2}}), "algorithm.repeats");
  EXPECT_NE(AlgorithmFromJson({{"name", "random"}, {"repeats", 2}}).error().message.find("objective"),
            std::string::npos);
  EXPECT_EQ(ErrorField({{"name", "random"}, {"reeval", kMaxReeval + 1}}), "algorithm.reeval");
  EXPECT_EQ(ErrorField({{"name", "wave_grid"}, {"grid", {16, 0}}}), "algorithm.grid[1]");
  EXPECT_EQ(ErrorField({{"name", "wave_grid"}, {"grid", json::array()}}), "algorithm.grid");
  EXPECT_EQ(ErrorField({{"name", "wave_grid"}, {"grid", {1000, 1000}}}), "algorithm.grid");
  EXPECT_EQ(ErrorField({{"name", "nlopt"}, {"nlopt_algorithm", "LD_MMA"}}), "algorithm.nlopt_algorithm");
  EXPECT_EQ(ErrorField({{"name", "nlopt"}, {"xtol_rel", 2.0}}), "algorithm.xtol_rel");
  EXPECT_EQ(ErrorField({{"name", "cmaes"}, {"sigma0", 0.0}}), "algorithm.sigma0");
  EXPECT_EQ(ErrorField({{"name", "cmaes"}, {"population", 1}}), "algorithm.population");
  EXPECT_EQ(ErrorField({{"name", "cmaes"}, {"population", 0}}), "");
  // Huge unsigned integers are out of range, not wrapped.
  EXPECT_EQ(ErrorField({{"name", "random"}, {"samples", 18446744073709551615ULL}}), "algorithm.samples");
}

// Every problem ReadAlgorithm finds in `j`, as "field: message" lines.
std::vector<std::string> Problems(const json& j) {
  base::FieldErrors errors;
  ReadAlgorithm(j, "algorithm", errors);
  std::vector<std::string> out;
  for (const base::FieldError& e : errors.list()) out.push_back(e.field + ": " + e.message);
  return out;
}

TEST(AlgorithmConfigTest, CrossFieldBoundsAreJudgedOnTheValuesGiven) {
  using Lines = std::vector<std::string>;
  // Issue 18 finding 10: survivors 5000 of a population of 10000 is fine; only the rate is wrong (it was
  // also reported "survivors: must be at most population / 2 = 5", judged on the default population).
  for (const char* name : {"centralized", "ccea"}) {
    EXPECT_EQ(Problems({{"name", name}, {"population", 10000}, {"survivors", 5000}, {"mutation_rate", 2}}),
              Lines{"algorithm.mutation_rate: must be in [0, 1], got 2"})
        << name;
    // A bound whose fields were both read is judged, whatever else was refused...
    EXPECT_EQ(Problems({{"name", name}, {"population", 10}, {"survivors", 8}, {"mutation_rate", 2}}),
              (Lines{"algorithm.mutation_rate: must be in [0, 1], got 2",
                     "algorithm.survivors: must be at most population / 2 = 5, got 8"}))
        << name;
    // ... and skipped when one of them was refused: never judged on a default in its place.
    EXPECT_EQ(Problems({{"name", name}, {"population", 1}, {"survivors", 3}}),
              Lines{"algorithm.population: must be in [2, 10000], got 1"})
        << name;
  }
  EXPECT_EQ(Problems({{"name", "ccea"}, {"agents", 1000}, {"genes_per_agent", 11}, {"samples", 0}}),
            (Lines{"algorithm.samples: must be in [1, 100000], got 0",
                   "algorithm.genes_per_agent: agents * genes_per_agent must be at most 10000"}));
  EXPECT_EQ(Problems({{"name", "ccea"}, {"agents", 0}, {"genes_per_agent", 11}}),
            Lines{"algorithm.agents: must be in [1, 1000], got 0"});
}

TEST(AlgorithmConfigTest, ErrorFieldsUseThePrefix) {
  EXPECT_EQ(ErrorField({{"name", "ccea"}, {"samples", 0}}, "spec.algorithm"), "spec.algorithm.samples");
}

TEST(AlgorithmConfigTest, MakeOptimizerChecksTheDimension) {
  auto ccea = AlgorithmFromJson({{"name", "ccea"}}).value();
  EXPECT_TRUE(MakeOptimizer(ccea, 96, 1).ok());
  auto wrong = MakeOptimizer(ccea, 95, 1);
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.error().field, "algorithm.agents");
  auto wave_grid = AlgorithmFromJson({{"name", "wave_grid"}}).value();
  ASSERT_FALSE(MakeOptimizer(wave_grid, 96, 1).ok());
  EXPECT_EQ(MakeOptimizer(wave_grid, 96, 1).error().field, "algorithm.grid");
  auto handcoded = AlgorithmFromJson({{"name", "handcoded"}}).value();
  EXPECT_EQ(MakeOptimizer(handcoded, 96, 1).error().field, "algorithm.name");
  auto random = AlgorithmFromJson({{"name", "random"}}).value();
  EXPECT_EQ(MakeOptimizer(random, 0, 1).error().field, "dimension");
  EXPECT_EQ(MakeOptimizer(random, kMaxDimension + 1, 1).error().field, "dimension");
  auto cmaes = AlgorithmFromJson({{"name", "cmaes"}}).value();
  EXPECT_EQ(MakeOptimizer(cmaes, kMaxMatrixDimension + 1, 1).error().field, "dimension");
  auto nlopt = AlgorithmFromJson({{"name", "nlopt"}}).value();
  EXPECT_EQ(MakeOptimizer(nlopt, kMaxMatrixDimension + 1, 1).error().field, "dimension");
  auto big_batch = AlgorithmFromJson({{"name", "random"}, {"samples", kMaxSamples}}).value();
  EXPECT_EQ(MakeOptimizer(big_batch, kMaxDimension, 1).error().field, "algorithm.samples");
}

TEST(BudgetTest, ParsesDefaultsAndRejectsBadValues) {
  EXPECT_EQ(ToJson(BudgetFromJson(json::object()).value()), json({{"generations", 100}}));
  EXPECT_EQ(ToJson(BudgetFromJson(nullptr).value()), json({{"generations", 100}}));
  const json both = {{"generations", 5}, {"evaluations", 200}};
  EXPECT_EQ(ToJson(BudgetFromJson(both).value()), both);
  EXPECT_EQ(ToJson(BudgetFromJson({{"evaluations", 7}}).value()), json({{"evaluations", 7}}));
  EXPECT_EQ(BudgetFromJson({{"generation", 5}}).error().field, "budget.generation");
  EXPECT_EQ(BudgetFromJson({{"generations", 0}}).error().field, "budget.generations");
  EXPECT_EQ(BudgetFromJson({{"generations", -3}}).error().field, "budget.generations");
  EXPECT_EQ(BudgetFromJson({{"evaluations", "many"}}).error().field, "budget.evaluations");
  EXPECT_EQ(BudgetFromJson({{"evaluations", kMaxEvaluations + 1}}).error().field, "budget.evaluations");
  EXPECT_EQ(BudgetFromJson(json::array()).error().field, "budget");
  EXPECT_EQ(BudgetFromJson({{"generations", 0}}, "job.budget").error().field, "job.budget.generations");
}

// The problems CheckBudgetReachable finds in `budget` for `algorithm`.
std::vector<std::string> Unreachable(const json& algorithm, const json& budget, int repeats = 1) {
  base::FieldErrors errors;
  CheckBudgetReachable(AlgorithmFromJson(algorithm).value(), repeats, BudgetFromJson(budget).value(),
                       "budget", errors);
  std::vector<std::string> out;
  for (const base::FieldError& e : errors.list()) out.push_back(e.field + ": " + e.message);
  return out;
}

TEST(BudgetTest, AGridBudgetMayNotExceedTheGrid) {
  using Lines = std::vector<std::string>;
  // Issue 18 finding 10: grid [1, 1] and 3 generations ran 1 generation and stopped.
  const json one = {{"name", "wave_grid"}, {"grid", {1, 1}}};
  EXPECT_EQ(Unreachable(one, {{"generations", 3}}),
            Lines{"budget.generations: must be at most 1: the grid [1, 1] has 1 point, all asked in 1 "
                  "generation, got 3"});
  EXPECT_EQ(Unreachable(one, {{"generations", 1}}), Lines{});
  // 8 points, 4 a generation: 2 generations, 8 evaluations (16 with 2 repeats).
  const json grid = {{"name", "wave_grid"}, {"grid", {4, 2}}, {"samples", 4}};
  EXPECT_EQ(Unreachable(grid, {{"generations", 2}}), Lines{});
  EXPECT_EQ(Unreachable(grid, {{"generations", 3}}).size(), 1u);
  EXPECT_EQ(Unreachable(grid, {{"evaluations", 8}}), Lines{});
  EXPECT_EQ(Unreachable(grid, {{"evaluations", 9}}),
            Lines{"budget.evaluations: must be at most 8: the grid [4, 2] has 8 points, got 9"});
  // 17 evaluations fit 8 candidates of 2 repeats: spent when the grid is; 18 fit a ninth.
  EXPECT_EQ(Unreachable(grid, {{"evaluations", 17}}, 2), Lines{});
  EXPECT_EQ(
      Unreachable(grid, {{"evaluations", 18}}, 2),
      Lines{"budget.evaluations: must be at most 16: the grid [4, 2] has 8 points, each evaluated 2 times "
            "(objective.repeats), got 18"});
  // Whichever limit comes first binds: a generations limit past the grid is fine when evaluations end first.
  EXPECT_EQ(Unreachable(grid, {{"generations", 100}, {"evaluations", 8}}), Lines{});
  EXPECT_EQ(Unreachable(grid, {{"generations", 100}, {"evaluations", 100}}).size(), 2u);
  // The others do not end by themselves before they run.
  for (const char* name : {"random", "centralized", "ccea", "nlopt", "cmaes"}) {
    EXPECT_EQ(Unreachable({{"name", name}}, {{"generations", kMaxGenerations}}), Lines{}) << name;
  }
}

TEST(BudgetTest, AnEmptyBudgetIsAtMostTheGrid) {
  // 100 generations, or the grid's when fewer: 16 x 8 points, 16 a generation, take 8.
  EXPECT_EQ(ToJson(DefaultBudgetFor(AlgorithmFromJson({{"name", "wave_grid"}}).value())),
            json({{"generations", 8}}));
  EXPECT_EQ(ToJson(DefaultBudgetFor(AlgorithmFromJson({{"name", "wave_grid"}, {"grid", {100, 50}}}).value())),
            json({{"generations", 100}}));
  EXPECT_EQ(ToJson(DefaultBudgetFor(AlgorithmFromJson({{"name", "random"}}).value())),
            json({{"generations", 100}}));
}

TEST(BudgetTest, SpentIsTheBudgetPartOfDone) {
  const Budget both{10, 50};
  EXPECT_FALSE(BudgetSpent(both, 9, 0, 1));
  EXPECT_TRUE(BudgetSpent(both, 10, 0, 1));
  EXPECT_FALSE(BudgetSpent(both, 0, 49, 1));
  EXPECT_TRUE(BudgetSpent(both, 0, 50, 1));
  // 2 evaluations left do not fit a candidate of 3.
  EXPECT_TRUE(BudgetSpent(both, 0, 48, 3));
  EXPECT_FALSE(BudgetSpent(both, 0, 47, 3));
  EXPECT_EQ(CandidatesLeft(both, 44, 3), 2);
  EXPECT_EQ(CandidatesLeft(Budget{10, std::nullopt}, 44, 3), std::numeric_limits<int64_t>::max());
}

}  // namespace
}  // namespace optim
