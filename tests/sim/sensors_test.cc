// The simulated sensors (sim/sensors.h) against closed forms: a robot at rest on each closed face reads
// contacts on exactly that face's rod ends, that face as its base face, the IMU at gravity and at rest;
// in free fall the accelerometer reads zero; readings come at the declared rate; noise is seeded.
#include "sim/sensors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/controller.h"
#include "sim/evaluate.h"

namespace sim {
namespace {

// A passive policy: every cable held at the settle rest length.
Policy PassivePolicy(const RobotSpec& robot) {
  Policy policy;
  for (CableSignal& c : policy.cables) c = {robot.settle_rest_length_m(), 0.0, 0.0, 0.0};
  return policy;
}

Episode Short(double settle_s, double duration_s) {
  Episode episode;
  episode.settle_s = settle_s;
  episode.duration_s = duration_s;
  episode.ramp_s = 0.0;
  return episode;
}

// The reading as of the last frame of a recording of the passive robot.
SensorReading LastReading(const RobotSpec& robot, const Condition& condition, const Episode& episode) {
  const Trajectory t = RecordTrajectory(robot, condition, episode, PassivePolicy(robot), 1, 10.0);
  EXPECT_FALSE(t.frames.empty());
  return t.frames.back().sensors;
}

// R (row-major, body to world) times v.
std::array<double, 3> Turn(const std::array<double, 9>& R, const std::array<double, 3>& v) {
  return {R[0] * v[0] + R[1] * v[1] + R[2] * v[2], R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
          R[6] * v[0] + R[7] * v[1] + R[8] * v[2]};
}

TEST(SensorsTest, ARestingRobotReadsItsBaseFaceItsContactsAndGravity) {
  const RobotSpec robot;
  for (int face = 0; face < kNumTriangles; ++face) {
    Condition condition;
    condition.start_face = face;
    const SensorReading r = LastReading(robot, condition, Short(5.0, 0.5));
    uint32_t expected = 0;
    for (int n : kFaces[face]) expected |= 1u << n;
    EXPECT_EQ(r.contacts, expected) << "face " << face;
    EXPECT_EQ(r.base_face, face);
    // The orientation is a rotation.
    const auto& R = r.orientation_WB;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        const double dot = R[a] * R[b] + R[3 + a] * R[3 + b] + R[6 + a] * R[6 + b];
        EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, 1e-12);
      }
    }
    // At rest: the specific force is g upward (in the world), the rate nothing.
    const auto f_W = Turn(R, r.specific_force_B_m_s2);
    EXPECT_NEAR(f_W[0], 0.0, 0.05 * robot.gravity_m_per_s2) << "face " << face;
    EXPECT_NEAR(f_W[1], 0.0, 0.05 * robot.gravity_m_per_s2);
    EXPECT_NEAR(f_W[2], robot.gravity_m_per_s2, 0.05 * robot.gravity_m_per_s2);
    for (double w : r.rate_B_rad_s) EXPECT_LT(std::abs(w), 0.02);
    // Lengths and tensions are the cables': slack cables read 0, taut ones their pretension.
    for (int i = 0; i < kNumCables; ++i) {
      EXPECT_GT(r.cable_length_m[i], robot.settle_rest_length_m()) << i;
      EXPECT_GT(r.cable_tension_N[i], 0.0) << i;
    }
  }
}

TEST(SensorsTest, OnASlopeTheSpecificForceStillPointsAgainstGravity) {
  const RobotSpec robot;
  Condition condition;
  condition.slope_deg = 10.0;
  condition.slope_direction_rad = 0.7;
  const SensorReading r = LastReading(robot, condition, Short(5.0, 0.5));
  const auto f_W = Turn(r.orientation_WB, r.specific_force_B_m_s2);
  const auto down = GravityDown(condition);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(f_W[k], -robot.gravity_m_per_s2 * down[k], 0.5) << k;
}

