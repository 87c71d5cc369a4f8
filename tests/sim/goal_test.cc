// An episode's goal (sim/goal.h): drawn deterministically per seed from its task, uniform over the
// task's headings, within its jitter; the direction it asks for in closed form.
#include "sim/goal.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <numbers>
#include <vector>

namespace sim {
namespace {

constexpr double kPi = std::numbers::pi;
// Headings are sums of a few doubles of magnitude <= 4 pi: within 1e-12 rad of their closed form.
constexpr double kAngleTol_rad = 1e-12;

base::Task HeadingTask(int goal_headings, double heading_rad = 0.0, double jitter_rad = 0.0) {
  base::Task task;
  task.kind = base::TaskKind::kHeading;
  task.goal_headings = goal_headings;
  task.heading_rad = heading_rad;
  task.heading_jitter_rad = jitter_rad;
  return task;
}

TEST(GoalTest, TheDistanceTaskHasNoGoalAndAsksForPlusX) {
  for (uint64_t seed : {0ull, 1ull, 12345ull}) {
    base::Task task;
    task.goal_headings = 8;  // not drawn: distance has no goal
    task.heading_jitter_rad = 1.0;
    const Goal goal = DrawGoal(task, seed);
    EXPECT_EQ(goal.kind, Goal::Kind::kNone);
    const auto d = GoalDirection(goal, 3.0, -4.0);
    EXPECT_EQ(d[0], 1.0);
    EXPECT_EQ(d[1], 0.0);
  }
  EXPECT_FALSE(base::GoalDrawnPerEpisode(base::Task{}));
}

TEST(GoalTest, TheSameTaskAndSeedDrawTheSameGoalBitForBit) {
  const base::Task task = HeadingTask(6, 0.3, 0.2);
  bool differs = false;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    const Goal a = DrawGoal(task, seed), b = DrawGoal(task, seed);
    EXPECT_EQ(std::bit_cast<uint64_t>(a.heading_rad), std::bit_cast<uint64_t>(b.heading_rad));
    differs = differs || a.heading_rad != DrawGoal(task, seed + 1).heading_rad;
  }
  EXPECT_TRUE(differs);
  EXPECT_TRUE(base::GoalDrawnPerEpisode(task));
}

TEST(GoalTest, OneHeadingWithoutJitterIsAlwaysTheGivenOne) {
  const base::Task task = HeadingTask(1, 1.25);
  EXPECT_FALSE(base::GoalDrawnPerEpisode(task));
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const Goal goal = DrawGoal(task, seed);
    EXPECT_EQ(goal.kind, Goal::Kind::kHeading);
    EXPECT_EQ(goal.heading_rad, 1.25);
  }
}

TEST(GoalTest, TheDrawnHeadingsAreUniformOverTheDeclaredOnes) {
  // n headings h0 + 2 pi k / n: every draw is one of them, and over N seeds the counts pass a chi-square
  // test of uniformity. With n = 8 (7 degrees of freedom) the 0.1 % critical value is 24.32: a fair
  // draw fails once in a thousand seeds sets, and this one is fixed.
  constexpr int n = 8;
  constexpr int kSeeds = 8000;
  constexpr double kChiSquare999 = 24.32;
  const double h0 = -0.7;
  std::vector<int> counts(n, 0);
  for (uint64_t seed = 0; seed < kSeeds; ++seed) {
    const double h = DrawGoal(HeadingTask(n, h0), seed).heading_rad;
    const double k = (h - h0) / (2 * kPi / n);
    const long rounded = std::lround(k);
    ASSERT_GE(rounded, 0);
    ASSERT_LT(rounded, n);
    ASSERT_NEAR(h, h0 + 2 * kPi * rounded / n, kAngleTol_rad);
    ++counts[rounded];
  }
  const double expected = static_cast<double>(kSeeds) / n;
  double chi_square = 0;
  for (int count : counts) chi_square += (count - expected) * (count - expected) / expected;
  EXPECT_LT(chi_square, kChiSquare999);
}

TEST(GoalTest, TheJitterStaysWithinItsWidthAndCoversBothSides) {
  const double jitter = 0.4;
  double lowest = 0, highest = 0;
  for (uint64_t seed = 0; seed < 2000; ++seed) {
    const double u = DrawGoal(HeadingTask(1, 2.0, jitter), seed).heading_rad - 2.0;
    ASSERT_GE(u, -jitter - kAngleTol_rad);
    ASSERT_LE(u, jitter + kAngleTol_rad);
    lowest = std::min(lowest, u);
    highest = std::max(highest, u);
  }
  // 2000 uniform draws: the extremes are within 1 % of the width of its ends (chance 2 x 0.99^2000).
  EXPECT_LT(lowest, -0.98 * jitter);
  EXPECT_GT(highest, 0.98 * jitter);
}

