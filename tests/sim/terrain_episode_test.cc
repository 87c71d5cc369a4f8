// Episodes on rough terrain (condition.terrain): the height field's collision against Bullet's own, the
// drop and the rest on the terrain, determinism, terrain with obstacles and a slope, the trajectory's
// terrain.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "sim/evaluate.h"
#include "sim/terrain.h"
#include "sim/world.h"
#include "sim_test_util.h"

namespace sim {
namespace {

using testing::RandomGenome;
using testing::SameBits;

Episode Short(double duration_s) { return Episode{2.0, duration_s, 0.001}; }

Policy RandomPolicy(uint64_t seed, const RobotSpec& robot = {}) {
  internal::Rng rng(seed);
  return GenomeToPolicy(RandomGenome(rng), robot);
}

Policy Passive(const RobotSpec& robot) {
  Policy passive;
  for (CableSignal& c : passive.cables) c = {robot.settle_rest_length_m(), 0.0, 1.0, 0.0};
  return passive;
}

Condition OnTerrain(double amplitude_m = Terrain{}.amplitude_m, std::optional<uint64_t> layout_seed = {}) {
  Condition c;
  c.terrain = Terrain{};
  c.terrain->amplitude_m = amplitude_m;
  c.terrain->layout_seed = layout_seed;
  return c;
}

// The lowest clearance of the nodes' caps over the terrain: min over nodes of z - r - h(x, y).
double LowestClearance_m(const TerrainLayout& terrain, const Frame& frame, double rod_radius_m) {
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& p : frame.nodes)
    lowest = std::min(lowest, p[2] - rod_radius_m - TerrainHeight_m(terrain, p[0], p[1]));
  return lowest;
}

// TerrainCollisionAlgorithm skips only triangles that cannot touch a body (sim/terrain_collision.h):
// every evaluation equals, bit for bit, the one through Bullet's own convex-concave algorithm. Random
// gaits (which tumble over many cells) on two terrain draws, and a rough one with obstacles and a slope.
TEST(TerrainEpisodeTest, TheTerrainCollidesAsBulletsOwnAlgorithmDoes) {
  const RobotSpec robot;
  const Episode episode = Short(6);
  Condition all = OnTerrain(0.4);
  all.obstacles = Obstacles{};
  all.obstacles->density_per_100m2 = 30;
  all.obstacles->extent_m = 25;
  all.obstacles->clearance_m = 0;
  all.slope_deg = 8;
  for (const Condition& condition : {OnTerrain(), all}) {
    for (const uint64_t seed : {1, 2}) {
      const Policy policy = RandomPolicy(10 + seed);
      const Evaluation ours = Evaluate(robot, condition, episode, policy, seed);
      Evaluation bullet;
      {
        const internal::ScopedFieldCollision use(internal::FieldCollision::kBulletCompound);
        bullet = Evaluate(robot, condition, episode, policy, seed);
      }
      ASSERT_TRUE(ours.stable);
      EXPECT_TRUE(SameBits(ours, bullet))
          << "seed " << seed << ": " << ours.distance_m << " m against " << bullet.distance_m << " m";
    }
  }
}

// The drop lifts the robot so that its lowest cap is drop_height_m above the terrain under it; a passive
// robot then settles stably with its lowest cap on the terrain's surface. The physics sees the
// piecewise-linear surface of the grid, within (s^2 / 8) max|h''| <= (s^2 / 8) K p k^2 of h (s the cell,
// p each wave's peak), and a cap of radius r resting on ground of slope angle t has its centre
// r / cos(t) above the surface point below it; Bullet lets a resting contact sink by a few millimetres
// (kPenetration_m, as on flat ground).
TEST(TerrainEpisodeTest, APassiveRobotDropsOntoTheTerrainAndRestsOnIt) {
  constexpr double kPenetration_m = 0.02;
  // Resting, but for the creep of Bullet's resting friction contacts on sloped ground (docs/model.md,
  // "Slopes": about 3 cm/s whatever the friction; the terrain's local slopes make it creep alike, 3 to 5
  // cm/s over 20 s here), against the metres per second of a robot that tips over an edge (37 m in 10 s
  // on a 20 degree slope).
  constexpr double kRest_m_s = 0.1;
  const RobotSpec robot;
  Episode episode{5.0, 1.0, 0.001};
  for (const double amplitude_m : {0.2, 0.5}) {
    for (const uint64_t seed : {1, 2, 3}) {
      SCOPED_TRACE("amplitude " + std::to_string(amplitude_m) + ", seed " + std::to_string(seed));
      const Condition condition = OnTerrain(amplitude_m);
      const Trajectory t = RecordTrajectory(robot, condition, episode, Passive(robot), seed, 2);
      ASSERT_TRUE(t.terrain.has_value());
      ASSERT_TRUE(t.evaluation.stable);
      ASSERT_GE(t.frames.size(), 4u);
      EXPECT_NEAR(LowestClearance_m(*t.terrain, t.frames.front(), robot.rod_radius_m), robot.drop_height_m,
                  1e-12);

      const TerrainLayout& terrain = *t.terrain;
      const double k = 2 * 3.14159265358979323846 / condition.terrain->wavelength_m;
      const double interpolation_m =
          terrain.cell_m * terrain.cell_m / 8 * kTerrainWaves * terrain.peak_m * k * k;
      const Frame& last = t.frames.back();
      // The lowest cap: its clearance less the lift of its slope, r (1 / cos t - 1).
      double lowest = std::numeric_limits<double>::infinity();
      for (const auto& p : last.nodes) {
        const double d = 1e-4;
        const double gx =
            (TerrainHeight_m(terrain, p[0] + d, p[1]) - TerrainHeight_m(terrain, p[0] - d, p[1])) / (2 * d);
        const double gy =
            (TerrainHeight_m(terrain, p[0], p[1] + d) - TerrainHeight_m(terrain, p[0], p[1] - d)) / (2 * d);
        const double slope_lift_m = robot.rod_radius_m * (std::sqrt(1 + gx * gx + gy * gy) - 1);
        lowest =
            std::min(lowest, p[2] - robot.rod_radius_m - TerrainHeight_m(terrain, p[0], p[1]) - slope_lift_m);
      }
      EXPECT_LT(std::abs(lowest), interpolation_m + kPenetration_m) << lowest;
      // At rest on the default terrain (RMS slope a k = 0.16, 9 degrees, well below the 20 degrees at which
      // the robot tips on a plane; on the rougher one a robot may slide into a trough): over the last two
      // frames (0.5 s apart) the payload, the centre of the structure, moves slower than kRest_m_s, and no
      // face changed during control.
      if (amplitude_m > Terrain{}.amplitude_m) continue;
      const Frame& before = t.frames[t.frames.size() - 2];
      EXPECT_LT(testing::Distance(before.payload, last.payload), kRest_m_s * (last.t_s - before.t_s));
      EXPECT_EQ(t.evaluation.face_changes, 0);
    }
  }
}

// The touch measurements use the terrain's height: a passive robot resting on a long, high swell (a
// wavelength of 60 m, h(0, 0) above 0.8 m, more than the touch height r + 0.1 m, so that measured from
// z = 0 every rod end would be "airborne") is never airborne and changes no face.
TEST(TerrainEpisodeTest, TouchingIsMeasuredFromTheTerrain) {
  const RobotSpec robot;
  const Episode episode{3.0, 3.0, 0.001};
  uint64_t seed = 1;
  TerrainLayout layout;
  Condition swell = OnTerrain(1.0);
  swell.terrain->wavelength_m = 60;
  for (;; ++seed) {
    swell.terrain->layout_seed = seed;
    layout = LayTerrain(*swell.terrain, robot.rod_length_m, episode.duration_s, 0);
    if (TerrainHeight_m(layout, 0, 0) > 0.8) break;
  }
  const Evaluation e = Evaluate(robot, swell, episode, Passive(robot), 1);
  ASSERT_TRUE(e.stable);
  EXPECT_EQ(e.airborne_fraction, 0.0);
  EXPECT_EQ(e.face_changes, 0);
}

// The stability check's floor follows the terrain: a passive robot resting in a trough so deep (17 m) that
// its bodies are below the flat ground's sane floor (kSaneBelow_m = -10 m) is stable. The first such
// layout seed is found by search (a few thousand draws).
TEST(TerrainEpisodeTest, ARobotInADeepTroughIsStable) {
  const RobotSpec robot;
  const Episode episode{2.0, 1.0, 0.001};
  Condition deep = OnTerrain(5.0);
  deep.terrain->wavelength_m = 300;
  uint64_t seed = 1;
  for (;; ++seed) {
    deep.terrain->layout_seed = seed;
    if (TerrainHeight_m(LayTerrain(*deep.terrain, robot.rod_length_m, episode.duration_s, 0), 0, 0) < -17)
      break;
  }
  const Evaluation e = Evaluate(robot, deep, episode, Passive(robot), 1);
  EXPECT_TRUE(e.stable);
  EXPECT_LT(e.final_com_m[2], -12.0);
}

// On terrain an evaluation is a function of its spec and seed: the same twice, on two threads as on one,
// with the settle cache as without; another seed draws another terrain; a layout_seed fixes it.
TEST(TerrainEpisodeTest, EvaluationsOnTerrainAreDeterministic) {
  const RobotSpec robot;
  const Episode episode = Short(4);
  const Policy policy = RandomPolicy(21);
  const Condition terrain = OnTerrain();
  const Evaluation first = Evaluate(robot, terrain, episode, policy, 1);
  EXPECT_TRUE(SameBits(first, Evaluate(robot, terrain, episode, policy, 1)));
  Evaluation threaded[2];
  std::thread a([&] { threaded[0] = Evaluate(robot, terrain, episode, policy, 1); });
  std::thread b([&] { threaded[1] = Evaluate(robot, terrain, episode, policy, 2); });
  a.join();
  b.join();
  EXPECT_TRUE(SameBits(first, threaded[0]));
  EXPECT_TRUE(SameBits(threaded[1], Evaluate(robot, terrain, episode, policy, 2)));
  EXPECT_FALSE(SameBits(first, threaded[1]));
  SettledCache cache;
  EXPECT_TRUE(SameBits(first, Evaluate(robot, terrain, episode, policy, 1, &cache)));
  EXPECT_TRUE(SameBits(first, Evaluate(robot, terrain, episode, policy, 1, &cache)));
  EXPECT_TRUE(SameBits(threaded[1], Evaluate(robot, terrain, episode, policy, 2, &cache)));
  const Condition fixed = OnTerrain(Terrain{}.amplitude_m, 7);
  Evaluation one = Evaluate(robot, fixed, episode, policy, 1),
             two = Evaluate(robot, fixed, episode, policy, 2);
  one.seed = two.seed = 0;  // the only difference allowed
  EXPECT_TRUE(SameBits(one, two));
}

// Terrain, a dense obstacle field and a slope together: random gaits run stably; the obstacles sit on the
// terrain (their centres at its height), and the trajectory's terrain JSON gives back the heights.
TEST(TerrainEpisodeTest, TerrainObstaclesAndASlopeTogetherRunStably) {
  const RobotSpec robot;
  const Episode episode = Short(8);
  Condition condition = OnTerrain(0.4);
  condition.obstacles = Obstacles{};
  condition.obstacles->density_per_100m2 = 30;
  condition.obstacles->extent_m = 30;
  condition.obstacles->clearance_m = 2;
  condition.slope_deg = 10;
  condition.slope_direction_rad = 0.7;
  int touched = 0;
  for (const uint64_t seed : {1, 2, 3}) {
    const Evaluation e = Evaluate(robot, condition, episode, RandomPolicy(30 + seed), seed);
    EXPECT_TRUE(e.stable) << seed;
    touched += e.obstacles_touched;
  }
  EXPECT_GT(touched, 0);

  const Trajectory header = TrajectoryHeader(robot, condition, episode, 1, 10);
  ASSERT_TRUE(header.terrain.has_value());
  ASSERT_FALSE(header.obstacles.empty());
  for (const Obstacle& o : header.obstacles) EXPECT_EQ(o.z_m, TerrainHeight_m(*header.terrain, o.x_m, o.y_m));
  const nlohmann::json j = ToJson(header);
  ASSERT_TRUE(j["terrain"].is_object());
  ASSERT_EQ(j["terrain"]["waves"].size(), static_cast<size_t>(kTerrainWaves));
  const double x = 3.0, y = -2.0;
  double h = 0;
  for (const auto& w : j["terrain"]["waves"]) {
    h += std::cos(w["k_rad_per_m"][0].get<double>() * x + w["k_rad_per_m"][1].get<double>() * y +
                  w["phase_rad"].get<double>());
  }
  EXPECT_EQ(h * j["terrain"]["peak_m"].get<double>(), TerrainHeight_m(*header.terrain, x, y));
  EXPECT_EQ(j["obstacles"][0]["center_m"][2].get<double>(), header.obstacles[0].z_m);
  EXPECT_TRUE(ToJson(TrajectoryHeader(robot, {}, episode, 1, 10))["terrain"].is_null());
}

}  // namespace
}  // namespace sim
