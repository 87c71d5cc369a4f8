// The cable law: slack, linearity, damping, energy as the integral of the tension.
#include "sim/cable_law.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sim/robot.h"

namespace sim {
namespace {

// The default robot's actuated cables: k = 2000 N/m, c = 50 N s/m.
const RobotSpec kRobot;
const double kK = kRobot.stiffness_N_per_m, kC = kRobot.damping_N_s_per_m;

TEST(CableLawTest, SlackCableCarriesNoTensionAndStoresNoEnergy) {
  for (double stretch_m : {0.0, -1e-300, -1e-9, -0.5, -10.0}) {
    for (double rate_m_s : {-100.0, -1.0, 0.0, 1.0, 1e6}) {
      EXPECT_EQ(CableTension_N(stretch_m, rate_m_s, kK, kC), 0.0) << stretch_m << " " << rate_m_s;
    }
    EXPECT_EQ(CableEnergy_J(stretch_m, kK), 0.0) << stretch_m;
  }
  // The smallest stretch already pulls.
  EXPECT_GT(CableTension_N(1e-300, 0.0, kK, kC), 0.0);
  EXPECT_GT(CableEnergy_J(1e-100, kK), 0.0);
}

TEST(CableLawTest, TensionIsLinearInStretch) {
  // T = k s + c dl/dt: at a fixed rate, equal steps of stretch add equal tension k ds, and without damping
  // T is k s (to rounding: kTol_N, a few ulps of the largest tension, 2000 N/m x 3 m).
  constexpr double kTol_N = 1e-9;
  for (double rate_m_s : {0.0, 0.4, -0.4}) {
    for (double s_m : {0.001, 0.1, 0.75, 3.0}) {
      const double t1 = CableTension_N(s_m, rate_m_s, kK, kC), t2 = CableTension_N(2 * s_m, rate_m_s, kK, kC),
                   t3 = CableTension_N(3 * s_m, rate_m_s, kK, kC);
      if (kK * s_m + kC * rate_m_s <= 0) continue;  // slack by damping: not on the linear branch
      EXPECT_NEAR(t2 - t1, kK * s_m, kTol_N);
      EXPECT_NEAR(t3 - t2, kK * s_m, kTol_N);
    }
  }
  for (double s_m : {0.001, 0.1, 0.75, 3.0}) EXPECT_EQ(CableTension_N(s_m, 0.0, kK, kC), kK * s_m);
  // The stiffness scales it: twice the stiffness, twice the spring tension.
  EXPECT_EQ(CableTension_N(0.3, 0.0, 2 * kK, kC), 2 * CableTension_N(0.3, 0.0, kK, kC));
}

TEST(CableLawTest, DampingResistsTheLengthRateAndNeverPushes) {
  constexpr double kStretch_m = 0.1, kTol_N = 1e-9;
  const double spring_N = CableTension_N(kStretch_m, 0.0, kK, kC);
  // A lengthening cable pulls harder, a shortening one less, by c |dl/dt|.
  EXPECT_GT(CableTension_N(kStretch_m, 0.5, kK, kC), spring_N);
  EXPECT_LT(CableTension_N(kStretch_m, -0.5, kK, kC), spring_N);
  EXPECT_NEAR(CableTension_N(kStretch_m, 0.5, kK, kC) - spring_N, kC * 0.5, kTol_N);
  EXPECT_NEAR(spring_N - CableTension_N(kStretch_m, -0.5, kK, kC), kC * 0.5, kTol_N);
  // Shortening faster than k s / c (here 4 m/s) would make the tension negative: a cable cannot push.
  const double critical_m_s = kK * kStretch_m / kC;
  EXPECT_GT(CableTension_N(kStretch_m, -0.99 * critical_m_s, kK, kC), 0.0);
  EXPECT_EQ(CableTension_N(kStretch_m, -1.01 * critical_m_s, kK, kC), 0.0);
  EXPECT_EQ(CableTension_N(kStretch_m, -1e9, kK, kC), 0.0);
  // Without damping the rate does nothing.
  EXPECT_EQ(CableTension_N(kStretch_m, 7.0, kK, 0.0), spring_N);
}

TEST(CableLawTest, EnergyIsTheIntegralOfTheSpringTension) {
  // E(s) = integral of T(x, 0) dx from slack to s: the midpoint rule over [-0.5 m, s] with n cells is exact
  // on the linear cells and errs only in the cell holding the kink at x = 0, by at most k h^2 / 8.
  constexpr int kCells = 20000;
  for (double s_m : {0.01, 0.3, 1.5}) {
    const double a_m = -0.5, h_m = (s_m - a_m) / kCells;
    double integral_J = 0;
    for (int j = 0; j < kCells; ++j) integral_J += CableTension_N(a_m + (j + 0.5) * h_m, 0.0, kK, kC) * h_m;
    // The kink cell's error, plus the rounding of a sum of n terms (n eps E, eps ~ 2.2e-16).
    const double tol_J = kK * h_m * h_m / 8 + kCells * 2.3e-16 * CableEnergy_J(s_m, kK);
    EXPECT_NEAR(CableEnergy_J(s_m, kK), integral_J, tol_J) << s_m;
    // And the other way round: dE/ds is the spring tension. The central difference is exact for a
    // quadratic; it errs by the rounding of s +- ds and of the two energies, a few eps E each, over 2 ds.
    constexpr double kDs_m = 1e-6;
    const double slope_N = (CableEnergy_J(s_m + kDs_m, kK) - CableEnergy_J(s_m - kDs_m, kK)) / (2 * kDs_m);
    const double slope_tol_N = 32 * 2.3e-16 * CableEnergy_J(s_m + kDs_m, kK) / (2 * kDs_m);
    EXPECT_NEAR(slope_N, CableTension_N(s_m, 0.0, kK, kC), slope_tol_N) << s_m;
  }
  // The closed form: 1/2 k s^2, 1 J for k = 2000 N/m and s = sqrt(1e-3) m.
  EXPECT_NEAR(CableEnergy_J(std::sqrt(1e-3), kK), 1.0, 1e-15);
}

TEST(CableLawTest, NaNPropagatesSoThatADivergedSimulationIsSeen) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(CableTension_N(nan, 0.0, kK, kC)));
  EXPECT_TRUE(std::isnan(CableTension_N(0.1, nan, kK, kC)));
  EXPECT_TRUE(std::isnan(CableEnergy_J(nan, kK)));
  EXPECT_TRUE(std::isinf(CableTension_N(std::numeric_limits<double>::infinity(), 0.0, kK, kC)));
}

}  // namespace
}  // namespace sim