TEST(GoalTest, ATargetLiesItsDistanceAlongTheDrawnHeadingFromTheStart) {
  base::Task task = HeadingTask(4, 0.5);
  task.kind = base::TaskKind::kTarget;
  task.target_distance_m = 30.0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const Goal goal = DrawGoal(task, seed);
    ASSERT_EQ(goal.kind, Goal::Kind::kTarget);
    EXPECT_TRUE(goal.target_from_start);
    // The same heading as the heading task draws on this seed.
    EXPECT_EQ(goal.heading_rad, DrawGoal(HeadingTask(4, 0.5), seed).heading_rad);
    EXPECT_NEAR(goal.target_m[0], 30.0 * std::cos(goal.heading_rad), 1e-12);
    EXPECT_NEAR(goal.target_m[1], 30.0 * std::sin(goal.heading_rad), 1e-12);
    const Goal resolved = ResolveGoal(goal, 2.0, -3.0);
    EXPECT_FALSE(resolved.target_from_start);
    EXPECT_EQ(resolved.target_m[0], 2.0 + goal.target_m[0]);
    EXPECT_EQ(resolved.target_m[1], -3.0 + goal.target_m[1]);
    // Resolving twice changes nothing more.
    EXPECT_EQ(ResolveGoal(resolved, 5.0, 5.0).target_m, resolved.target_m);
  }
}

TEST(GoalTest, GoalDirectionFollowsItsClosedForms) {
  // A heading: (cos h, sin h) wherever the ball is.
  for (double h : {0.0, 1.0, -2.5, 3.0 * kPi / 2}) {
    const Goal goal{Goal::Kind::kHeading, h, {}};
    const auto d = GoalDirection(goal, 17.0, -5.0);
    EXPECT_EQ(d[0], std::cos(h));
    EXPECT_EQ(d[1], std::sin(h));
  }
  // A target at (3, 4) from the origin: (0.6, 0.8); from (3, 0): (0, 1); a unit vector.
  const Goal target{Goal::Kind::kTarget, 0.25, {3.0, 4.0}};
  auto d = GoalDirection(target, 0.0, 0.0);
  EXPECT_NEAR(d[0], 0.6, 1e-15);
  EXPECT_NEAR(d[1], 0.8, 1e-15);
  d = GoalDirection(target, 3.0, 0.0);
  EXPECT_NEAR(d[0], 0.0, 1e-15);
  EXPECT_NEAR(d[1], 1.0, 1e-15);
  d = GoalDirection(target, -10.0, 7.0);
  EXPECT_NEAR(std::hypot(d[0], d[1]), 1.0, 1e-15);
  EXPECT_NEAR(d[0], 13.0 / std::hypot(13.0, -3.0), 1e-15);
  // Within 1 mm of the target: its heading.
  d = GoalDirection(target, 3.0005, 4.0);
  EXPECT_EQ(d[0], std::cos(0.25));
  EXPECT_EQ(d[1], std::sin(0.25));
}

TEST(GoalTest, TheTaskBlockReadsItsDefaultsAndRefusesBadValuesByName) {
  base::FieldErrors errors;
  const base::Task task = base::TaskFields().Read(nlohmann::json::object(), "objective.task", errors);
  EXPECT_TRUE(errors.empty());
  EXPECT_EQ(task, base::Task{});
  EXPECT_EQ(base::TaskFields().Write(task).at("kind"), "distance");
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, nlohmann::json>>{{"kind", "north"},
                                                           {"goal_headings", 0},
                                                           {"goal_headings", 1.5},
                                                           {"heading_jitter_rad", -0.1},
                                                           {"target_distance_m", 0},
                                                           {"heading_rad", 100}}) {
    base::FieldErrors bad;
    base::TaskFields().Read({{key, value}}, "objective.task", bad);
    ASSERT_FALSE(bad.empty()) << key;
    EXPECT_EQ(bad.front().field, "objective.task." + key);
  }
  // The echo reads back as the same task.
  base::Task given = HeadingTask(3, 0.5, 0.1);
  given.kind = base::TaskKind::kTarget;
  base::FieldErrors none;
  EXPECT_EQ(base::TaskFields().Read(base::TaskFields().Write(given), "", none), given);
  EXPECT_TRUE(none.empty());
}

}  // namespace
}  // namespace sim
