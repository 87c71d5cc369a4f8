#include "optim/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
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

TEST(StatsTest, WelchByHand) {
  // a = {1, 2, 3, 4}: mean 2.5, variance 5/3; b = {2, 4, 6, 8, 10}: mean 6, variance 10. v_a = 5/12,
  // v_b = 2, so t = -3.5 / sqrt(29/12) and df = (29/12)^2 / ((5/12)^2 / 3 + 2^2 / 4) = 2523/457.
  const std::vector<double> a = {1, 2, 3, 4};
  const std::vector<double> b = {2, 4, 6, 8, 10};
  const WelchTest w = Welch(a, b);
  EXPECT_NEAR(w.t, -3.5 / std::sqrt(29.0 / 12.0), kTol);
  EXPECT_NEAR(w.df, 2523.0 / 457.0, kTol);
  // Pooled variance (3 * 5/3 + 4 * 10) / 7 = 45/7.
  EXPECT_NEAR(w.cohens_d, -3.5 / std::sqrt(45.0 / 7.0), kTol);
  // The p-value is the two-sided tail of Student's t at |t|: between the 5 % and 10 % critical values.
  EXPECT_GT(w.p_value, 0.05);
  EXPECT_LT(w.p_value, 0.1);
  EXPECT_NEAR(StudentTQuantile(1.0 - w.p_value / 2.0, w.df), std::fabs(w.t), 1e-9);
  // Swapping the samples flips t and d, and keeps df and p.
  const WelchTest swapped = Welch(b, a);
  EXPECT_NEAR(swapped.t, -w.t, kTol);
  EXPECT_NEAR(swapped.df, w.df, kTol);
  EXPECT_NEAR(swapped.p_value, w.p_value, kTol);
}

TEST(StatsTest, WelchDegenerate) {
  const std::vector<double> one = {1.0};
  const std::vector<double> two = {1.0, 2.0};
  EXPECT_TRUE(std::isnan(Welch(one, two).t));
  EXPECT_TRUE(std::isnan(Welch(one, two).p_value));
  const std::vector<double> flat = {3.0, 3.0, 3.0};
  EXPECT_TRUE(std::isnan(Welch(flat, flat).t));
  EXPECT_TRUE(std::isnan(Welch(flat, flat).cohens_d));
}

TEST(StatsTest, MannWhitneyUWithTiesByHand) {
  // Pooled sorted: 1a 2a 2b 3a 4a 4b 6b 8b 10b; midranks 1, 2.5, 2.5, 4, 5.5, 5.5, 7, 8, 9: R_a = 13,
  // U_a = 13 - 4 * 5 / 2 = 3 (pairs a > b: 0 + 0.5 + 1 + 1.5). Ties: the normal approximation.
  const std::vector<double> a = {4, 2, 3, 1};
  const std::vector<double> b = {10, 2, 8, 4, 6};
  const MannWhitneyTest m = MannWhitney(a, b);
  EXPECT_NEAR(m.u, 3.0, kTol);
  EXPECT_FALSE(m.exact);
  EXPECT_NEAR(m.a12, 3.0 / 20.0, kTol);
  // z = (17 - 10 - 0.5) / sqrt(20 / 12 (10 - (6 + 6) / 72)), two tied pairs (t^3 - t = 6 each).
  const double z = 6.5 / std::sqrt(20.0 / 12.0 * (10.0 - 12.0 / 72.0));
  EXPECT_NEAR(m.p_value, 2.0 * (1.0 - NormalCdf(z)), 1e-12);
  // U of b is n_a n_b - U_a; the p-value is symmetric.
  const MannWhitneyTest swapped = MannWhitney(b, a);
  EXPECT_NEAR(swapped.u, 17.0, kTol);
  EXPECT_NEAR(swapped.p_value, m.p_value, kTol);
}

TEST(StatsTest, MannWhitneyExactByHand) {
  // a = {1, 3, 5}, b = {2, 4, 6, 8}: U_a = 0 + 1 + 2 = 3, no ties, small: exact. Of the C(7, 3) = 35
  // orderings, those with U <= 3 are the partitions of 0..3 into at most 3 parts of at most 4: 1 + 1 +
  // 2 + 3 = 7, so p = 2 * 7/35 = 0.4.
  const std::vector<double> a = {5, 1, 3};
  const std::vector<double> b = {2, 8, 4, 6};
  const MannWhitneyTest m = MannWhitney(a, b);
  EXPECT_NEAR(m.u, 3.0, kTol);
  EXPECT_TRUE(m.exact);
  EXPECT_NEAR(m.p_value, 0.4, 1e-12);
  // Completely separated samples: U = 0, p = 2 / 35.
  const std::vector<double> low = {1, 2, 3};
  const std::vector<double> high = {4, 5, 6, 7};
  EXPECT_NEAR(MannWhitney(low, high).p_value, 2.0 / 35.0, 1e-12);
  EXPECT_NEAR(MannWhitney(high, low).u, 12.0, kTol);
  // The middle of the distribution is capped at 1.
  const std::vector<double> x = {1, 4};
  const std::vector<double> y = {2, 3};
  EXPECT_EQ(MannWhitney(x, y).p_value, 1.0);
  // Forced asymptotic: the normal approximation without tie term.
  const MannWhitneyTest asymptotic = MannWhitney(a, b, MannWhitneyMethod::kAsymptotic);
  EXPECT_FALSE(asymptotic.exact);
  EXPECT_NEAR(asymptotic.p_value, 2.0 * (1.0 - NormalCdf((9.0 - 6.0 - 0.5) / std::sqrt(12.0 * 8.0 / 12.0))),
              1e-12);
}

