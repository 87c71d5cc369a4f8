// Episodes: motors, conditions, stability, determinism, trajectories, settled-state reuse.
#include "sim/evaluate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <thread>

#include "sim/placement.h"
#include "sim/world.h"
#include "sim_test_util.h"

namespace sim {
namespace {

using testing::RandomGenome;
using testing::SameBits;

// Short episodes keep the suite fast; the physics per step is the same as in a full one.
Episode Short(double duration_s = 8.0) { return Episode{2.0, duration_s, 0.001}; }

Policy RandomPolicy(uint64_t seed, const RobotSpec& robot = {}) {
  internal::Rng rng(seed);
  return GenomeToPolicy(RandomGenome(rng), robot);
}

// The hand-coded travelling wave that rolls best among a few headings (chosen by this helper, not
// hard-coded): a policy that certainly moves far.
Policy RollingPolicy(const RobotSpec& robot, const Episode& episode, SettledCache* cache) {
  Policy best;
  double best_m = -1;
  for (int d = 0; d < 8; ++d) {
    Policy p = HandcodedPolicy(robot, 4.0, d * 3.14159265358979323846 / 4);
    const double m = Evaluate(robot, {}, episode, p, 1, cache).distance_m;
    if (m > best_m) best_m = m, best = p;
  }
  return best;
}

TEST(EvaluateTest, MotorNeverExceedsItsSpeedLimit) {
  const RobotSpec robot;
  for (double max_speed : {0.5, 5.0}) {
    Condition condition;
    condition.max_speed_m_s = max_speed;
    const Trajectory t = RecordTrajectory(robot, condition, Short(4), RandomPolicy(3), 1, 1000);
    // Frames are 1 ms apart, one per step: rest lengths move at most max_speed x 1 ms between them.
    // Tolerance: rounding of t_s and of rest-length sums, 1e-9 relative.
    for (size_t f = 1; f < t.frames.size(); ++f) {
      const double dt = t.frames[f].t_s - t.frames[f - 1].t_s;
      for (int i = 0; i < kNumCables; ++i) {
        ASSERT_LE(std::abs(t.frames[f].rest_lengths_m[i] - t.frames[f - 1].rest_lengths_m[i]),
                  max_speed * dt * (1 + 1e-9) + 1e-12);
      }
    }
    EXPECT_LE(t.evaluation.peak_motor_speed_m_s, max_speed * (1 + 1e-9));
    // A random policy's targets are metres away from the settle length: the limit is reached.
    EXPECT_GT(t.evaluation.peak_motor_speed_m_s, 0.99 * max_speed);
  }
}

TEST(EvaluateTest, AnAccelerationLimitedMotorRampsAndBrakesAsTheClosedFormSays) {
  // Every cable's target steps from the settle rest length l_s to the constant C = 1.0 l_g (lengthening,
  // which the stretch limit never blocks), d = C - l_s away. A motor limited to acceleration a from rest
  // moves a t^2 / 2 in time t; with d < v_max^2 / a it never reaches v_max: it speeds up to sqrt(a d)
  // halfway and brakes to stop at the target at t = 2 sqrt(d / a) (the triangular profile).
  const RobotSpec robot;
  Policy policy;
  for (CableSignal& c : policy.cables) c.C_m = robot.cable_length_m();
  const double d = robot.cable_length_m() - robot.settle_rest_length_m();
  const Episode episode{1.0, 1.2, 0.001, /*ramp_s=*/0.0};  // a step target: no ramp
  for (double a : {5.0, 10.0}) {
    ASSERT_LT(d, 5.0 * 5.0 / a);
    Condition condition;
    condition.max_acceleration_m_s2 = a;
    const Trajectory t = RecordTrajectory(robot, condition, episode, policy, 1, 1000);
    // Frames are one per step; control starts at t = settle_s with the settle rest length.
    double peak_speed = 0, last = robot.settle_rest_length_m(), last_speed = 0;
    double at_target_s = -1;
    for (const Frame& frame : t.frames) {
      const double tc = frame.t_s - episode.settle_s;
      if (tc <= 0) continue;
      const double l0 = frame.rest_lengths_m[0];
      const double speed = (l0 - last) / episode.dt_s;
      // Speed changes by at most a dt a step (1e-9 relative: rounding of the rest-length sums).
      ASSERT_LE(std::abs(speed - last_speed), a * episode.dt_s * (1 + 1e-6) + 1e-9)
          << "a " << a << " t " << tc;
      peak_speed = std::max(peak_speed, speed);
      if (tc < 0.1) {
        EXPECT_NEAR(l0 - robot.settle_rest_length_m(), a * tc * tc / 2, a * tc * episode.dt_s) << tc;
      }
      if (at_target_s < 0 && std::abs(l0 - robot.cable_length_m()) < 1e-12) at_target_s = tc;
      last = l0, last_speed = speed;
    }
    EXPECT_NEAR(peak_speed, std::sqrt(a * d), 0.01 * std::sqrt(a * d)) << "a " << a;
    EXPECT_NEAR(at_target_s, 2 * std::sqrt(d / a), 0.01 * 2 * std::sqrt(d / a)) << "a " << a;
    EXPECT_EQ(t.frames.back().rest_lengths_m[0], robot.cable_length_m()) << "it stops on the target";
    EXPECT_NEAR(t.evaluation.peak_motor_speed_m_s, std::sqrt(a * d), 0.01 * std::sqrt(a * d));
  }
  // Without the limit the motor is at its 5 m/s in the first step, as before.
  const Trajectory unlimited = RecordTrajectory(robot, {}, episode, policy, 1, 1000);
  EXPECT_NEAR(unlimited.evaluation.peak_motor_speed_m_s, 5.0, 1e-9);
}

TEST(EvaluateTest, TheTargetRampsInFromTheSettledRestLength) {
  // Every cable's target is the constant C = 1.0 l_g, d = C - l_s above the settled rest length l_s (a
  // lengthening, which the stretch limit never blocks). Over ramp_s T the motor's target is
  // l_s + d (1 - cos(pi t / T)) / 2, whose fastest change, pi d / (2 T) = 1.9 m/s at T = 1 s, is below the
  // 5 m/s cap: the motor follows it exactly, a step behind (step k targets t = k dt and shows in the
  // frame at (k + 1) dt), and sits on C after the ramp.
  const RobotSpec robot;
  Policy policy;
  for (CableSignal& c : policy.cables) c.C_m = robot.cable_length_m();
  const double l_s = robot.settle_rest_length_m(), d = robot.cable_length_m() - l_s;
  const Episode episode{1.0, 1.5, 0.001, /*ramp_s=*/1.0};
  ASSERT_LT(M_PI * d / (2 * episode.ramp_s), Condition{}.max_speed_m_s);
  const Trajectory t = RecordTrajectory(robot, {}, episode, policy, 1, 1000);
  int checked = 0;
  for (const Frame& frame : t.frames) {
    const double tc = frame.t_s - episode.settle_s;
    if (tc <= 1e-9) continue;
    const double t_target = std::min(tc - episode.dt_s, episode.ramp_s);
    const double expected = l_s + d * 0.5 * (1 - std::cos(M_PI * t_target / episode.ramp_s));
    ASSERT_NEAR(frame.rest_lengths_m[0], expected, 1e-9) << "t " << tc;
    ++checked;
  }
  EXPECT_GT(checked, 1400);
  EXPECT_NEAR(t.evaluation.peak_motor_speed_m_s, M_PI * d / (2 * episode.ramp_s), 0.01);
  EXPECT_EQ(t.evaluation.speed_capped_fraction, 0.0);

  // Without the ramp the motor leaves at its cap: 5 m/s in the first step.
  Episode unramped = episode;
  unramped.ramp_s = 0;
  const Trajectory slam = RecordTrajectory(robot, {}, unramped, policy, 1, 1000);
  EXPECT_NEAR(slam.evaluation.peak_motor_speed_m_s, 5.0, 1e-9);
  // It reaches C within d / 5 m/s = 0.25 s, inside the first second: never capped after it.
  EXPECT_EQ(slam.evaluation.speed_capped_fraction, 0.0);
}

TEST(EvaluateTest, CapFractionsFroudeNumberAndRotationRateFollowTheirDefinitions) {
  const RobotSpec robot;
  const Episode episode = Short(6);
  // A fast random policy: targets move at up to A omega = 1.8 m x 12.6 rad/s, far past the 0.5 m/s cap.
  Condition slow;
  slow.max_speed_m_s = 0.5;
  const Evaluation capped = Evaluate(robot, slow, episode, RandomPolicy(3), 1);
  EXPECT_GT(capped.speed_capped_fraction, 0.2);
  EXPECT_LE(capped.speed_capped_fraction, 1.0);
  EXPECT_EQ(capped.acceleration_capped_fraction, 0.0) << "no acceleration limit";
  Condition accelerated = slow;
  accelerated.max_acceleration_m_s2 = 1.0;
  const Evaluation braked = Evaluate(robot, accelerated, episode, RandomPolicy(3), 1);
  EXPECT_GT(braked.acceleration_capped_fraction, 0.2);
  EXPECT_LE(braked.speed_capped_fraction + braked.acceleration_capped_fraction, 1.0 + 1e-12);

  const Evaluation e = Evaluate(robot, {}, episode, RollingPolicy(robot, episode, nullptr), 1);
  ASSERT_GT(e.distance_m, 1.0);
  const double v = e.distance_m / episode.duration_s, R = std::sqrt(5.0) / 4 * robot.rod_length_m;
  EXPECT_DOUBLE_EQ(e.froude_number, v * v / (robot.gravity_m_per_s2 * R));
  EXPECT_DOUBLE_EQ(e.rotation_rate_rpm, e.rotation_rad / (2 * M_PI) / episode.duration_s * 60);
  EXPECT_LT(e.froude_number, 1.0) << "a gait on the ground stays below the rolling bound";
}

// The pretension as docs/model.md ("Pretension and control authority") derives it: with rigid rods the
// settled cables span about their anchored length l_a (5.753 m), so a settle rest length l_s =
// settle_rest_ratio x l_a strains them by 1 / ratio - 1 = 17.6 % at a tension k (l_a - l_s) = 1.73 kN,
// and the stretch limit s lets the motor shorten a cable only to l_a / (1 + s) = 4.602 m, 0.288 m below
// l_s, where it pulls k s l_a / (1 + s) = 2.30 kN. Measured at the end of the settle on the resting face
// (the robot's weight, 785 N, sags the cables a little: 2 % tolerance on spans and tensions).
TEST(EvaluateTest, TheSettledPretensionIsAsDerived) {
  const RobotSpec robot;
  const Episode episode{5.0, 0.01, 0.001, 0.0};
  Policy hold;
  for (CableSignal& c : hold.cables) c.C_m = robot.settle_rest_length_m();
  const Trajectory t = RecordTrajectory(robot, {}, episode, hold, 1, 1000);
  const Frame* settled = nullptr;
  for (const Frame& frame : t.frames) {
    if (frame.t_s <= episode.settle_s + 1e-9) settled = &frame;
  }
  ASSERT_NE(settled, nullptr);
  const double l_a = robot.anchored_cable_length_m(), l_s = robot.settle_rest_length_m();
  double span = 0, tension = 0;
  for (int i = 0; i < kNumCables; ++i) {
    span += settled->cable_lengths_m[i] / kNumCables;
    tension += settled->tensions_N[i] / kNumCables;
  }
  const double strain = span / l_s - 1;
  EXPECT_NEAR(span, l_a, 0.02 * l_a);
  EXPECT_NEAR(strain, 1 / robot.settle_rest_ratio - 1, 0.02 * 1.2);
  EXPECT_NEAR(tension, robot.stiffness_N_per_m * (l_a - l_s), 0.02 * robot.stiffness_N_per_m * (l_a - l_s));
  // The usable shortening and the tension at the stretch limit, from the measured span.
  const double shortest = span / (1 + robot.max_stretch);
  EXPECT_NEAR(l_s - shortest, l_s - l_a / (1 + robot.max_stretch), 0.02);
  EXPECT_NEAR(robot.stiffness_N_per_m * (span - shortest),
              robot.stiffness_N_per_m * robot.max_stretch * l_a / (1 + robot.max_stretch), 0.02 * 2300);
}

// The superball preset is a stable robot at dt 1 ms: it settles on its face at rest, its cables at the
// derived pretension (245 N), and a random policy (targets in its bounds, at its 0.26 m/s motors) runs its
// episode without diverging.
TEST(EvaluateTest, TheSuperballPresetSettlesAtItsPretensionAndRunsStably) {
  const RobotSpec robot = RobotPresetSpec(RobotPreset::kSuperball);
  Policy hold;
  for (CableSignal& c : hold.cables) c.C_m = robot.settle_rest_length_m();
  const Episode episode{5.0, 0.01, 0.001, 0.0};
  const Trajectory t = RecordTrajectory(robot, {}, episode, hold, 1, 1000);
  const Frame* settled = nullptr;
  for (const Frame& frame : t.frames) {
    if (frame.t_s <= episode.settle_s + 1e-9) settled = &frame;
  }
  ASSERT_NE(settled, nullptr);
  double tension = 0;
  for (int i = 0; i < kNumCables; ++i) tension += settled->tensions_N[i] / kNumCables;
  EXPECT_NEAR(tension, 245.2, 0.03 * 245.2);
  Condition motors;
  motors.max_speed_m_s = 0.26;
  const Evaluation e = Evaluate(robot, motors, Short(6), RandomPolicy(5, robot), 1);
  EXPECT_TRUE(e.stable);
  EXPECT_LE(e.peak_motor_speed_m_s, 0.26 * (1 + 1e-9));
}

TEST(EvaluateTest, CableStretchedPastTheLimitIsNeverShortened) {
  RobotSpec robot;
  robot.max_stretch = 0.2;  // reached often by random policies at this stiffness
  const Trajectory t = RecordTrajectory(robot, {}, Short(6), RandomPolicy(8, robot), 1, 1000);
  int blocked_checks = 0;
  // Frame f holds the state the motor saw at the next step; frame f+1 the rest length it chose.
  for (size_t f = 0; f + 1 < t.frames.size(); ++f) {
    if (t.frames[f].t_s < 2.0) continue;  // settling: controller off
    for (int i = 0; i < kNumCables; ++i) {
      const double l = t.frames[f].cable_lengths_m[i];
      const double l0 = t.frames[f].rest_lengths_m[i];
      if ((l - l0) / l0 > robot.max_stretch) {
        ++blocked_checks;
        ASSERT_GE(t.frames[f + 1].rest_lengths_m[i], l0)
            << "cable " << i << " shortened at t=" << t.frames[f].t_s;
      }
    }
  }
  EXPECT_GT(blocked_checks, 0) << "the test never saw a stretched cable";
  EXPECT_GT(t.evaluation.stretch_blocked_fraction, 0.0);
}

TEST(EvaluateTest, ZeroNoiseEqualsNominalBitForBit) {
  const RobotSpec robot;
  const Policy policy = RandomPolicy(4);
  auto zero = ConditionFromJson("noise:0");
  ASSERT_TRUE(zero.ok());
  const Evaluation nominal = Evaluate(robot, {}, Short(), policy, 1);
  EXPECT_TRUE(SameBits(nominal, Evaluate(robot, *zero, Short(), policy, 1)));
  // Without noise or jitter the seed plays no part.
  EXPECT_TRUE(SameBits(nominal, Evaluate(robot, {}, Short(), policy, 99)));
}

TEST(EvaluateTest, NoiseChangesTheResultReproduciblyPerSeed) {
  const RobotSpec robot;
  const Policy policy = RandomPolicy(4);
  Condition noisy;
  noisy.noise = 0.1;
  const Evaluation nominal = Evaluate(robot, {}, Short(), policy, 1);
  const Evaluation a = Evaluate(robot, noisy, Short(), policy, 1);
  const Evaluation b = Evaluate(robot, noisy, Short(), policy, 1);
  const Evaluation c = Evaluate(robot, noisy, Short(), policy, 2);
  EXPECT_TRUE(SameBits(a, b));
  EXPECT_NE(a.final_com_m, nominal.final_com_m);
  EXPECT_NE(a.final_com_m, c.final_com_m);
}

// The realised noise on the rest lengths, for a constant target (omega = 0) with the stretch limit off:
// noise sd sigma = 0.1 A per step is far above the motor's step delta = max_speed x dt = 5 mm, so the
// motor steps +-delta towards the noisy target every step and the deviation e from the noiseless motor
// (which sits on the target) follows e' = e + delta sign(n - e): drift -delta e sqrt(2 / pi) / sigma,
// step variance delta^2, a stationary variance delta^2 / (2 delta sqrt(2 / pi) / sigma) =
// delta sigma sqrt(2 pi) / 4. With A = 0.2 l_g = 1.225 m: RMS = sqrt(0.005 x 0.1225 x 0.6267) / A =
// 0.0160. Sampling error over 24 cables x 8000 steps (correlation time sigma / (delta sqrt(2 / pi)) = 31
// steps) is about 1 %; the linearised drift overstates the restoring a little: 6 % tolerance.
TEST(EvaluateTest, NoiseDeviationOfTheRestLengthsMatchesTheMotorModel) {
  RobotSpec robot;
  robot.max_stretch = 10;  // off
  const double l_g = robot.cable_length_m();
  Policy constant;
  for (CableSignal& c : constant.cables) c = {0.8 * l_g, 0.2 * l_g, 0.0, 0.0};
  Condition noisy;
  noisy.noise = 0.1;
  const Episode episode{1.0, 8.0, 0.001};
  const double delta_m = noisy.max_speed_m_s * episode.dt_s, sigma_m = noisy.noise * 0.2 * l_g;
  const double expected = std::sqrt(delta_m * sigma_m * std::sqrt(2 * M_PI) / 4) / (0.2 * l_g);
  const Evaluation e = Evaluate(robot, noisy, episode, constant, 3);
  EXPECT_NEAR(e.noise_rest_length_dev_rel, expected, 0.06 * expected);
  EXPECT_EQ(Evaluate(robot, {}, episode, constant, 3).noise_rest_length_dev_rel, 0.0);
}

TEST(EvaluateTest, BrokenCableChangesTheOutcome) {
  const RobotSpec robot;
  const Policy policy = RandomPolicy(4);
  auto broken = ConditionFromJson("broken:3");
  ASSERT_TRUE(broken.ok());
  const Evaluation a = Evaluate(robot, {}, Short(), policy, 1);
  const Evaluation b = Evaluate(robot, *broken, Short(), policy, 1);
  EXPECT_TRUE(b.stable);
  EXPECT_NE(a.final_com_m, b.final_com_m);
}

TEST(EvaluateTest, ObstaclesChangeTheOutcomeOfARollingPolicy) {
  const RobotSpec robot;
  const Episode episode = Short(20);
  SettledCache cache;
  const Policy rolling = RollingPolicy(robot, episode, &cache);
  const Evaluation free = Evaluate(robot, {}, episode, rolling, 1, &cache);
  // It must travel past the clearance ring, where the obstacles start, for the test to mean anything.
  ASSERT_GT(free.distance_m, 12.0);
  // The default field, laid out from each seed: the robot meets obstacles, and they change where it ends.
  Condition field;
  field.obstacles = Obstacles{};
  int touched_seeds = 0, changed_seeds = 0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const Evaluation met = Evaluate(robot, field, episode, rolling, seed, &cache);
    EXPECT_TRUE(met.stable);
    if (met.obstacles_touched > 0) ++touched_seeds;
    if (met.distance_m != free.distance_m) ++changed_seeds;
  }
  EXPECT_GE(touched_seeds, 1);
  EXPECT_GE(changed_seeds, 1);
  EXPECT_EQ(free.obstacles_touched, 0);
}

// The field's collision algorithm walks only the obstacles near each body (sim/field_collision.h): every
// evaluation equals, bit for bit, the one through Bullet's own compound algorithm, which walks them all.
// Rolling gaits and random ones, in the default field and one four times as dense, so that bodies meet
// many obstacles, leave them and meet others.
TEST(EvaluateTest, TheFieldCollidesAsBulletsOwnCompoundAlgorithmDoes) {
  const RobotSpec robot;
  const Episode episode = Short(20);
  SettledCache cache;
  const std::vector<Policy> policies = {RollingPolicy(robot, episode, &cache), RandomPolicy(5),
                                        RandomPolicy(6)};
  int touched = 0;
  for (const double density : {Obstacles{}.density_per_100m2, 4 * Obstacles{}.density_per_100m2}) {
    Condition field;
    field.obstacles = Obstacles{};
    field.obstacles->density_per_100m2 = density;
    for (const Policy& policy : policies) {
      for (uint64_t seed = 1; seed <= 2; ++seed) {
        const Evaluation near = Evaluate(robot, field, episode, policy, seed, &cache);
        Evaluation all;
        {
          const internal::ScopedFieldCollision bullet(internal::FieldCollision::kBulletCompound);
          all = Evaluate(robot, field, episode, policy, seed, &cache);
        }
        EXPECT_TRUE(SameBits(near, all)) << "density " << density << ", seed " << seed << ": "
                                         << near.distance_m << " m against " << all.distance_m << " m";
        touched += near.obstacles_touched;
      }
    }
  }
  // Meaningful only if bodies met obstacles: many, over the 12 evaluations.
  EXPECT_GE(touched, 20);
}

// A ground slope (condition.slope_deg): a passive robot (every cable held at its settle rest length) stays
// on its base face on a slope gentler than the icosahedron's tipping angle (20.9 degrees for the regular
// one: atan(face inradius / solid inradius); this soft one tips between 19 and 20), and on a steeper one
// tips over and rolls downhill, away from slope_direction_rad; a slope of 0 is the flat ground bit for
// bit. (On any slope the resting robot also creeps downhill at about 3 cm/s whatever its friction, a
// limit of Bullet's contacts that docs/model.md states.)
TEST(EvaluateTest, APassiveRobotRestsOnAGentleSlopeAndRollsDownASteepOne) {
  const RobotSpec robot;
  Policy passive;
  for (CableSignal& c : passive.cables) c = {robot.settle_rest_length_m(), 0.0, 1.0, 0.0};
  const Episode episode = Short(10);
  const auto on = [&](double slope_deg, double direction_rad) {
    Condition condition;
    condition.slope_deg = slope_deg;
    condition.slope_direction_rad = direction_rad;
    return Evaluate(robot, condition, episode, passive, 1);
  };
  EXPECT_TRUE(SameBits(on(0.0, 1.0), Evaluate(robot, {}, episode, passive, 1)));
  for (const double direction_rad : {0.0, 2.0}) {
    const Evaluation gentle = on(15.0, direction_rad);
    ASSERT_TRUE(gentle.stable);
    EXPECT_EQ(gentle.face_changes, 0) << direction_rad;
    EXPECT_LT(gentle.rotation_rad, 0.05) << direction_rad;
    EXPECT_LT(gentle.distance_m, 1.0) << direction_rad;
    const Evaluation steep = on(25.0, direction_rad);
    ASSERT_TRUE(steep.stable);
    EXPECT_GE(steep.face_changes, 3) << direction_rad;
    // Downhill: the centre of mass ends far against the uphill direction (the robot settles near the
    // origin, at most a few cm from it).
    const double uphill_m =
        steep.final_com_m[0] * std::cos(direction_rad) + steep.final_com_m[1] * std::sin(direction_rad);
    EXPECT_LT(uphill_m, -20.0) << direction_rad;
  }
}

TEST(EvaluateTest, RandomGenomesInsideTheBoundsAreAllStable) {
  // 200 random policies over a 30 s episode, on two threads.
  const RobotSpec robot;
  const Episode episode{5.0, 30.0, 0.001};
  SettledCache cache;
  std::array<int, 2> unstable{};
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      for (int i = t; i < 200; i += 2) {
        const Evaluation e = Evaluate(robot, {}, episode, RandomPolicy(1000 + i), 1, &cache);
        if (!e.stable || !std::isfinite(e.distance_m)) ++unstable[t];
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(unstable[0] + unstable[1], 0);
}

TEST(EvaluateTest, AbsurdRobotIsReportedUnstableWithZeroFitness) {
  auto robot = RobotFromJson({{"stiffness_N_per_m", 1e9}});
  ASSERT_TRUE(robot.ok());
  const Evaluation e = Evaluate(*robot, {}, Short(2), RandomPolicy(1), 1);
  EXPECT_FALSE(e.stable);
  EXPECT_EQ(e.distance_m, 0.0);
  EXPECT_FALSE(std::isnan(e.energy_J));
}

TEST(EvaluateTest, SamePolicyAndSeedGiveIdenticalResultsAlsoOnTwoThreads) {
  const RobotSpec robot;
  Condition noisy;
  noisy.noise = 0.05;
  noisy.start_jitter_m = 0.1;
  const Policy p1 = RandomPolicy(21), p2 = RandomPolicy(22);
  const Evaluation serial1 = Evaluate(robot, noisy, Short(), p1, 5);
  const Evaluation serial2 = Evaluate(robot, noisy, Short(), p2, 6);
  EXPECT_TRUE(SameBits(serial1, Evaluate(robot, noisy, Short(), p1, 5)));
  Evaluation parallel1, parallel2;
  SettledCache cache;
  std::thread a([&] { parallel1 = Evaluate(robot, noisy, Short(), p1, 5, &cache); });
  std::thread b([&] { parallel2 = Evaluate(robot, noisy, Short(), p2, 6, &cache); });
  a.join();
  b.join();
  EXPECT_TRUE(SameBits(serial1, parallel1));
  EXPECT_TRUE(SameBits(serial2, parallel2));
}

TEST(EvaluateTest, SettledStateReuseGivesTheSameResultAsSettlingAgain) {
  const RobotSpec robot;
  SettledCache cache;
  const Policy policy = RandomPolicy(7);
  const Evaluation fresh = Evaluate(robot, {}, Short(), policy, 1, nullptr);
  const Evaluation first = Evaluate(robot, {}, Short(), policy, 1, &cache);
  const Evaluation reused = Evaluate(robot, {}, Short(), policy, 1, &cache);
  EXPECT_EQ(cache.size(), 1u);
  EXPECT_TRUE(SameBits(fresh, first));
  EXPECT_TRUE(SameBits(fresh, reused));
  // Broken cables change what the robot settles into: a second entry.
  Condition broken;
  broken.broken_cables = {5};
  Evaluate(robot, broken, Short(), policy, 1, &cache);
  EXPECT_EQ(cache.size(), 2u);
}

TEST(EvaluateTest, TheSettledCacheForgetsItsOldestStatesBeyondItsCapacity) {
  SettledCache cache(2);
  auto state = std::make_shared<const SettledState>();
  cache.Insert("a", state);
  cache.Insert("b", state);
  cache.Insert("b", state);  // already there: nothing changes
  EXPECT_EQ(cache.size(), 2u);
  cache.Insert("c", state);  // "a" is the oldest
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(cache.Find("a"), nullptr);
  EXPECT_NE(cache.Find("b"), nullptr);
  EXPECT_NE(cache.Find("c"), nullptr);

  // Under start jitter each seed has its own state; one forgotten is settled again, to the same bits.
  const RobotSpec robot;
  Condition jitter;
  jitter.start_jitter_m = 0.1;
  const Policy policy = RandomPolicy(7);
  SettledCache small(1);
  const Evaluation first = Evaluate(robot, jitter, Short(), policy, 1, &small);
  Evaluate(robot, jitter, Short(), policy, 2, &small);
  EXPECT_EQ(small.size(), 1u);
  EXPECT_TRUE(SameBits(first, Evaluate(robot, jitter, Short(), policy, 1, &small)));
}

TEST(EvaluateTest, StartJitterPerturbsTheDropPerSeed) {
  const RobotSpec robot;
  Condition jitter;
  jitter.start_jitter_m = 0.2;
  const Policy policy = RandomPolicy(7);
  const Evaluation a = Evaluate(robot, jitter, Short(), policy, 1);
  EXPECT_TRUE(SameBits(a, Evaluate(robot, jitter, Short(), policy, 1)));
  EXPECT_NE(a.final_com_m, Evaluate(robot, jitter, Short(), policy, 2).final_com_m);
  EXPECT_TRUE(a.stable);
}

// The yaw of start jitter: the full turn by default, none at start_yaw_jitter_rad 0 (each rod's centre, the
// mean of its two jittered ends, then stays within start_jitter_m of its placed one, horizontally), and at
// most the half-width between.
TEST(EvaluateTest, StartYawJitterBoundsTheTurnOfTheDrop) {
  const RobotSpec robot;
  const NodePositions placed = PlacedNodePositions(robot);
  const auto centre = [](const auto& nodes, int r, int k) {
    return (nodes[2 * r][k] + nodes[2 * r + 1][k]) / 2;
  };
  // The largest horizontal displacement of a rod's centre at the drop.
  const auto largest_shift_m = [&](const Condition& condition, uint64_t seed) {
    const Trajectory t = RecordTrajectory(robot, condition, Short(0.2), RandomPolicy(7), seed, 30);
    double largest = 0;
    for (int r = 0; r < kNumRods; ++r)
      largest = std::max(largest, std::hypot(centre(t.frames.front().nodes, r, 0) - centre(placed, r, 0),
                                             centre(t.frames.front().nodes, r, 1) - centre(placed, r, 1)));
    return largest;
  };
  Condition jitter;
  jitter.start_jitter_m = 0.05;
  double full_turn_m = 0, none_m = 0, small_m = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    jitter.start_yaw_jitter_rad = std::numbers::pi;
    full_turn_m = std::max(full_turn_m, largest_shift_m(jitter, seed));
    jitter.start_yaw_jitter_rad = 0;
    none_m = std::max(none_m, largest_shift_m(jitter, seed));
    jitter.start_yaw_jitter_rad = 0.1;
    small_m = std::max(small_m, largest_shift_m(jitter, seed));
  }
  EXPECT_LE(none_m, 0.05 + 1e-9);
  // A turn by at most 0.1 rad moves a rod centre (within half a rod length of the axis) at most
  // 2 (L / 2) sin(0.05) more; the full turn moves some centre by far more.
  EXPECT_LE(small_m, 0.05 + robot.rod_length_m * std::sin(0.05));
  EXPECT_GT(full_turn_m, robot.rod_length_m / 8);
}

TEST(EvaluateTest, TrajectoryReplaysTheEvaluationFromDropToEnd) {
  const RobotSpec robot;
  const Episode episode = Short(3);
  const Policy policy = RandomPolicy(12);
  const Trajectory t = RecordTrajectory(robot, {}, episode, policy, 1, 30);
  // Frames at 30 fps from t = 0 to settle + duration inclusive.
  const size_t expected =
      static_cast<size_t>(std::floor((episode.settle_s + episode.duration_s) * 30 + 1e-9)) + 1;
  ASSERT_EQ(t.frames.size(), expected);
  EXPECT_EQ(t.frames.front().t_s, 0.0);
  for (size_t f = 1; f < t.frames.size(); ++f)
    EXPECT_NEAR(t.frames[f].t_s - t.frames[f - 1].t_s, 1.0 / 30, 1e-3);
  // Recording does not perturb the simulation.
  EXPECT_TRUE(SameBits(t.evaluation, Evaluate(robot, {}, episode, policy, 1)));
  // The last frame's payload is near the final centre of mass (the payload hangs inside the structure).
  EXPECT_LT(testing::Distance(t.frames.back().payload, t.evaluation.final_com_m), robot.rod_length_m / 2);
  const nlohmann::json j = ToJson(t);
  EXPECT_EQ(j["frames"][0]["nodes"].size(), static_cast<size_t>(kNumNodes));
  EXPECT_EQ(j["frames"][0]["rest_lengths_m"].size(), static_cast<size_t>(kNumCables));
  EXPECT_EQ(j["frames"].back()["tensions_N"].size(), static_cast<size_t>(kNumCables));
  // What a viewer needs besides the frames: the topology, the radii and the obstacles.
  EXPECT_EQ(j["layout"]["rods"].size(), static_cast<size_t>(kNumRods));
  EXPECT_EQ(j["layout"]["rods"][1], nlohmann::json({2, 3}));
  EXPECT_EQ(j["layout"]["cables"].size(), static_cast<size_t>(kNumCables));
  EXPECT_EQ(j["layout"]["cables"][0], nlohmann::json({0, 4}));
  EXPECT_EQ(j["layout"]["payload_cables"].size(), static_cast<size_t>(kNumPayloadCables));
  EXPECT_EQ(j["layout"]["rod_radius_m"], robot.rod_radius_m);
  EXPECT_EQ(j["layout"]["payload_radius_m"], robot.payload_radius_m);
  EXPECT_TRUE(j["obstacles"].empty());
  // With obstacles, the layout is the evaluation's own (the same seed's field).
  Condition field;
  field.obstacles = Obstacles{};
  const nlohmann::json with = ToJson(RecordTrajectory(robot, field, Short(1), policy, 4, 5));
  const auto placed = PlaceObstacles(*field.obstacles, robot.rod_length_m, Short(1), 4);
  ASSERT_EQ(with["obstacles"].size(), placed.size());
  EXPECT_EQ(with["obstacles"][0]["center_m"], nlohmann::json({placed[0].x_m, placed[0].y_m, 0.0}));
  EXPECT_EQ(with["obstacles"][0]["radius_m"], placed[0].radius_m);
}

TEST(EvaluateTest, HandcodedWaveRollsRatherThanSlides) {
  // How a good gait moves: rolling over faces turns the structure. A ball of radius R rolling a distance d
  // turns by d / R; with the structure's circumradius sqrt(5)/4 L ~ 5.6 m and its face inradius ~ 4.1 m as
  // the bounds of R, rotation must be within a factor 2 of d / 5 m, and the robot must change faces.
  const RobotSpec robot;
  const Episode episode = Short(20);
  SettledCache cache;
  const Evaluation e = Evaluate(robot, {}, episode, RollingPolicy(robot, episode, &cache), 1, &cache);
  ASSERT_GT(e.distance_m, 10.0);
  EXPECT_GT(e.rotation_rad, 0.5 * e.distance_m / 5.0);
  EXPECT_LT(e.rotation_rad, 2.0 * e.distance_m / 5.0 + 3.0);
  EXPECT_GE(e.face_changes, 2);
  EXPECT_LT(e.rod_axial_spin_rad_s, 5.0);
}

TEST(EvaluateTest, HeadingDisplacementAndTargetProgressFollowTheirClosedForms) {
  // The goal changes what is measured, never the physics: one episode of the rolling policy, measured
  // against several goals. Without a goal the heading displacement is the displacement along +x, dx;
  // along +y (heading pi / 2) it is dy. Then for any heading h it is dx cos h + dy sin h, and toward a
  // target D along h from the start the progress is D - |D (cos h, sin h) - (dx, dy)|.
  // Tolerance: the figures are a few roundings of numbers of tens of metres, 1e-9 m.
  constexpr double kTol_m = 1e-9;
  const RobotSpec robot;
  const Episode episode = Short(12);
  SettledCache cache;
  const Policy policy = RollingPolicy(robot, episode, &cache);
  const Evaluation none = Evaluate(robot, {}, episode, policy, 1, &cache);
  ASSERT_GT(none.distance_m, 5.0);
  EXPECT_EQ(none.goal_heading_rad, 0.0);
  EXPECT_EQ(none.target_progress_m, 0.0);
  const auto heading = [&](double h) {
    return Evaluate(robot, {}, episode, policy, 1, &cache, {}, Goal{Goal::Kind::kHeading, h, {}});
  };
  const double dx = none.heading_displacement_m;
  const double dy = heading(std::numbers::pi / 2).heading_displacement_m;
  EXPECT_NEAR(std::hypot(dx, dy), none.distance_m, kTol_m);
  EXPECT_NEAR(heading(0.0).heading_displacement_m, dx, kTol_m);
  // The direction it rolled: its heading displacement is its distance, the opposite one minus it.
  const double rolled_rad = std::atan2(dy, dx);
  const Evaluation along = heading(rolled_rad);
  EXPECT_NEAR(along.heading_displacement_m, none.distance_m, kTol_m);
  EXPECT_EQ(along.goal_heading_rad, rolled_rad);
  EXPECT_NEAR(heading(rolled_rad + std::numbers::pi).heading_displacement_m, -none.distance_m, kTol_m);
  for (double h : {0.4, 2.0, -1.3}) {
    const Evaluation e = heading(h);
    EXPECT_EQ(e.distance_m, none.distance_m);
    EXPECT_EQ(e.final_com_m, none.final_com_m);
    EXPECT_NEAR(e.heading_displacement_m, dx * std::cos(h) + dy * std::sin(h), kTol_m);
    // A target 10 m along h from the settled start (resolved there), and one given in the world frame.
    for (double D : {10.0, 100.0}) {
      base::Task task;
      task.kind = base::TaskKind::kTarget;
      task.heading_rad = h;
      task.target_distance_m = D;
      const Evaluation t = Evaluate(robot, {}, episode, policy, 1, &cache, {}, DrawGoal(task, 1));
      EXPECT_NEAR(t.target_progress_m, D - std::hypot(D * std::cos(h) - dx, D * std::sin(h) - dy), kTol_m);
      EXPECT_NEAR(t.heading_displacement_m, e.heading_displacement_m, kTol_m);
      EXPECT_LE(t.target_progress_m, none.distance_m + kTol_m);  // the triangle inequality
    }
  }
  // The fitness of each task is its figure.
  base::Task task;
  EXPECT_EQ(TaskFitness_m(task, along), along.distance_m);
  task.kind = base::TaskKind::kHeading;
  EXPECT_EQ(TaskFitness_m(task, along), along.heading_displacement_m);
  task.kind = base::TaskKind::kTarget;
  EXPECT_EQ(TaskFitness_m(task, along), along.target_progress_m);
}

TEST(EvaluateTest, HandcodedWavesOfSeveralDirectionsScoreTheirDistanceAlongTheirRollingHeading) {
  // A hand-coded wave of direction d rolls along a world heading b of its own (d is in the placed robot's
  // frame, DESIGN.md §8): b = atan2(dy, dx) from its displacements along +x and +y. Toward b its heading
  // displacement is its distance, toward b + pi minus it (to 1e-9 m: a few roundings of tens of metres);
  // the trajectory recorder measures the same as the evaluation.
  constexpr double kTol_m = 1e-9;
  const RobotSpec robot;
  const Episode episode = Short(12);
  SettledCache cache;
  for (double d : {0.0, 2.0 * std::numbers::pi / 3, -std::numbers::pi / 2}) {
    const Policy policy = HandcodedPolicy(robot, 4.0, d);
    const auto along = [&](double h) {
      return Evaluate(robot, {}, episode, policy, 1, &cache, {}, Goal{Goal::Kind::kHeading, h, {}});
    };
    const Evaluation x = along(0.0), y = along(std::numbers::pi / 2);
    ASSERT_GT(x.distance_m, 5.0) << d;
    const double b = std::atan2(y.heading_displacement_m, x.heading_displacement_m);
    const Evaluation forward = along(b);
    EXPECT_NEAR(forward.heading_displacement_m, forward.distance_m, kTol_m) << d;
    EXPECT_NEAR(along(b + std::numbers::pi).heading_displacement_m, -forward.distance_m, kTol_m) << d;
    const Trajectory t =
        RecordTrajectory(robot, {}, episode, policy, 1, 5, {}, Goal{Goal::Kind::kHeading, b, {}});
    EXPECT_TRUE(SameBits(t.evaluation, forward));
  }
}

}  // namespace
}  // namespace sim
