// Test conditions of DESIGN.md §7: actuation noise, broken cables, half-sphere obstacles, motor speed,
// start jitter.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sim/error.h"

namespace sim {

// Static half spheres (spheres centred on the ground plane), placed uniformly in a square of side
// `area_m` centred on the start, none within `clearance_m` of the start.
struct Obstacles {
  int count = 30;
  double radius_min_m = 0.5;
  double radius_max_m = 1.5;
  double area_m = 200.0;
  uint64_t seed = 7;
  double clearance_m = 8.0;
};

struct Obstacle {
  double x_m, y_m, radius_m;
};

struct Condition {
  double noise = 0.0;                  // [-] standard deviation of y noise, as a fraction of A_i
  std::vector<int> broken_cables;      // actuated cable indices removed from the robot
  std::optional<Obstacles> obstacles;  // none by default
  double max_speed_m_s = 5.0;          // motor speed limit of rest-length change
  double start_jitter_m = 0.0;         // per-evaluation perturbation of the drop
};

// Obstacle layout for a condition: deterministic in `obstacles.seed`, independent of evaluation seeds.
std::vector<Obstacle> PlaceObstacles(const Obstacles& obstacles);

// JSON object with every field (obstacles as null or an object with "radius_m": [min, max]).
nlohmann::json ToJson(const Condition& condition);
// Accepts the object form (missing keys default) or the shorthands "nominal", "noise:X", "broken:I[,J..]",
// "obstacles". Errors name `prefix.key`.
Result<Condition> ConditionFromJson(const nlohmann::json& j, const std::string& prefix = "condition");

// Episode timing of DESIGN.md §6.
struct Episode {
  double settle_s = 5.0;
  double duration_s = 60.0;
  double dt_s = 0.001;
};

nlohmann::json ToJson(const Episode& episode);
Result<Episode> EpisodeFromJson(const nlohmann::json& j, const std::string& prefix = "episode");

}  // namespace sim
