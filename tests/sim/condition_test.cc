#include "sim/condition.h"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>
#include <utility>
#include <vector>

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
  Condition defaults;
  defaults.obstacles = Obstacles{};
  EXPECT_EQ(ToJson(*obstacles), ToJson(defaults));
}

TEST(ConditionTest, ObjectFormFillsDefaultsAndRoundTrips) {
  auto c = ConditionFromJson(
      {{"noise", 0.2},
       {"obstacles",
        {{"density_per_100m2", 2}, {"radius_min_m", 1}, {"radius_max_m", 2}, {"layout_seed", 3}}}});
  ASSERT_TRUE(c.ok()) << c.error().field << ": " << c.error().message;
  EXPECT_EQ(c->max_speed_m_s, 5.0);
  EXPECT_EQ(c->obstacles->radius_max_m, 2.0);
  EXPECT_EQ(c->obstacles->layout_seed, 3u);
  EXPECT_FALSE(c->obstacles->extent_m.has_value());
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
      {{{"obstacles", {{"density_per_100m2", -3}}}}, "condition.obstacles.density_per_100m2"},
      {{{"obstacles", {{"radius_min_m", 2}, {"radius_max_m", 1}}}}, "condition.obstacles.radius_max_m"},
      {{{"obstacles", {{"count", 30}}}}, "condition.obstacles.count"},
      {{{"obstacles", {{"extent_m", 1e4}, {"density_per_100m2", 100}}}},
       "condition.obstacles.density_per_100m2"},
      {{{"gravity", 1}}, "condition.gravity"},
  };
  for (const auto& [input, field] : cases) {
    auto c = ConditionFromJson(input);
    ASSERT_FALSE(c.ok()) << input.dump();
    EXPECT_EQ(c.error().field, field) << input.dump();
  }
}

TEST(ConditionTest, TheDeclaredFieldsReportEveryBadFieldInBaseWording) {
  base::FieldErrors errors;
  ConditionFields().Read(
      nlohmann::json::parse(R"({"noise": 11, "broken_cables": [1, 24], "max_speed_m_s": "x",
                                                   "obstacles": {"radius_min_m": 0}, "wind": 1})"),
      "condition", errors);
  std::vector<std::pair<std::string, std::string>> got;
  for (const auto& e : errors.list()) got.emplace_back(e.field, e.message);
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"condition.noise", "must be in [0, 10], got 11"},
      {"condition.broken_cables[1]", "must be in [0, 23], got 24"},
      {"condition.obstacles.radius_min_m", "must be in [0.01, 100], got 0"},
      {"condition.max_speed_m_s", "must be a number"},
      {"condition.wind",
       "is not a known field; known: noise, broken_cables, start_jitter_m, start_yaw_jitter_rad, obstacles, "
       "max_speed_m_s, "
       "max_acceleration_m_s2, slope_deg, slope_direction_rad, start_face, sensors, terrain"},
  };
  EXPECT_EQ(got, expected);
  // "default" obstacles and null obstacles.
  auto c = ConditionFromJson({{"obstacles", "default"}});
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->obstacles.has_value());
  EXPECT_FALSE(ConditionFromJson({{"obstacles", "some"}}).ok());
  EXPECT_FALSE(ConditionFromJson({{"obstacles", nullptr}})->obstacles.has_value());
}

// The object form a schema describes, through its alternatives (a shorthand's oneOf, null); null if none.
const nlohmann::json* ObjectForm(const nlohmann::json& schema) {
  if (schema.contains("properties")) return &schema;
  if (!schema.contains("oneOf")) return nullptr;
  for (const nlohmann::json& alternative : schema["oneOf"]) {
    if (const nlohmann::json* object = ObjectForm(alternative)) return object;
  }
  return nullptr;
}

// A condition's text (the dashboard's) comes from the declarations alone, so a field added without
// saying what the text shows of it would silently be left out: every field declares it, each "{key}"
// names a key there is, and the schema lists the summaries in the order declared.
TEST(ConditionTest, EveryFieldDeclaresWhatTheConditionTextShowsOfIt) {
  const nlohmann::json schema = ConditionFields().Schema();
  const nlohmann::json* object = ObjectForm(schema);
  ASSERT_NE(object, nullptr);
  const nlohmann::json& properties = object->at("properties");
  nlohmann::json shown = nlohmann::json::array();
  const std::regex placeholder(R"(\{([^{}]*)\})");
  for (const std::string& name : ConditionFields().Names()) {
    const nlohmann::json& field = properties.at(name);
    ASSERT_TRUE(field.contains("x-summary") && field["x-summary"].is_string())
        << "condition." << name << " declares no Summary (\"\" when the text does not show it)";
    const std::string text = field["x-summary"].get<std::string>();
    if (!text.empty()) shown.push_back(name);
    const nlohmann::json* own = ObjectForm(field);
    for (std::sregex_iterator m(text.begin(), text.end(), placeholder), end; m != end; ++m) {
      const std::string key = (*m)[1];
      if (key.empty()) continue;
      EXPECT_TRUE(own ? own->at("properties").contains(key) : properties.contains(key))
          << "condition." << name << "'s summary \"" << text << "\" names no key " << key;
    }
  }
  EXPECT_EQ(object->at("x-summary-order"), shown);
}