TEST(SensorsTest, InFreeFallNothingTouchesAndTheAccelerometerReadsNothing) {
  RobotSpec robot;
  robot.ground = false;
  // Read 50 ms after the drop, while the structure falls freely (its cables barely move at rest); the
  // settle's sensors have seen every step since the drop.
  Episode episode = Short(0.1, 0.0);
  const Trajectory t = RecordTrajectory(robot, Condition{}, episode, PassivePolicy(robot), 1, 100.0);
  ASSERT_GT(t.frames.size(), 6u);
  const SensorReading& r = t.frames[5].sensors;
  EXPECT_GE(r.t_s, 0.04 - 1e-9);  // the latest reading, at most one period before the frame
  EXPECT_EQ(r.contacts, 0u);
  for (double f : r.specific_force_B_m_s2) EXPECT_LT(std::abs(f), 0.5);
}

TEST(SensorsTest, ReadingsComeAtTheDeclaredRateAndHoldBetween) {
  const RobotSpec robot;
  Condition condition;
  condition.sensors = SensorSpec{};
  condition.sensors->rate_hz = 4.0;
  const Trajectory t = RecordTrajectory(robot, condition, Short(1.0, 1.0), PassivePolicy(robot), 1, 50.0);
  for (const Frame& f : t.frames) {
    const double phase_t = f.t_s > 1.0 + 1e-9 ? f.t_s - 1.0 : f.t_s;  // control restarts the clock
    // The latest reading is from the last quarter second boundary at or before the frame.
    EXPECT_NEAR(std::fmod(f.sensors.t_s, 0.25), 0.0, 1e-9) << f.t_s;
    EXPECT_LE(f.sensors.t_s, phase_t + 1e-9);
    EXPECT_GT(f.sensors.t_s + 0.25 + 1e-6, phase_t - 0.001) << f.t_s;
  }
}

TEST(SensorsTest, NoiseIsSeededPerChannelAndMakesTheConditionStochastic) {
  const RobotSpec robot;
  Condition quiet;
  Condition noisy;
  noisy.sensors = SensorSpec{};
  noisy.sensors->length_noise_m = 0.01;
  noisy.sensors->orientation_noise_rad = 0.05;
  EXPECT_FALSE(Stochastic(robot, quiet, Episode{}));
  EXPECT_TRUE(Stochastic(robot, noisy, Episode{}));  // a feedback policy reads the orientation
  Condition recorded = quiet;
  recorded.sensors = SensorSpec{};
  recorded.sensors->length_noise_m = 0.01;  // read by no controller family
  EXPECT_FALSE(Stochastic(robot, recorded, Episode{}));
  const Episode episode = Short(2.0, 0.2);
  const SensorReading clean = LastReading(robot, quiet, episode);
  const SensorReading a = LastReading(robot, noisy, episode);
  const SensorReading b = LastReading(robot, noisy, episode);
  EXPECT_EQ(a.cable_length_m, b.cable_length_m) << "the same seed, the same noise";
  double sum2 = 0.0;
  for (int i = 0; i < kNumCables; ++i) sum2 += std::pow(a.cable_length_m[i] - clean.cable_length_m[i], 2);
  const double rms = std::sqrt(sum2 / kNumCables);
  EXPECT_GT(rms, 0.004);
  EXPECT_LT(rms, 0.02);
  // The noise is the sensors' only: the physics is the same, so the tensions read the same.
  EXPECT_EQ(a.cable_tension_N, clean.cable_tension_N);
}

TEST(SensorsTest, TheFacesAreTheIcosahedronsTwenty) {
  // Each face's nodes are pairwise joined by a cable or by the gap of a parallel rod pair; the closed ones
  // are the cable triangles; every node is on 5 faces.
  const NodePositions rest = RestNodePositions(10.0);
  std::array<int, kNumNodes> faces_of{};
  for (int f = 0; f < kNumFaces; ++f) {
    for (int a = 0; a < 3; ++a) {
      ++faces_of[kFaces[f][a]];
      const int n = kFaces[f][a], m = kFaces[f][(a + 1) % 3];
      const double d = std::hypot(rest[n][0] - rest[m][0], rest[n][1] - rest[m][1], rest[n][2] - rest[m][2]);
      bool cable = false;
      for (const auto& c : kCables) cable = cable || (c[0] == std::min(n, m) && c[1] == std::max(n, m));
      EXPECT_TRUE(cable || std::abs(d - 5.0) < 1e-9) << f;
      if (f < kNumTriangles) {
        EXPECT_TRUE(cable) << f;
      }
    }
  }
  for (int count : faces_of) EXPECT_EQ(count, 5);
}

}  // namespace
}  // namespace sim
