#include "sim/condition.h"

#include <gtest/gtest.h>

#include <cmath>

namespace sim {
namespace {

TEST(ConditionTest, ShorthandsParse) {
  auto nominal = ConditionFromJson("nominal");
  ASSERT_TRUE(nominal.ok());
  EXPECT_EQ(ToJson(*nominal), ToJson(Condition{}));
  auto noise = ConditionFromJson("noise:0.1");
  ASSERT_TRUE(noise.ok());
  EXPECT_EQ(noise->noise, 0.1);
  auto broken = ConditionFromJson("broken:3");
  ASSERT_TRUE(broken.ok());
  EXPECT_EQ(broken->broken_cables, std::vector<int>{3});
  auto two = ConditionFromJson("broken:3,17");
  ASSERT_TRUE(two.ok());
  EXPECT_EQ(two->broken_cables, (std::vector<int>{3, 17}));
  auto obstacles = ConditionFromJson("obstacles");
  ASSERT_TRUE(obstacles.ok());
  ASSERT_TRUE(obstacles->obstacles.has_value());
  EXPECT_EQ(obstacles->obstacles->count, 30);
}

TEST(ConditionTest, ObjectFormFillsDefaultsAndRoundTrips) {
  auto c = ConditionFromJson(
      {{"noise", 0.2}, {"obstacles", {{"count", 5}, {"radius_m", {1, 2}}, {"area_m", 50}, {"seed", 3}}}});
  ASSERT_TRUE(c.ok()) << c.error().field << ": " << c.error().message;
  EXPECT_EQ(c->max_speed_m_s, 5.0);
  EXPECT_EQ(c->obstacles->radius_max_m, 2.0);
  auto again = ConditionFromJson(ToJson(*c));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(ToJson(*again), ToJson(*c));
}

TEST(ConditionTest, BadConditionsNameTheField) {
  const std::vector<std::pair<nlohmann::json, std::string>> cases = {
      {"wind", "condition"},
      {"noise:abc", "condition"},
      {"broken:24", "condition"},
      {{{"noise", -1}}, "condition.noise"},
      {{{"noise", "high"}}, "condition.noise"},
      {{{"broken_cables", {1, 99}}}, "condition.broken_cables[1]"},
      {{{"obstacles", {{"count", -3}}}}, "condition.obstacles.count"},
      {{{"obstacles", {{"radius_m", {2, 1}}}}}, "condition.obstacles.radius_m"},
      {{{"gravity", 1}}, "condition.gravity"},
  };
  for (const auto& [input, field] : cases) {
    auto c = ConditionFromJson(input);
    ASSERT_FALSE(c.ok()) << input.dump();
    EXPECT_EQ(c.error().field, field) << input.dump();
  }
}

TEST(ConditionTest, ObstaclesAreDeterministicAndKeepClearOfTheStart) {
  const Obstacles o;
  const auto a = PlaceObstacles(o), b = PlaceObstacles(o);
  ASSERT_EQ(a.size(), 30u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x_m, b[i].x_m);
    EXPECT_EQ(a[i].y_m, b[i].y_m);
    EXPECT_EQ(a[i].radius_m, b[i].radius_m);
    EXPECT_GE(std::hypot(a[i].x_m, a[i].y_m) - a[i].radius_m, o.clearance_m);
    EXPECT_LE(std::abs(a[i].x_m), o.area_m / 2);
    EXPECT_GE(a[i].radius_m, o.radius_min_m);
    EXPECT_LE(a[i].radius_m, o.radius_max_m);
  }
  Obstacles other = o;
  other.seed = 8;
  EXPECT_NE(PlaceObstacles(other)[0].x_m, a[0].x_m);
}

TEST(ConditionTest, EpisodeValidation) {
  auto e = EpisodeFromJson({{"duration_s", 10}});
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->duration_s, 10);
  EXPECT_EQ(e->settle_s, 5);
  auto bad = EpisodeFromJson({{"dt_s", 0.5}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().field, "episode.dt_s");
}

}  // namespace
}  // namespace sim
