// The gait meter's statistics against an independent count from the episode's trajectory, for the
// fixture policy under each kind of condition.
#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include "sim/condition.h"
#include "sim/evaluate.h"
#include "sim/policy.h"

namespace sim {
namespace {

Policy FixturePolicy(const RobotSpec& robot) {
  std::ifstream in(std::string(TENSEGRITY_FIXTURES_DIR) + "/handcoded_policy.json");
  const auto policy = PolicyFromJson(nlohmann::json::parse(in), robot);
  if (!policy) ADD_FAILURE() << "tests/fixtures/handcoded_policy.json does not load";
  return policy ? policy.value() : Policy{};
}

btVector3 V(const std::array<double, 3>& a) { return btVector3(a[0], a[1], a[2]); }

// The centre of mass of a frame: each rod's at the midpoint of its ends, the payload's at its centre.
btVector3 FrameCom(const RobotSpec& robot, const Frame& frame) {
  btVector3 p = V(frame.payload) * robot.payload_mass_kg;
  for (int r = 0; r < kNumRods; ++r)
    p += (V(frame.nodes[2 * r]) + V(frame.nodes[2 * r + 1])) / 2 * robot.rod_mass_kg;
  return p / (kNumRods * robot.rod_mass_kg + robot.payload_mass_kg);
}

// The structure's small rotation from frame a to frame b, from the nodes' motion about the centre of
// mass: a rigid turn dtheta moves r by dtheta x r, and over the octahedron's 12 nodes (whose second
// moment is isotropic) sum r x dr = 2/3 sum |r|^2 dtheta.
btVector3 NodeRotation(const RobotSpec& robot, const Frame& a, const Frame& b) {
  const btVector3 com_a = FrameCom(robot, a), com_b = FrameCom(robot, b);
  btVector3 moment(0, 0, 0);
  double r2 = 0;
  for (int n = 0; n < kNumNodes; ++n) {
    const btVector3 r = V(a.nodes[n]) - com_a, dr = (V(b.nodes[n]) - com_b) - r;
    moment += r.cross(dr);
    r2 += r.length2();
  }
  return moment * (1.5 / r2);
}

struct Case {
  const char* condition;
  uint64_t seed;
};

class GaitTest : public ::testing::TestWithParam<Case> {};

TEST_P(GaitTest, StatisticsAgreeWithTheTrajectory) {
  const RobotSpec robot;
  const Episode episode{2.0, 12.0, 0.001};
  const auto condition_or = ConditionFromJson(GetParam().condition);
  ASSERT_TRUE(condition_or);
  const Condition& condition = condition_or.value();
  const Policy policy = FixturePolicy(robot);
  // One frame per physics step: every control step's tensions and rest lengths.
  const Trajectory t =
      RecordTrajectory(robot, condition, episode, policy, GetParam().seed, 1.0 / episode.dt_s);
  const Evaluation& e = t.evaluation;
  ASSERT_TRUE(e.stable);
  ASSERT_FALSE(e.stopped);

  // The control frames: those after the settle, one per step; the last settle frame is the start state.
  const auto first = std::find_if(t.frames.begin(), t.frames.end(), [&](const Frame& f) {
    return f.t_s > episode.settle_s + 0.5 * episode.dt_s;
  });
  ASSERT_NE(first, t.frames.begin());
  const long steps = std::lround(episode.duration_s / episode.dt_s);
  ASSERT_EQ(t.frames.end() - first, steps);
  const Frame& start = *(first - 1);
  EXPECT_NEAR(start.t_s, episode.settle_s, 1e-9);

  std::array<bool, kNumCables> present;
  present.fill(true);
  for (int i : condition.broken_cables) present[i] = false;

  // Peak and mean tension, and the motors' work: each step, a shortening cable's tension (after the step)
  // times its shortening, as the gait meter defines it (from rest lengths recorded per step, so equal to
  // rounding: kEnergyTol, 1e-12 relative per term over 12,000 steps x 24 cables).
  double peak_N = 0, sum_N = 0, energy_J = 0;
  long tension_count = 0;
  std::array<double, kNumCables> rest = start.rest_lengths_m;
  for (auto f = first; f != t.frames.end(); ++f) {
    for (int i = 0; i < kNumCables; ++i) {
      const double tension = f->tensions_N[i];
      peak_N = std::max(peak_N, tension);
      const double shortening_m = rest[i] - f->rest_lengths_m[i];
      if (shortening_m > 0) energy_J += tension * shortening_m;
      if (!present[i]) {
        EXPECT_EQ(tension, 0.0) << "broken cable " << i << " at " << f->t_s;
        EXPECT_EQ(f->rest_lengths_m[i], start.rest_lengths_m[i]) << "broken cable " << i << "'s motor moved";
        continue;
      }
      sum_N += tension;
      ++tension_count;
      // The motor's speed limit (with rounding room of a step's length).
      EXPECT_LE(std::abs(shortening_m), condition.max_speed_m_s * episode.dt_s * (1 + 1e-9));
    }
    rest = f->rest_lengths_m;
  }
  const double mean_N = sum_N / tension_count;
  EXPECT_EQ(e.peak_tension_N, peak_N);
  EXPECT_GT(mean_N, 0.0);  // the structure is pretensioned
  EXPECT_GE(e.peak_tension_N, mean_N);
  EXPECT_GT(e.energy_J, 0.0);
  EXPECT_NEAR(e.energy_J, energy_J, 1e-9 * energy_J);
  EXPECT_LE(e.peak_motor_speed_m_s, condition.max_speed_m_s * (1 + 1e-9));
  EXPECT_GT(e.peak_motor_speed_m_s, 0.0);

  // The centre of mass's path, sampled every 10 ms (10 steps), and its distance: the same to rounding
  // (the frames place a rod's centre between its ends rather than at its body origin).
  constexpr double kComTol_m = 1e-6;
  const btVector3 start_com = FrameCom(robot, start);
  btVector3 last_com = start_com, rotation(0, 0, 0);
  const Frame* last_sample = &start;
  double path_m = 0;
  for (long k = 9; k < steps; k += 10) {
    const Frame& sample = *(first + k);
    const btVector3 com = FrameCom(robot, sample);
    path_m += std::hypot(com.x() - last_com.x(), com.y() - last_com.y());
    last_com = com;
    rotation += NodeRotation(robot, *last_sample, sample);
    last_sample = &sample;
  }
  const btVector3 displacement = last_com - start_com;
  EXPECT_NEAR(e.path_length_m, path_m, kComTol_m);
  EXPECT_NEAR(e.distance_m, std::hypot(displacement.x(), displacement.y()), kComTol_m);
  EXPECT_NEAR(e.final_com_m[0], last_com.x(), kComTol_m);
  EXPECT_NEAR(e.final_com_m[1], last_com.y(), kComTol_m);
  EXPECT_NEAR(e.final_com_m[2], last_com.z(), kComTol_m);
  EXPECT_GE(e.path_length_m, e.distance_m);

  // Rotation: a structure rolling on the ground (z up) by a horizontal rotation theta moves its centre by
  // (theta_y, -theta_x) h for a height h > 0, so the rotation's sense matches the displacement's direction
  // once it has rolled a few metres while staying on the ground (below the experiments' 25 % airborne
  // hopping threshold: a hop's push-off can turn the ball against its travel, as this fixture's does
  // with the control ramp). Its size is the meter's (from the bodies' momenta) to within the structure's
  // deformation, which the nodes' estimate sees as rotation: within 15 % in these episodes, bounded here
  // at 30 %.
  if (e.distance_m > 2.0) {
    const btVector3 rolled(rotation.y(), -rotation.x(), 0);
    if (e.airborne_fraction < 0.25) {
      EXPECT_GT(rolled.dot(btVector3(displacement.x(), displacement.y(), 0)), 0.0)
          << "rotation (" << rotation.x() << ", " << rotation.y() << ") for a displacement ("
          << displacement.x() << ", " << displacement.y() << ")";
    }
    const double horizontal_rad = std::hypot(rotation.x(), rotation.y());
    EXPECT_GT(e.rotation_rad, horizontal_rad / 1.3);
    EXPECT_LT(e.rotation_rad, 1.3 * horizontal_rad);
  }

  // Fractions and counts.
  EXPECT_GE(e.airborne_fraction, 0.0);
  EXPECT_LE(e.airborne_fraction, 1.0);
  EXPECT_GE(e.stretch_blocked_fraction, 0.0);
  EXPECT_LE(e.stretch_blocked_fraction, 1.0);
  EXPECT_GE(e.rod_axial_spin_rad_s, 0.0);
  EXPECT_GE(e.face_changes, 0);
  if (condition.obstacles) {
    EXPECT_GE(e.obstacles_touched, 0);
  } else {
    EXPECT_EQ(e.obstacles_touched, 0);
  }
  if (condition.noise > 0) {
    EXPECT_GT(e.noise_rest_length_dev_rel, 0.0);
  } else {
    EXPECT_EQ(e.noise_rest_length_dev_rel, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Conditions, GaitTest,
                         ::testing::Values(Case{"nominal", 1}, Case{"noise:0.1", 3}, Case{"broken:3", 1},
                                           Case{"obstacles", 2}, Case{"terrain", 2}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           std::string name = info.param.condition;
                           return name.substr(0, name.find(':'));
                         });

}  // namespace
}  // namespace sim
