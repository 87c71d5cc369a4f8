#include "sim/condition.h"

#include <cmath>
#include <string>

#include "sim/json_fields.h"
#include "sim/rng.h"
#include "sim/robot.h"

namespace sim {

std::vector<Obstacle> PlaceObstacles(const Obstacles& o) {
  // Uniform positions in the square, rejecting any whose surface comes within the clearance of the start
  // (the origin, where the robot's centre of mass is placed). Bounded tries keep bad settings finite.
  internal::Rng rng(o.seed);
  std::vector<Obstacle> placed;
  const double half = o.area_m / 2;
  for (int tries = 0; static_cast<int>(placed.size()) < o.count && tries < 1000 * (o.count + 1); ++tries) {
    const double x = rng.Uniform(-half, half), y = rng.Uniform(-half, half);
    const double r = rng.Uniform(o.radius_min_m, o.radius_max_m);
    if (std::hypot(x, y) - r < o.clearance_m) continue;
    placed.push_back({x, y, r});
  }
  return placed;
}

nlohmann::json ToJson(const Condition& c) {
  nlohmann::json obstacles = nullptr;
  if (c.obstacles) {
    const Obstacles& o = *c.obstacles;
    obstacles = {{"count", o.count},
                 {"radius_m", {o.radius_min_m, o.radius_max_m}},
                 {"area_m", o.area_m},
                 {"seed", o.seed},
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
  long long count = o.count, seed = static_cast<long long>(o.seed);
  f.Integer("count", &count, 0, 10000);
  if (const nlohmann::json* r = f.Raw("radius_m")) {
    if (r->is_number()) {
      f.Number("radius_m", &o.radius_min_m, 0.01, 100.0);
      o.radius_max_m = o.radius_min_m;
    } else if (r->is_array() && r->size() == 2 && (*r)[0].is_number() && (*r)[1].is_number()) {
      o.radius_min_m = (*r)[0].get<double>();
      o.radius_max_m = (*r)[1].get<double>();
      if (!(o.radius_min_m >= 0.01 && o.radius_min_m <= o.radius_max_m && o.radius_max_m <= 100.0)) {
        f.Fail("radius_m", "must be [min, max] with 0.01 <= min <= max <= 100");
      }
    } else {
      f.Fail("radius_m", "must be a number or [min, max]");
    }
  }
  f.Number("area_m", &o.area_m, 1.0, 1e5);
  f.Integer("seed", &seed, 0, (1LL << 62));
  f.Number("clearance_m", &o.clearance_m, 0.0, 1e4);
  if (auto error = f.Finish()) return *error;
  o.count = static_cast<int>(count);
  o.seed = static_cast<uint64_t>(seed);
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
