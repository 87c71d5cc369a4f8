#include "sim/condition.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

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

namespace {

// The shorthands of a condition: "nominal", "obstacles", "noise:X", "broken:I[,J...]".
Condition FromShorthand(const std::string& s, const std::string& prefix, base::FieldErrors& errors) {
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
  if (s == "terrain") {
    c.terrain = Terrain{};
    return c;
  }
  if (s.rfind("noise:", 0) == 0) {
    if (!number_after(6, &c.noise) || c.noise < 0 || c.noise > 10) {
      errors.Add(prefix, "\"noise:X\" needs X in [0, 10], got \"" + s + "\"");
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
        errors.Add(prefix, "\"broken:I[,J...]\" needs cable indices in [0, 23], got \"" + s + "\"");
        return c;
      }
      c.broken_cables.push_back(std::stoi(item));
      pos = comma + 1;
    }
    return c;
  }
  errors.Add(prefix, "unknown condition \"" + s +
                         "\"; use an object or one of \"nominal\", \"noise:X\", \"broken:I\", \"obstacles\", "
                         "\"terrain\"");
  return c;
}

}  // namespace

const SimFields<Obstacles>& ObstaclesFields() {
  // At most 10 obstacles per m^2 (the radii would overlap long before), radii between 1 cm and 100 m.
  // The field exists only in the control phase (the robot settles on flat ground), so the settle depends
  // on none of its keys; a field laid out from each evaluation's seed is stochastic.
  using Effect = FieldEffect<Obstacles>;
  static const auto* fields =
      &(*new SimFields<Obstacles>(
            "A field of static half spheres centred on the ground (DESIGN.md §7); the string \"default\" "
            "means every default."))
           .Number("density_per_100m2", &Obstacles::density_per_100m2, 0.0, 1000.0, "1/(100 m^2)",
                   "obstacles per 100 m^2 of ground", Effect::Deterministic(Settle::kIndependent))
           .Number("radius_min_m", &Obstacles::radius_min_m, 0.01, 100.0, "m", "smallest sphere radius",
                   Effect::Deterministic(Settle::kIndependent))
           .Number("radius_max_m", &Obstacles::radius_max_m, 0.01, 100.0, "m",
                   "largest sphere radius, at least radius_min_m",
                   Effect::Deterministic(Settle::kIndependent))
           .OptionalNumber("extent_m", &Obstacles::extent_m, 1.0, 1e4, "m",
                           "radius of the disc the centres cover; null: the reach radius of the episode",
                           Effect::Deterministic(Settle::kIndependent))
           .OptionalInteger("layout_seed", &Obstacles::layout_seed, 0, int64_t{1} << 62, "",
                            "one fixed layout; null: each evaluation lays the field out from its own seed",
                            Effect::Stochastic(
                                Settle::kIndependent,
                                [](const Obstacles& o) { return !o.layout_seed && o.density_per_100m2 > 0; }))
           .Number("clearance_m", &Obstacles::clearance_m, 0.0, 1e4, "m",
                   "no sphere surface within this distance of the start",
                   Effect::Deterministic(Settle::kIndependent))
           .Shorthand(
               [](const std::string& s, const std::string& path, base::FieldErrors& errors) {
                 if (s != "default") errors.Add(path, "must be an object, null or \"default\"");
                 return Obstacles{};
               },
               {{"type", "string"}, {"enum", {"default"}}, {"description", "every default"}})
           .Check([](const Obstacles& o, const std::string& prefix, base::FieldErrors& errors) {
             if (o.radius_min_m > o.radius_max_m) {
               errors.Add(base::FieldPath(prefix, "radius_max_m"), "must be at least radius_min_m");
               return;
             }
             // Bound the number of bodies of one world (each is a static sphere in the broadphase).
             if (o.extent_m && ObstacleCount(o, *o.extent_m) > kMaxObstacles) {
               errors.Add(base::FieldPath(prefix, "density_per_100m2"),
                          "with extent_m gives more than " + std::to_string(kMaxObstacles) + " obstacles");
             }
           });
  return *fields;
}

