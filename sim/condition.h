// Test conditions of DESIGN.md §7: actuation noise, broken cables, half-sphere obstacles, motor speed,
// start jitter, slope, rough terrain.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "sim/error.h"
#include "sim/field_effect.h"
#include "sim/sensors.h"
#include "sim/terrain.h"

namespace sim {

// A field of static half spheres (spheres centred on the ground plane, DESIGN.md §7): `density_per_100m2`
// obstacles per 100 m^2 with radii uniform in [radius_min_m, radius_max_m], centres uniform over the disc
// of radius `extent_m` around the start (by default the reach radius, ObstacleExtent_m), none whose
// surface comes within `clearance_m` of the start. Each evaluation lays the field out afresh from its own
// seed unless `layout_seed` fixes one layout. The defaults cover density x E[pi r^2] / 100 =
// 1.2 x 3.40 / 100 = 4.1 % of the ground (E[r^2] = (1.5^3 - 0.5^3) / (3 x 1.0) = 1.083 m^2).
struct Obstacles {
  double density_per_100m2 = 1.2;
  double radius_min_m = 0.5;
  double radius_max_m = 1.5;
  std::optional<double> extent_m;       // placement radius; default: the reach radius of the episode
  std::optional<uint64_t> layout_seed;  // one fixed layout; default: each evaluation's seed
  double clearance_m = 8.0;
};

// The highest mean horizontal speed the reach radius allows for: the fastest gait found so far, a
// hand-coded grid search with end-cap anchors, averaged 3.1 m/s (187 m in 60 s) and 4.3 m/s once among
// obstacles that kicked it on; 5 m/s bounds it.
inline constexpr double kReachSpeed_m_s = 5.0;

// The most obstacles one world holds (each a static sphere in the broadphase). An explicit extent_m that
// would need more is refused; a derived reach radius that would need more (episodes over 143 s at the
// default density) is shrunk to the radius that holds this many.
inline constexpr int kMaxObstacles = 20000;

// The largest start jitter of a condition (and of a job's test perturbation) [m].
inline constexpr double kMaxStartJitter_m = 5.0;

// One obstacle: a sphere of `radius_m` centred at (x_m, y_m, z_m); z_m is the terrain's height there (0
// without terrain).
struct Obstacle {
  double x_m, y_m, radius_m;
  double z_m = 0.0;
};

struct Condition {
  double noise = 0.0;                  // [-] standard deviation of y noise, as a fraction of A_i
  std::vector<int> broken_cables;      // actuated cable indices removed from the robot
  std::optional<Obstacles> obstacles;  // none by default
  double max_speed_m_s = 5.0;          // motor speed limit of rest-length change
  // Motor acceleration limit of rest-length change [m/s^2]; unset: none (the motor reaches any speed up
  // to max_speed_m_s in one step). With it the motor also brakes in time to stop at its target.
  std::optional<double> max_acceleration_m_s2;
  double start_jitter_m = 0.0;  // per-evaluation perturbation of the drop
  // The half-width of the seeded yaw turn that start jitter applies to the drop [rad]: uniform in
  // [-start_yaw_jitter_rad, start_yaw_jitter_rad]; pi (the default) is any heading, 0 keeps the placed
  // heading (a heading task tested under jitter then tests the heading it was trained for).
  double start_yaw_jitter_rad = std::numbers::pi;
  // A ground slope: the ground plane rises by slope_deg toward the horizontal direction
  // slope_direction_rad (from +x toward +y). Simulated in the incline's own frame: the ground stays the
  // plane z = 0 and gravity tilts (GravityDown), for the settle and the control alike.
  double slope_deg = 0.0;
  double slope_direction_rad = 0.0;
  // The closed cable triangle (kFaces 0..7) the robot is placed on, facing the ground.
  int start_face = 0;
  // The sensors' rate and noise (sim/sensors.h); null: SensorSpec's defaults (100 Hz, no noise).
  std::optional<SensorSpec> sensors;
  // Rough terrain (sim/terrain.h) in place of the flat ground plane, in the incline's frame; none by
  // default.
  std::optional<Terrain> terrain;
};

// The sensors of a condition: its block, or the defaults.
inline SensorSpec SensorsOf(const Condition& condition) { return condition.sensors.value_or(SensorSpec{}); }

// The most slope a condition may ask for: past it the robot slides or tips off any rest.
inline constexpr double kMaxSlope_deg = 60.0;

// The unit vector along gravity in the world frame: -z on flat ground; on a slope,
// -(sin(a) u + cos(a) z) for the slope angle a and the uphill direction u = (cos d, sin d, 0).
std::array<double, 3> GravityDown(const Condition& condition);

// The declared fields of the `obstacles` and `terrain` blocks (each also read from the string "default")
// and of the `condition` block (also read from the shorthands "nominal", "noise:X", "broken:I[,J..]",
// "obstacles", "terrain"):
// the one declaration behind their parsers, JSON, schemas and reference tables, and of what each field
// does to an evaluation (sim/field_effect.h: noise, start jitter and obstacles without a layout_seed are
// stochastic, and so is terrain without a layout_seed; broken cables, start jitter, slope and terrain
// change the settle).
const SimFields<Obstacles>& ObstaclesFields();
const SimFields<SensorSpec>& SensorFields();
const SimFields<Terrain>& TerrainFields();
const SimFields<Condition>& ConditionFields();

// JSON object with every field (obstacles as null or an object with every field of Obstacles; an unset
// extent_m or layout_seed as null).
nlohmann::json ToJson(const Condition& condition);
// Accepts null (the defaults), the object form (missing keys default) or a shorthand. The first error,
// naming `prefix.key` (ConditionFields().Read reports all of them). base::Limits::kStored decodes a stored
// block: the declared ranges are not applied (each *FromJson below alike).
Result<Condition> ConditionFromJson(const nlohmann::json& j, const std::string& prefix = "condition",
                                    base::Limits limits = base::Limits::kApply);

// Episode timing of DESIGN.md §6.
struct Episode {
  double settle_s = 5.0;
  double duration_s = 60.0;
  double dt_s = 0.001;
  // The start of control: over the first ramp_s the motors' target blends from the settled rest length
  // l_s to the policy's y(t) as l_s + w (y - l_s), w = (1 - cos(pi t / ramp_s)) / 2 (docs/model.md,
  // "Controller and motor"), so that no motor starts at its speed cap. Part of the controlled time.
  double ramp_s = 1.0;
};

// The declared fields of the `episode` block (settle_s and dt_s change the settle; none is stochastic).
const SimFields<Episode>& EpisodeFields();
nlohmann::json ToJson(const Episode& episode);
// Accepts null (the defaults) or the object form; the first error.
Result<Episode> EpisodeFromJson(const nlohmann::json& j, const std::string& prefix = "episode",
                                base::Limits limits = base::Limits::kApply);

// The radius around the start that the obstacle field covers: `extent_m` if set, else the reach radius
// kReachSpeed_m_s x duration_s plus one rod length (the robot's own extent, above its circumradius
// sqrt(5)/4 L) plus radius_max_m, 5 x 60 + 10 + 1.5 = 311.5 m by default, shrunk if need be so that
// the field holds at most kMaxObstacles.
double ObstacleExtent_m(const Obstacles& obstacles, double rod_length_m, const Episode& episode);

// The number of obstacles in a field: density x the area of the disc outside the clearance,
// round(density / 100 x pi (extent^2 - clearance^2)); 3656 by default.
int ObstacleCount(const Obstacles& obstacles, double extent_m);

// The obstacle layout of one evaluation: deterministic in `layout_seed` if set, else in
// `evaluation_seed` (a stream of its own, independent of noise and jitter draws).
std::vector<Obstacle> PlaceObstacles(const Obstacles& obstacles, double rod_length_m, const Episode& episode,
                                     uint64_t evaluation_seed);

}  // namespace sim
