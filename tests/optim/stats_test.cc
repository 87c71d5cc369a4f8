#include "optim/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace optim {
namespace {

// Sums of a few small numbers: exact to a few ulps.
constexpr double kTol = 1e-12;

TEST(StatsTest, SummaryOfASmallSampleByHand) {
  // {2, 4, 4, 4, 5, 5, 7, 9}: sum 40, mean 5; squared deviations 9+1+1+1+0+0+4+16 = 32, so
  // sd = sqrt(32 / 7); quartiles (type 7) at positions 7 p: 1.75 -> 4, 3.5 -> 4.5, 5.25 -> 5 + 0.25 * 2.
  const std::vector<double> values = {5, 2, 9, 4, 4, 7, 4, 5};
  const SampleSummary s = Summarize(values);
  EXPECT_EQ(s.n, 8u);
  EXPECT_NEAR(s.mean, 5.0, kTol);
  EXPECT_NEAR(s.sd, std::sqrt(32.0 / 7.0), kTol);
  EXPECT_NEAR(s.se, std::sqrt(32.0 / 7.0) / std::sqrt(8.0), kTol);
  EXPECT_EQ(s.min, 2.0);
  EXPECT_EQ(s.max, 9.0);
  EXPECT_NEAR(s.q1, 4.0, kTol);
  EXPECT_NEAR(s.median, 4.5, kTol);
  EXPECT_NEAR(s.q3, 5.5, kTol);
  // The interval is symmetric about the mean, with half-width t(0.975, 7) se.
  const double half = StudentTQuantile(0.975, 7) * s.se;
  EXPECT_NEAR(s.ci95_high - s.mean, half, kTol);
  EXPECT_NEAR(s.mean - s.ci95_low, half, kTol);
}

TEST(StatsTest, StudentTQuantileMatchesClosedForms) {
  // df = 1 is the Cauchy distribution: t_p = tan(pi (p - 1/2)).
  EXPECT_NEAR(StudentTQuantile(0.975, 1), std::tan(std::numbers::pi * 0.475), 1e-9);
  // df = 2: t_p = (2p - 1) / sqrt(2 p (1 - p)).
  EXPECT_NEAR(StudentTQuantile(0.975, 2), 0.95 / std::sqrt(2 * 0.975 * 0.025), 1e-12);
  // Symmetry, and the normal limit (z_0.975 = 1.959963984540054) for large df.
  EXPECT_NEAR(StudentTQuantile(0.025, 7), -StudentTQuantile(0.975, 7), 1e-12);
  EXPECT_NEAR(StudentTQuantile(0.975, 1e9), 1.959963984540054, 1e-6);
}

TEST(StatsTest, DegenerateSamples) {
  const SampleSummary empty = Summarize({});
  EXPECT_EQ(empty.n, 0u);
  EXPECT_TRUE(std::isnan(empty.mean));
  EXPECT_TRUE(std::isnan(empty.median));
  const std::vector<double> one = {3.5};
  const SampleSummary single = Summarize(one);
  EXPECT_EQ(single.mean, 3.5);
  EXPECT_EQ(single.median, 3.5);
  EXPECT_EQ(single.q1, 3.5);
  EXPECT_TRUE(std::isnan(single.sd));
  EXPECT_TRUE(std::isnan(single.ci95_low));
  const std::vector<double> constant = {2.0, 2.0, 2.0};
  EXPECT_EQ(Summarize(constant).sd, 0.0);
  EXPECT_EQ(Summarize(constant).ci95_low, 2.0);
}

TEST(StatsTest, QuantileInterpolatesBetweenOrderStatistics) {
  const std::vector<double> values = {10, 0, 30, 20};  // sorted 0 10 20 30; position 3 p
  EXPECT_EQ(Quantile(values, 0.0), 0.0);
  EXPECT_EQ(Quantile(values, 1.0), 30.0);
  EXPECT_NEAR(Quantile(values, 0.5), 15.0, kTol);
  EXPECT_NEAR(Quantile(values, 0.9), 27.0, kTol);
}

}  // namespace
}  // namespace optim