const SimFields<SensorSpec>& SensorFields() {
  // Sensors are read during control (and in recorded trajectories); the settle reads none of them. Noise
  // is drawn from each evaluation's seed: stochastic where a controller family reads the channel (the
  // feedback map reads the orientation, the rate and the contacts; the cpg the contacts). The lengths,
  // tensions and the accelerometer are recorded but read by no family, so their noise changes no
  // evaluation (tests/sim/field_effect_test.cc holds each declaration to the simulation).
  using Effect = FieldEffect<SensorSpec>;
  const auto noisy = [](double SensorSpec::*member) {
    return Effect::Stochastic(Settle::kIndependent, [member](const SensorSpec& s) { return s.*member > 0; });
  };
  const auto recorded_only = [](double SensorSpec::*) { return Effect::Deterministic(Settle::kIndependent); };
  static const auto* fields =
      &(*new SimFields<SensorSpec>(
            "The sensors' rate and noise (docs/model.md, \"Sensing\"): rod-end contacts, cable lengths and "
            "tensions, the IMU and the base face."))
           .Number("rate_hz", &SensorSpec::rate_hz, 0.1, 1e5, "Hz",
                   "readings per second (at most one per physics step); closed-loop controllers see the "
                   "latest reading",
                   Effect::Deterministic(Settle::kIndependent))
           .Number("length_noise_m", &SensorSpec::length_noise_m, 0.0, 10.0, "m",
                   "standard deviation of each cable length reading",
                   recorded_only(&SensorSpec::length_noise_m))
           .Number("tension_noise_rel", &SensorSpec::tension_noise_rel, 0.0, 10.0, "",
                   "standard deviation of each tension reading, as a fraction of the tension",
                   recorded_only(&SensorSpec::tension_noise_rel))
           .Number("orientation_noise_rad", &SensorSpec::orientation_noise_rad, 0.0, 3.0, "rad",
                   "standard deviation of each axis of a random rotation of the IMU's orientation",
                   noisy(&SensorSpec::orientation_noise_rad))
           .Number("rate_noise_rad_s", &SensorSpec::rate_noise_rad_s, 0.0, 100.0, "rad/s",
                   "standard deviation of each gyro axis", noisy(&SensorSpec::rate_noise_rad_s))
           .Number("accel_noise_m_s2", &SensorSpec::accel_noise_m_s2, 0.0, 1000.0, "m/s^2",
                   "standard deviation of each accelerometer axis",
                   recorded_only(&SensorSpec::accel_noise_m_s2))
           .Number("contact_miss_probability", &SensorSpec::contact_miss_probability, 0.0, 1.0, "",
                   "chance that a touching rod end reads as not touching",
                   noisy(&SensorSpec::contact_miss_probability));
  return *fields;
}

const SimFields<Terrain>& TerrainFields() {
  // The robot settles on the terrain, so the settle depends on every key; a field drawn from each
  // evaluation's seed is stochastic (and so is the settle on it). Wavelengths from 1 m (four rod radii)
  // to 1 km, heights up to 5 m RMS.
  using Effect = FieldEffect<Terrain>;
  static const auto* fields =
      &(*new SimFields<Terrain>(
            "Rough terrain in place of the flat ground: a smooth random height field, a sum of plane waves "
            "of one wavelength (docs/model.md, \"Terrain\"); the string \"default\" means every default."))
           .Number("amplitude_m", &Terrain::amplitude_m, 0.0, 5.0, "m",
                   "RMS height of the terrain over a large area (each of the 16 waves peaks at "
                   "amplitude_m sqrt(2/16))",
                   Effect::Deterministic(Settle::kDepends))
           .Number("wavelength_m", &Terrain::wavelength_m, 1.0, 1000.0, "m",
                   "wavelength of every wave; the physics samples the field wavelength_m / 8 apart",
                   Effect::Deterministic(Settle::kDepends))
           .OptionalNumber("extent_m", &Terrain::extent_m, 1.0, 1e4, "m",
                           "half side of the square the terrain covers (past it there is no ground); null: "
                           "the reach radius of the episode",
                           Effect::Deterministic(Settle::kDepends))
           .OptionalInteger(
               "layout_seed", &Terrain::layout_seed, 0, int64_t{1} << 62, "",
               "one fixed terrain; null: each evaluation draws the terrain from its own seed",
               Effect::Stochastic(Settle::kDepends,
                                  [](const Terrain& t) { return !t.layout_seed && t.amplitude_m > 0; }))
           .Shorthand(
               [](const std::string& s, const std::string& path, base::FieldErrors& errors) {
                 if (s != "default") errors.Add(path, "must be an object, null or \"default\"");
                 return Terrain{};
               },
               {{"type", "string"}, {"enum", {"default"}}, {"description", "every default"}})
           .Check([](const Terrain& t, const std::string& prefix, base::FieldErrors& errors) {
             // Bound the memory of one height field.
             if (t.extent_m && TerrainSamplesPerSide(t, *t.extent_m) * TerrainSamplesPerSide(t, *t.extent_m) >
                                   kMaxTerrainSamples) {
               errors.Add(base::FieldPath(prefix, "extent_m"), "with this wavelength_m needs more than " +
                                                                   std::to_string(kMaxTerrainSamples) +
                                                                   " height samples");
             }
           });
  return *fields;
}

