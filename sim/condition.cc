#include "sim/condition.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "sim/json_fields.h"
#include "sim/rng.h"
#include "sim/robot.h"

namespace sim {

namespace {

// Stream of the evaluation seed for obstacle layouts (the noise and jitter streams are in evaluate.cc).
constexpr uint64_t kObstacleStream = 0x3c6ef372fe94f82bULL;
constexpr double kPi = 3.14159265358979323846;

}  // namespace

double ObstacleExtent_m(const Obstacles& o, double rod_length_m, const Episode& episode) {
  if (o.extent_m) return *o.extent_m;
  const double reach_m = kReachSpeed_m_s * episode.duration_s + rod_length_m + o.radius_max_m;
  if (o.density_per_100m2 <= 0) return reach_m;
  // The radius whose disc outside the clearance holds kMaxObstacles at this density.
  const double largest_m =
      std::sqrt(kMaxObstacles / (o.density_per_100m2 / 100.0) / kPi + o.clearance_m * o.clearance_m);
  return std::min(reach_m, largest_m);
}

int ObstacleCount(const Obstacles& o, double extent_m) {
  const double area_m2 = kPi * std::max(0.0, extent_m * extent_m - o.clearance_m * o.clearance_m);
  return static_cast<int>(std::lround(o.density_per_100m2 / 100.0 * area_m2));
}

std::vector<Obstacle> PlaceObstacles(const Obstacles& o, double rod_length_m, const Episode& episode,
                                     uint64_t evaluation_seed) {
  // Centres uniform over the disc (by rejection from its bounding square), radii uniform; any whose
  // surface comes within the clearance of the start (the origin, below the robot's centre of mass) is
  // drawn again. Bounded tries keep bad settings finite.
  const double extent_m = ObstacleExtent_m(o, rod_length_m, episode);
  const int count = ObstacleCount(o, extent_m);
  internal::Rng rng(o.layout_seed ? *o.layout_seed : evaluation_seed ^ kObstacleStream);
  std::vector<Obstacle> placed;
  placed.reserve(count);
  for (long tries = 0; static_cast<int>(placed.size()) < count && tries < 1000L * (count + 1); ++tries) {
    const double x = rng.Uniform(-extent_m, extent_m), y = rng.Uniform(-extent_m, extent_m);
    const double r = rng.Uniform(o.radius_min_m, o.radius_max_m);
    const double from_start_m = std::hypot(x, y);
    if (from_start_m > extent_m || from_start_m - r < o.clearance_m) continue;
    placed.push_back({x, y, r});
  }
  return placed;
}

nlohmann::json ToJson(const Condition& c) {
  nlohmann::json obstacles = nullptr;
  if (c.obstacles) {
    const Obstacles& o = *c.obstacles;
    obstacles = {{"density_per_100m2", o.density_per_100m2},
                 {"radius_min_m", o.radius_min_m},
                 {"radius_max_m", o.radius_max_m},
                 {"extent_m", o.extent_m ? nlohmann::json(*o.extent_m) : nlohmann::json(nullptr)},
                 {"layout_seed", o.layout_seed ? nlohmann::json(*o.layout_seed) : nlohmann::json(nullptr)},
                 {"clearance_m", o.clearance_m}};
  }
  return {{"noise", c.noise},
          {"broken_cables", c.broken_cables},
          {"obstacles", obstacles},
          {"max_speed_m_s", c.max_speed_m_s},
          {"start_jitter_m", c.start_jitter_m}};
}

namespace {

Result<Obstacles> ObstaclesFromJson(const nlohmann::json& j, const std::string& prefix) {
  Obstacles o;
  internal::FieldReader f(j, prefix);
  // At most 10 obstacles per m^2 (the radii would overlap long before), radii between 1 cm and 100 m.
  f.Number("density_per_100m2", &o.density_per_100m2, 0.0, 1000.0);
  f.Number("radius_min_m", &o.radius_min_m, 0.01, 100.0);
  f.Number("radius_max_m", &o.radius_max_m, 0.01, 100.0);
  if (const nlohmann::json* e = f.Raw("extent_m"); e && !e->is_null()) {
    double extent_m = 0;
    f.Number("extent_m", &extent_m, 1.0, 1e4);
    o.extent_m = extent_m;
  }
  if (const nlohmann::json* s = f.Raw("layout_seed"); s && !s->is_null()) {
    long long seed = 0;
    f.Integer("layout_seed", &seed, 0, (1LL << 62));
    o.layout_seed = static_cast<uint64_t>(seed);
  }
  f.Number("clearance_m", &o.clearance_m, 0.0, 1e4);
  if (!f.failed() && o.radius_min_m > o.radius_max_m) f.Fail("radius_max_m", "must be at least radius_min_m");
  if (auto error = f.Finish()) return *error;
  // Bound the number of bodies of one world (each is a static sphere in the broadphase).
  if (o.extent_m && ObstacleCount(o, *o.extent_m) > kMaxObstacles) {
    return InvalidField(prefix + ".density_per_100m2",
                        "with extent_m gives more than " + std::to_string(kMaxObstacles) + " obstacles");
  }
  return o;
}

Result<Condition> FromShorthand(const std::string& s, const std::string& prefix) {
  Condition c;
  const auto number_after = [&](size_t pos, double* out) {
    try {
      size_t used = 0;
      *out = std::stod(s.substr(pos), &used);
      return used == s.size() - pos && std::isfinite(*out);
    } catch (...) {
      return false;
    }
  };
  if (s == "nominal") return c;
  if (s == "obstacles") {
    c.obstacles = Obstacles{};
    return c;
  }
  if (s.rfind("noise:", 0) == 0) {
    if (!number_after(6, &c.noise) || c.noise < 0 || c.noise > 10) {
      return InvalidField(prefix, "\"noise:X\" needs X in [0, 10], got \"" + s + "\"");
    }
    return c;
  }
  if (s.rfind("broken:", 0) == 0) {
    size_t pos = 7;
    while (pos <= s.size()) {
      const size_t comma = std::min(s.find(',', pos), s.size());
      const std::string item = s.substr(pos, comma - pos);
      if (item.empty() || item.size() > 2 || item.find_first_not_of("0123456789") != std::string::npos ||
          std::stoi(item) >= kNumCables) {
        return InvalidField(prefix, "\"broken:I[,J...]\" needs cable indices in [0, 23], got \"" + s + "\"");
      }
      c.broken_cables.push_back(std::stoi(item));
      pos = comma + 1;
    }
    return c;
  }
  return InvalidField(prefix, "unknown condition \"" + s +
                                  "\"; use an object or one of \"nominal\", \"noise:X\", \"broken:I\", "
                                  "\"obstacles\"");
}

}  // namespace

Result<Condition> ConditionFromJson(const nlohmann::json& j, const std::string& prefix) {
  if (j.is_string()) return FromShorthand(j.get<std::string>(), prefix);
  if (j.is_null()) return Condition{};
  Condition c;
  internal::FieldReader f(j, prefix);
  f.Number("noise", &c.noise, 0.0, 10.0);
  f.Number("max_speed_m_s", &c.max_speed_m_s, 1e-3, 1000.0);
  f.Number("start_jitter_m", &c.start_jitter_m, 0.0, 5.0);
  if (const nlohmann::json* b = f.Raw("broken_cables")) {
    if (!b->is_array()) {
      f.Fail("broken_cables", "must be an array of cable indices");
    } else {
      for (size_t i = 0; i < b->size(); ++i) {
        const nlohmann::json& v = (*b)[i];
        if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() >= kNumCables) {
          f.Fail("broken_cables[" + std::to_string(i) + "]", "must be a cable index in [0, 23]");
          break;
        }
        c.broken_cables.push_back(v.get<int>());
      }
    }
  }
  if (const nlohmann::json* o = f.Raw("obstacles"); o && !o->is_null()) {
    Result<Obstacles> obstacles = o->is_string() && o->get<std::string>() == "default"
                                      ? Result<Obstacles>(Obstacles{})
                                      : ObstaclesFromJson(*o, f.Path("obstacles"));
    if (!obstacles) return obstacles.error();
    c.obstacles = *obstacles;
  }
  if (auto error = f.Finish()) return *error;
  return c;
}

nlohmann::json ToJson(const Episode& e) {
  return {{"settle_s", e.settle_s}, {"duration_s", e.duration_s}, {"dt_s", e.dt_s}};
}

Result<Episode> EpisodeFromJson(const nlohmann::json& j, const std::string& prefix) {
  if (j.is_null()) return Episode{};
  Episode e;
  internal::FieldReader f(j, prefix);
  // Limits: one episode is at most an hour of simulated time, and a step is between 10 us and 10 ms.
  f.Number("settle_s", &e.settle_s, 0.0, 600.0);
  f.Number("duration_s", &e.duration_s, 0.0, 3600.0);
  f.Number("dt_s", &e.dt_s, 1e-5, 0.01);
  if (auto error = f.Finish()) return *error;
  return e;
}

}  // namespace sim
