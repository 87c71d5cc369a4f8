#include "optim/config.h"

#include <gtest/gtest.h>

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
                        {"repeats", 1},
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
                               {"repeats", 1},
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
  const json handcoded = ToJson(AlgorithmFromJson({{"name", "handcoded"}}).value());
  EXPECT_EQ(handcoded["grid"], json({16, 8}));
}

TEST(AlgorithmConfigTest, EchoRoundTripsForEveryAlgorithm) {
  for (const auto& name : AlgorithmNames()) {
    const json echo = ToJson(AlgorithmFromJson({{"name", name}}).value());
    auto again = AlgorithmFromJson(echo);
    ASSERT_TRUE(again.ok()) << name << ": " << again.error().field << " " << again.error().message;
    EXPECT_EQ(ToJson(again.value()), echo) << name;
  }
  const json custom = {{"name", "ccea"}, {"fitness", "historical"}, {"samples", 1000}, {"repeats", 3},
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
  EXPECT_EQ(ErrorField({{"name", "handcoded"}, {"grid", {16, "8"}}}), "algorithm.grid[1]");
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
  EXPECT_EQ(ErrorField({{"name", "random"}, {"repeats", 0}}), "algorithm.repeats");
  EXPECT_EQ(ErrorField({{"name", "random"}, {"reeval", kMaxReeval + 1}}), "algorithm.reeval");
  EXPECT_EQ(ErrorField({{"name", "handcoded"}, {"grid", {16, 0}}}), "algorithm.grid[1]");
  EXPECT_EQ(ErrorField({{"name", "handcoded"}, {"grid", json::array()}}), "algorithm.grid");
  EXPECT_EQ(ErrorField({{"name", "handcoded"}, {"grid", {1000, 1000}}}), "algorithm.grid");
  EXPECT_EQ(ErrorField({{"name", "nlopt"}, {"nlopt_algorithm", "LD_MMA"}}), "algorithm.nlopt_algorithm");
  EXPECT_EQ(ErrorField({{"name", "nlopt"}, {"xtol_rel", 2.0}}), "algorithm.xtol_rel");
  EXPECT_EQ(ErrorField({{"name", "cmaes"}, {"sigma0", 0.0}}), "algorithm.sigma0");
  EXPECT_EQ(ErrorField({{"name", "cmaes"}, {"population", 1}}), "algorithm.population");
  EXPECT_EQ(ErrorField({{"name", "cmaes"}, {"population", 0}}), "");
  // Huge unsigned integers are out of range, not wrapped.
  EXPECT_EQ(ErrorField({{"name", "random"}, {"samples", 18446744073709551615ULL}}), "algorithm.samples");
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
  auto handcoded = AlgorithmFromJson({{"name", "handcoded"}}).value();
  ASSERT_FALSE(MakeOptimizer(handcoded, 96, 1).ok());
  EXPECT_EQ(MakeOptimizer(handcoded, 96, 1).error().field, "algorithm.grid");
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

}  // namespace
}  // namespace optim