TEST(ConditionTest, DefaultObstaclesCoverAFewPercentOfTheReachableGround) {
  const Obstacles o;
  const Episode episode;
  const double extent_m = ObstacleExtent_m(o, 10.0, episode);
  // Reach: 5 m/s x 60 s + one 10 m rod + the largest radius 1.5 m.
  EXPECT_DOUBLE_EQ(extent_m, 5.0 * 60 + 10 + 1.5);
  const auto field = PlaceObstacles(o, 10.0, episode, 1);
  ASSERT_EQ(static_cast<int>(field.size()), ObstacleCount(o, extent_m));
  // Expected cover: density x E[pi r^2] / 100 with r uniform in [a, b]: E[r^2] = (b^3 - a^3) / (3 (b - a))
  // = 1.0833 m^2 for [0.5, 1.5], so 1.2 x pi x 1.0833 / 100 = 4.08 %.
  const double a = o.radius_min_m, b = o.radius_max_m;
  const double mean_area_m2 = M_PI * (b * b * b - a * a * a) / (3 * (b - a));
  const double expected = o.density_per_100m2 * mean_area_m2 / 100;
  EXPECT_GT(expected, 0.03);
  EXPECT_LT(expected, 0.05);
  // Realised: the footprint area over the area of the disc outside the clearance. The sum of N = 3656
  // i.i.d. areas pi r^2 has a relative standard deviation sd(r^2) / (E[r^2] sqrt(N)) = 0.58 / 1.08 / 60.5
  // = 0.9 % (E[r^4] = (b^5 - a^5) / (5 (b - a)) = 1.5125 m^4, var(r^2) = 1.5125 - 1.0833^2 = 0.339 m^4);
  // the tolerance of 4 % is 4.5 sd.
  double area_m2 = 0;
  for (const Obstacle& obstacle : field) area_m2 += M_PI * obstacle.radius_m * obstacle.radius_m;
  const double cover = area_m2 / (M_PI * (extent_m * extent_m - o.clearance_m * o.clearance_m));
  EXPECT_NEAR(cover, expected, 0.04 * expected) << "cover " << cover;
}

TEST(ConditionTest, ObstaclesAreLaidOutPerSeedInsideTheReachAndClearOfTheStart) {
  const Obstacles o;
  const Episode episode;
  const double extent_m = ObstacleExtent_m(o, 10.0, episode);
  const auto a = PlaceObstacles(o, 10.0, episode, 1), b = PlaceObstacles(o, 10.0, episode, 1);
  const auto other = PlaceObstacles(o, 10.0, episode, 2);
  ASSERT_EQ(a.size(), other.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x_m, b[i].x_m);
    EXPECT_EQ(a[i].y_m, b[i].y_m);
    EXPECT_EQ(a[i].radius_m, b[i].radius_m);
    EXPECT_GE(std::hypot(a[i].x_m, a[i].y_m) - a[i].radius_m, o.clearance_m);
    EXPECT_LE(std::hypot(a[i].x_m, a[i].y_m), extent_m);
    EXPECT_GE(a[i].radius_m, o.radius_min_m);
    EXPECT_LE(a[i].radius_m, o.radius_max_m);
  }
  // Another evaluation seed gives another layout; a fixed layout_seed gives one layout for every seed.
  EXPECT_NE(a[0].x_m, other[0].x_m);
  Obstacles fixed = o;
  fixed.layout_seed = 7;
  const auto f1 = PlaceObstacles(fixed, 10.0, episode, 1), f2 = PlaceObstacles(fixed, 10.0, episode, 2);
  ASSERT_EQ(f1.size(), f2.size());
  for (size_t i = 0; i < f1.size(); ++i) {
    EXPECT_EQ(f1[i].x_m, f2[i].x_m);
    EXPECT_EQ(f1[i].radius_m, f2[i].radius_m);
  }
}

TEST(ConditionTest, ObstacleFieldIsBoundedForLongEpisodes) {
  const Obstacles o;
  const Episode hour{5.0, 3600.0, 0.001};
  const auto field = PlaceObstacles(o, 10.0, hour, 1);
  EXPECT_EQ(static_cast<int>(field.size()), kMaxObstacles);
  EXPECT_LT(ObstacleExtent_m(o, 10.0, hour), 5.0 * 3600);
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
