#include "optim/driver.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;

TEST(ComputeStatsTest, GivesBestMeanMedianWorst) {
  // Odd count: median is the middle value; even: the mean of the middle two. Exact dyadic values.
  const std::vector<double> odd = {3.0, -1.0, 2.0, 8.0, 0.5};
  const GenerationStats s = ComputeStats(4, 50, odd, 9.0);
  EXPECT_EQ(s.generation, 4);
  EXPECT_EQ(s.evaluations, 50);
  EXPECT_EQ(s.best_m, 8.0);
  EXPECT_EQ(s.worst_m, -1.0);
  EXPECT_EQ(s.mean_m, 12.5 / 5.0);
  EXPECT_EQ(s.median_m, 2.0);
  EXPECT_EQ(s.best_so_far_m, 9.0);
  const std::vector<double> even = {4.0, 1.0, 2.0, 8.0};
  EXPECT_EQ(ComputeStats(0, 4, even, 8.0).median_m, 3.0);
  EXPECT_EQ(ComputeStats(0, 4, even, 8.0).mean_m, 3.75);
}

TEST(ComputeStatsTest, JsonHasTheHistoryRowKeysAndNullForNonFinite) {
  const std::vector<double> scores = {NAN, 1.0};
  const json row = ComputeStats(0, 2, scores, 1.0);
  for (const char* key :
       {"generation", "evaluations", "best_m", "best_so_far_m", "mean_m", "median_m", "worst_m", "wall_s"}) {
    EXPECT_TRUE(row.contains(key)) << key;
  }
  EXPECT_EQ(row.size(), 8u);
  EXPECT_EQ(row["best_m"], 1.0);
  EXPECT_TRUE(row["worst_m"].is_null());  // NaN counts as -inf, shown as null
}

TEST(RunGenerationsTest, RowsMatchTheScoresAndBestSoFarIsMonotone) {
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "centralized"}}, 10, 1);
  std::vector<GenerationStats> rows;
  auto outcome = RunGenerations(*optimizer, pool, testing::ShiftedSphere, 1, Budget{20, std::nullopt},
                                [&](const GenerationStats& s) {
                                  rows.push_back(s);
                                  return true;
                                });
  ASSERT_TRUE(outcome.ok());
  EXPECT_EQ(outcome->reason, StopReason::kBudget);
  EXPECT_EQ(outcome->generations_run, 20);
  ASSERT_EQ(rows.size(), 20u);
  for (size_t g = 0; g < rows.size(); ++g) {
    EXPECT_EQ(rows[g].generation, static_cast<int64_t>(g));
    EXPECT_EQ(rows[g].evaluations, static_cast<int64_t>(10 * (g + 1)));
    EXPECT_LE(rows[g].worst_m, rows[g].median_m);
    EXPECT_LE(rows[g].median_m, rows[g].best_m);
    EXPECT_LE(rows[g].best_m, rows[g].best_so_far_m);
    EXPECT_GE(rows[g].wall_s, 0.0);
    if (g > 0) {
      EXPECT_GE(rows[g].best_so_far_m, rows[g - 1].best_so_far_m);
    }
  }
  EXPECT_EQ(rows.back().best_so_far_m, optimizer->best().score);
}

TEST(RunGenerationsTest, CallbackCanStopAndTheRunResumesWhereItStopped) {
  // Stopping in the callback after generation 3 and calling again equals one uninterrupted call.
  ThreadPool pool(2);
  auto whole = testing::Make({{"name", "ccea"}}, 96, 2);
  const auto reference = testing::RunToBudget(*whole, pool, testing::NoisySphere, 2, Budget{6, std::nullopt});

  auto split = testing::Make({{"name", "ccea"}}, 96, 2);
  std::vector<json> rows;
  auto record = [&](const GenerationStats& s) {
    GenerationStats copy = s;
    copy.wall_s = 0.0;
    rows.push_back(copy);
    return s.generation != 3;
  };
  auto first = RunGenerations(*split, pool, testing::NoisySphere, 2, Budget{6, std::nullopt}, record);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->reason, StopReason::kCallback);
  EXPECT_EQ(first->generations_run, 4);
  auto second = RunGenerations(*split, pool, testing::NoisySphere, 2, Budget{6, std::nullopt}, record);
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->generations_run, 2);
  EXPECT_EQ(rows, reference);
  EXPECT_EQ(split->Save(), whole->Save());
}

TEST(RunGenerationsTest, EvaluationBudgetFinishesTheCurrentGeneration) {
  // 120 evaluations with 50 per generation: generation 2 starts at 100 < 120 and completes (150).
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "ccea"}}, 96, 3);
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 3, Budget{std::nullopt, 120});
  EXPECT_EQ(optimizer->evaluations(), 150);
  // Whichever comes first: 2 generations are reached before 1000 evaluations.
  auto both = testing::Make({{"name", "ccea"}}, 96, 3);
  testing::RunToBudget(*both, pool, testing::ShiftedSphere, 3, Budget{2, 1000});
  EXPECT_EQ(both->generation(), 2);
}

TEST(RunGenerationsTest, StopTokenCancels) {
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}}, 4, 1);
  std::stop_source stop;
  int generations = 0;
  auto outcome = RunGenerations(
      *optimizer, pool, testing::ShiftedSphere, 1, Budget{100, std::nullopt},
      [&](const GenerationStats&) {
        if (++generations == 2) stop.request_stop();
        return true;
      },
      stop.get_token());
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, "cancelled");
  // The optimizer keeps the state of its last Tell: the checkpoint of generation 2 is valid.
  EXPECT_EQ(optimizer->generation(), 2);
}

TEST(RunGenerationsTest, ObjectiveFailureIsReturned) {
  ThreadPool pool(1);
  auto optimizer = testing::Make({{"name", "random"}}, 4, 1);
  auto failing = [](std::span<const double>, uint64_t) -> double { throw std::runtime_error("sim crashed"); };
  auto outcome = RunGenerations(*optimizer, pool, failing, 1, Budget{5, std::nullopt}, nullptr);
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error().code, "objective_failed");
  EXPECT_EQ(optimizer->generation(), 0);
}

TEST(RunGenerationsTest, RepeatsAverageSeededEvaluations) {
  // With repeats 3 the scores told are means of three evaluations at indices 3j..3j+2 (reference:
  // EvaluateBatch, itself checked against a hand computation in evaluator_test).
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "random"}, {"samples", 5}, {"repeats", 3}}, 4, 8);
  const auto batch = optimizer->Ask();
  const auto expected = EvaluateBatch(pool, testing::NoisySphere, batch, 8, 0, 3).value();
  const auto rows = testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 8, Budget{1, std::nullopt});
  EXPECT_EQ(rows[0]["best_m"], *std::max_element(expected.begin(), expected.end()));
}

}  // namespace
}  // namespace optim