std::array<double, 3> GravityDown(const Condition& condition) {
  if (condition.slope_deg == 0.0) return {0.0, 0.0, -1.0};
  const double a = condition.slope_deg * std::numbers::pi / 180.0;
  const double d = condition.slope_direction_rad;
  return {-std::sin(a) * std::cos(d), -std::sin(a) * std::sin(d), -std::cos(a)};
}

const SimFields<Condition>& ConditionFields() {
  // Each field also declares what a condition's one-line summary (the dashboard's condition text) shows
  // of it while it is set, in the order declared ("noise 0.1, broken 3, jitter 0.05 m").
  using Effect = FieldEffect<Condition>;
  static const auto* fields =
      &(*new SimFields<Condition>(
            "The test condition (DESIGN.md §7); also the shorthands \"nominal\", \"noise:X\", "
            "\"broken:I[,J...]\", \"obstacles\" and \"terrain\"."))
           // Noise is drawn from each evaluation's seed during control only.
           .Number("noise", &Condition::noise, 0.0, 10.0, "",
                   "standard deviation of the rest-length noise, as a fraction of each cable's amplitude",
                   Effect::Stochastic(Settle::kIndependent, [](const Condition& c) { return c.noise > 0; }))
           .Summary("noise {}")
           .IntegerArray("broken_cables", &Condition::broken_cables, 0, kNumCables - 1, 0,
                         SimFields<Condition>::kUnbounded, "",
                         "indices of the actuated cables removed from the robot",
                         Effect::Deterministic(Settle::kDepends))
           .Summary("broken {}")
           // The drop is perturbed from each evaluation's seed before the settle.
           .Number(
               "start_jitter_m", &Condition::start_jitter_m, 0.0, kMaxStartJitter_m, "m",
               "per-evaluation perturbation of the drop position",
               Effect::Stochastic(Settle::kDepends, [](const Condition& c) { return c.start_jitter_m > 0; }))
           .Summary("jitter {} m")
           .Number("start_yaw_jitter_rad", &Condition::start_yaw_jitter_rad, 0.0, std::numbers::pi, "rad",
                   "half-width of the seeded yaw turn that start jitter applies (pi: any heading, 0: none)",
                   Effect::Stochastic(
                       Settle::kDepends,
                       [](const Condition& c) { return c.start_jitter_m > 0 && c.start_yaw_jitter_rad > 0; }))
           .Summary("yaw ±{} rad")
           .OptionalObject("obstacles", &Condition::obstacles, ObstaclesFields(),
                           "half-sphere obstacles; null: flat ground",
                           Effect::Block(&Condition::obstacles, ObstaclesFields()))
           .Summary("obstacles {density_per_100m2}/100 m²")
           .Number("max_speed_m_s", &Condition::max_speed_m_s, 1e-3, 1000.0, "m/s",
                   "motor speed limit of rest-length change", Effect::Deterministic(Settle::kIndependent))
           .Summary("")
           // The motor runs during control only.
           .OptionalNumber("max_acceleration_m_s2", &Condition::max_acceleration_m_s2, 1e-3, 1e6, "m/s^2",
                           "motor acceleration limit of rest-length change; null: none",
                           Effect::Deterministic(Settle::kIndependent))
           .Summary("")
           // The settle is on the slope too.
           .Number("slope_deg", &Condition::slope_deg, 0.0, kMaxSlope_deg, "deg",
                   "ground slope: the ground rises this much toward slope_direction_rad (0: flat)",
                   Effect::Deterministic(Settle::kDepends))
           .Summary("slope {}° toward {slope_direction_rad} rad")
           .Number("slope_direction_rad", &Condition::slope_direction_rad, -2 * std::numbers::pi,
                   2 * std::numbers::pi, "rad", "the uphill direction, from +x toward +y",
                   Effect::Deterministic(Settle::kDepends))
           .Summary("")  // shown in slope_deg's
           .Integer("start_face", &Condition::start_face, 0, kNumTriangles - 1, "",
                    "the closed cable triangle (0..7, docs/model.md \"Sensing\") the robot is placed on",
                    Effect::Deterministic(Settle::kDepends))
           .Summary("face {}")
           .OptionalObject("sensors", &Condition::sensors, SensorFields(),
                           "the sensors' rate and noise; null: 100 Hz without noise",
                           Effect::Block(&Condition::sensors, SensorFields()))
           .Summary("")
           .OptionalObject("terrain", &Condition::terrain, TerrainFields(),
                           "rough terrain in place of the flat ground; null: flat ground",
                           Effect::Block(&Condition::terrain, TerrainFields()))
           .Summary("terrain {amplitude_m} m RMS")
           .Shorthand(FromShorthand,
                      {{"type", "string"},
                       {"pattern", "^(nominal|obstacles|terrain|noise:.+|broken:[0-9]{1,2}(,[0-9]{1,2})*)$"},
                       {"description",
                        "\"nominal\", \"noise:X\" (X in [0, 10]), "
                        "\"broken:I[,J...]\" (indices in [0, 23]), \"obstacles\" or \"terrain\""}});
  return *fields;
}