TEST(StatsTest, WilcoxonSignedRankByHand) {
  // Darwin's paired differences (scipy's example): W- = 10 + 14 = 24, exact p = 2 * 676 / 2^15.
  const std::vector<double> d = {6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75};
  const std::vector<double> zero(d.size(), 0.0);
  const WilcoxonTest darwin = Wilcoxon(d, zero);
  EXPECT_EQ(darwin.n, 15u);
  EXPECT_EQ(darwin.statistic, 24.0);
  EXPECT_EQ(darwin.w_plus, 120.0 - 24.0);
  EXPECT_TRUE(darwin.exact);
  EXPECT_EQ(darwin.p_value, 0.041259765625);
  // Ties: |d| = 2 twice gets midrank 2.5; W- = 4 (the -3), normal approximation with tie correction:
  // sigma^2 = (8 * 9 * 17 - 0.5 * (2^3 - 2)) / 24, z = (4 - 18) / sigma.
  const std::vector<double> tied = {1, 2, 2, -3, 4, 5, 6, 7};
  const WilcoxonTest t = Wilcoxon(tied, std::vector<double>(tied.size(), 0.0));
  EXPECT_EQ(t.statistic, 4.0);
  EXPECT_FALSE(t.exact);
  const double z = (4.0 - 18.0) / std::sqrt((8.0 * 9.0 * 17.0 - 3.0) / 24.0);
  EXPECT_NEAR(t.p_value, 2.0 * NormalCdf(z), 1e-12);
  // Zero differences are dropped (and force the approximation, as in scipy); none left: NaN.
  const std::vector<double> a = {1, 2, 3}, b = {1, 2, 3.5};
  const WilcoxonTest one = Wilcoxon(a, b);
  EXPECT_EQ(one.n, 1u);
  EXPECT_FALSE(one.exact);
  EXPECT_NEAR(one.p_value, 2.0 * NormalCdf(-1.0), 1e-12);  // z = (0 - 0.5) / 0.5
  EXPECT_TRUE(std::isnan(Wilcoxon(a, a).p_value));
}

TEST(StatsTest, NormalQuantileAndCdf) {
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_NEAR(NormalCdf(0.0), 0.5, 1e-15);
  EXPECT_NEAR(NormalCdf(NormalQuantile(0.1)), 0.1, 1e-12);
}

TEST(StatsTest, HolmAdjustedByHand) {
  // Five comparisons, one without a p (left out of the family, so m = 4). Sorted: 0.005 (index 4),
  // 0.01 (0), 0.03 (2), 0.04 (1). Step down with multipliers m - j + 1 = 4, 3, 2, 1:
  //   4 * 0.005 = 0.02;  3 * 0.01 = 0.03 -> max(0.02, 0.03) = 0.03;  2 * 0.03 = 0.06 -> 0.06;
  //   1 * 0.04 = 0.04 -> max(0.06, 0.04) = 0.06 (the running maximum keeps the order of the raw p's).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> raw = {0.01, 0.04, 0.03, nan, 0.005};
  const std::vector<double> adjusted = HolmAdjusted(raw);
  ASSERT_EQ(adjusted.size(), 5u);
  EXPECT_NEAR(adjusted[0], 0.03, kTol);
  EXPECT_NEAR(adjusted[1], 0.06, kTol);
  EXPECT_NEAR(adjusted[2], 0.06, kTol);
  EXPECT_TRUE(std::isnan(adjusted[3]));
  EXPECT_NEAR(adjusted[4], 0.02, kTol);
  // Capped at 1: 2 * 0.6 = 1.2 -> 1, then max(1, 0.7) = 1.
  const std::vector<double> large = {0.7, 0.6};
  EXPECT_EQ(HolmAdjusted(large), (std::vector<double>{1.0, 1.0}));
  // Ties: 2 * 0.01 = 0.02 for the first, max(0.02, 0.01) = 0.02 for the second.
  const std::vector<double> tied = {0.01, 0.01};
  EXPECT_NEAR(HolmAdjusted(tied)[0], 0.02, kTol);
  EXPECT_NEAR(HolmAdjusted(tied)[1], 0.02, kTol);
  // A family of one is its own p; an empty family (or only NaN) adjusts nothing.
  const std::vector<double> one = {0.2, nan};
  EXPECT_EQ(HolmAdjusted(one)[0], 0.2);
  EXPECT_TRUE(HolmAdjusted({}).empty());
}

