#include <gtest/gtest.h>

#include <set>

#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

TEST(WaveGridTest, AsksEveryGridPointOnceAtCellMidpoints) {
  auto optimizer = testing::Make({{"name", "wave_grid"}}, 2, 1);
  std::set<std::vector<double>> asked;
  while (!optimizer->exhausted()) {
    const auto batch = optimizer->Ask();
    ASSERT_FALSE(batch.empty());
    for (const auto& point : batch) EXPECT_TRUE(asked.insert(point).second);
    optimizer->Tell(std::vector<double>(batch.size(), 0.0));
  }
  // 16 omega values x 8 directions, in 128 / 16 = 8 generations, at ((i + 0.5) / 16, (j + 0.5) / 8).
  EXPECT_EQ(asked.size(), 128u);
  EXPECT_EQ(optimizer->generation(), 8);
  for (int i = 0; i < 16; ++i) {
    for (int j = 0; j < 8; ++j)
      EXPECT_EQ(asked.count(std::vector<double>{(i + 0.5) / 16, (j + 0.5) / 8}), 1u);
  }
  EXPECT_TRUE(optimizer->Ask().empty());
  EXPECT_TRUE(optimizer->Done(Budget{1000, std::nullopt}));
}

TEST(WaveGridTest, FindsTheBestGridPoint) {
  // Reference: brute force over the same grid (5 x 7 points, batches of 4, so the last one is short).
  ThreadPool pool(2);
  auto optimizer = testing::Make({{"name", "wave_grid"}, {"grid", {5, 7}}, {"samples", 4}}, 2, 1);
  auto outcome =
      RunGenerations(*optimizer, pool, testing::ShiftedSphere, 1, Budget{100, std::nullopt}, nullptr);
  ASSERT_TRUE(outcome.ok());
  EXPECT_EQ(outcome->reason, StopReason::kExhausted);
  EXPECT_EQ(outcome->generations_run, 9);  // ceil(35 / 4)
  EXPECT_EQ(optimizer->evaluations(), 35);
  double best = -HUGE_VAL;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 7; ++j) {
      const std::vector<double> point = {(i + 0.5) / 5, (j + 0.5) / 7};
      best = std::max(best, testing::ShiftedSphere(point, 0));
    }
  }
  EXPECT_EQ(optimizer->best().score, best);
  // The best point is within half a cell of the optimum on each axis: error <= (1/10)^2 + (1/14)^2.
  EXPECT_LE(-best, 0.01 + 1.0 / 196.0);
}

TEST(WaveGridTest, ThreeAxisGridsWork) {
  auto optimizer = testing::Make({{"name", "wave_grid"}, {"grid", {2, 3, 4}}, {"samples", 100}}, 3, 1);
  const auto batch = optimizer->Ask();
  ASSERT_EQ(batch.size(), 24u);
  // Row-major: the last axis varies fastest.
  EXPECT_EQ(batch[0], (std::vector<double>{0.25, 1.0 / 6.0, 0.125}));
  EXPECT_EQ(batch[1], (std::vector<double>{0.25, 1.0 / 6.0, 0.375}));
  EXPECT_EQ(batch[4], (std::vector<double>{0.25, 0.5, 0.125}));
}

}  // namespace
}  // namespace optim