const SimFields<Episode>& EpisodeFields() {
  // Limits: one episode is at most an hour of simulated time, and a step is between 10 us and 10 ms.
  using Effect = FieldEffect<Episode>;
  static const auto* fields =
      &(*new SimFields<Episode>("Episode timing (DESIGN.md §6)."))
           .Number("settle_s", &Episode::settle_s, 0.0, 600.0, "s", "settling time before control starts",
                   Effect::Deterministic(Settle::kDepends))
           .Number("duration_s", &Episode::duration_s, 0.0, 3600.0, "s", "controlled time",
                   Effect::Deterministic(Settle::kIndependent))
           .Number("dt_s", &Episode::dt_s, 1e-5, 0.01, "s", "physics time step",
                   Effect::Deterministic(Settle::kDepends))
           .Number("ramp_s", &Episode::ramp_s, 0.0, 600.0, "s",
                   "time over which the policy's targets blend in from the settled rest length at the "
                   "start of control (0: none, the motors start at once)",
                   Effect::Deterministic(Settle::kIndependent).StoredWithoutMeans(0.0));
  return *fields;
}

nlohmann::json ToJson(const Condition& c) { return ConditionFields().Write(c); }

Result<Condition> ConditionFromJson(const nlohmann::json& j, const std::string& prefix, base::Limits limits) {
  return ReadFirstError(ConditionFields(), j, prefix, true, limits);
}

nlohmann::json ToJson(const Episode& e) { return EpisodeFields().Write(e); }

Result<Episode> EpisodeFromJson(const nlohmann::json& j, const std::string& prefix, base::Limits limits) {
  return ReadFirstError(EpisodeFields(), j, prefix, true, limits);
}

}  // namespace sim