TEST(StatsTest, TwoSampleTPowerAtNoEffectIsTheLevel) {
  // With d = 0 the noncentral t is Student's t, so the power is the two-sided level itself.
  for (std::size_t n : {2u, 3u, 10u, 100u}) EXPECT_NEAR(TwoSampleTPower(0.0, n, 0.05), 0.05, 1e-12);
  // The sign of the effect does not matter (two-sided), and the power grows with n.
  EXPECT_NEAR(TwoSampleTPower(-0.7, 12, 0.05), TwoSampleTPower(0.7, 12, 0.05), 1e-14);
  double last = 0.0;
  for (std::size_t n = 2; n <= 60; ++n) {
    const double power = TwoSampleTPower(0.7, n, 0.05);
    EXPECT_GT(power, last);
    last = power;
  }
  // At n = 5000 per arm (df 9998) the t is all but normal: power ~ Phi(delta - z) + Phi(-delta - z) with
  // delta = 0.05 sqrt(2500) = 2.5 and z = 1.959964 (the t quantile differs by ~2e-4 at this df).
  const double z = NormalQuantile(0.975);
  EXPECT_NEAR(TwoSampleTPower(0.05, 5000, 0.05), NormalCdf(2.5 - z) + NormalCdf(-2.5 - z), 1e-3);
}

TEST(StatsTest, RunsForPowerIsTheSmallestEnough) {
  // Cohen (1988), Table 2.4.1 (two-tailed alpha 0.05, power 0.80): 64 per group at d = 0.5, 26 at 0.8,
  // 17 at 1.0 (as G*Power and R's pwr.t.test give, rounded up).
  EXPECT_EQ(RunsForPower(0.5, 0.8, 0.05), 64u);
  EXPECT_EQ(RunsForPower(0.8, 0.8, 0.05), 26u);
  EXPECT_EQ(RunsForPower(-1.0, 0.8, 0.05), 17u);
  // The defining relation, at the observed effects of a few experiments.
  for (double d : {0.3, 1.4, 3.36, 6.9}) {
    const std::size_t n = RunsForPower(d, 0.8, 0.05);
    ASSERT_GE(n, 2u) << d;
    EXPECT_GE(TwoSampleTPower(d, n, 0.05), 0.8) << d;
    if (n > 2) {
      EXPECT_LT(TwoSampleTPower(d, n - 1, 0.05), 0.8) << d;
    }
  }
  // A huge effect needs the least, 2; none, or one that needs more than the cap, gives 0.
  EXPECT_EQ(RunsForPower(50.0, 0.8, 0.05), 2u);
  EXPECT_EQ(RunsForPower(0.0, 0.8, 0.05), 0u);
  EXPECT_EQ(RunsForPower(std::numeric_limits<double>::quiet_NaN(), 0.8, 0.05), 0u);
  // At the cap: d = 0.126 needs about 2 (1.96 + 0.84)^2 / d^2 = 988 runs, d = 0.124 about 1020.
  EXPECT_GT(RunsForPower(0.126, 0.8, 0.05), 900u);
  EXPECT_LE(RunsForPower(0.126, 0.8, 0.05), kMaxRunsForPower);
  EXPECT_EQ(RunsForPower(0.124, 0.8, 0.05), 0u);
}

TEST(StatsTest, LearningCurvesAtEqualCost) {
  // Run 1 commits at 10, 20, 30 evaluations; run 2 at 15, 30, 45. The grid is the union of their counts
  // within [15, 30]: 15, 20, 30. At 15 run 1 is at its row of 10.
  const std::vector<RunCurve> runs = {{{10, 20, 30}, {1.0, 2.0, 3.0}}, {{15, 30, 45}, {5.0, 6.0, 7.0}}};
  const std::vector<double> grid = CurveGrid(runs);
  ASSERT_EQ(grid, (std::vector<double>{15, 20, 30}));
  const std::vector<CurvePoint> curve = MeanCurve(runs, grid);
  ASSERT_EQ(curve.size(), 3u);
  EXPECT_EQ(curve[0].n, 2u);
  EXPECT_NEAR(curve[0].mean, 3.0, kTol);  // (1 + 5) / 2
  EXPECT_NEAR(curve[0].se, std::sqrt(8.0) / std::sqrt(2.0), kTol);
  EXPECT_NEAR(curve[1].mean, 3.5, kTol);  // (2 + 5) / 2
  EXPECT_NEAR(curve[2].mean, 4.5, kTol);  // (3 + 6) / 2
  // A point before a run's first row leaves that run out; one run has no standard error.
  const std::vector<double> early = {12};
  const std::vector<CurvePoint> one = MeanCurve(runs, early);
  EXPECT_EQ(one[0].n, 1u);
  EXPECT_EQ(one[0].mean, 1.0);
  EXPECT_TRUE(std::isnan(one[0].se));
  // No runs, or runs that do not overlap: an empty grid.
  EXPECT_TRUE(CurveGrid({}).empty());
  const std::vector<RunCurve> apart = {{{1, 2}, {0, 0}}, {{3, 4}, {0, 0}}};
  EXPECT_TRUE(CurveGrid(apart).empty());
}

}  // namespace
}  // namespace optim
