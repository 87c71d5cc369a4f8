#include "sim/evaluate.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>

#include "sim/rng.h"
#include "sim/world.h"

namespace sim {

using internal::World;

std::shared_ptr<const SettledState> SettledCache::Find(const std::string& key) const {
  std::lock_guard lock(mutex_);
  auto it = states_.find(key);
  return it == states_.end() ? nullptr : it->second;
}

void SettledCache::Insert(const std::string& key, std::shared_ptr<const SettledState> state) {
  std::lock_guard lock(mutex_);
  states_.emplace(key, std::move(state));
}

size_t SettledCache::size() const {
  std::lock_guard lock(mutex_);
  return states_.size();
}

namespace {

// Streams of the evaluation seed, so that jitter and noise draws never overlap.
constexpr uint64_t kJitterStream = 0x6a09e667f3bcc909ULL;
constexpr uint64_t kNoiseStream = 0xbb67ae8584caa73bULL;
// Measurements are sampled every 10 ms of simulated time (at least every step).
constexpr double kSamplePeriod_s = 0.01;
// A rod end touches the ground when its node is within its cap radius plus this margin of z = 0; the
// margin covers contact penetration and the resting sag of a cap on its contact patch.
constexpr double kTouchMargin_m = 0.1;
// A new set of touching rod ends counts as a face change once it has held for this long, so that contact
// chatter and bounces within one face do not count (rolling over a 6 m edge takes seconds).
constexpr double kFaceDebounce_s = 0.2;
// The sane box: anything outside means the simulation diverged.
constexpr double kSaneHorizontal_m = 1e4, kSaneBelow_m = -10.0, kSaneAbove_m = 1e3, kSaneSpeed_m_s = 1e3;

using ObserveFn = void (*)(void* context, const World& world, double t_s,
                           const std::array<double, kNumCables>& rest_lengths_m);

// Per-step callback for trajectory recording (null in plain evaluations).
struct Observer {
  ObserveFn fn = nullptr;
  void* context = nullptr;
  void operator()(const World& world, double t_s, const std::array<double, kNumCables>& rest) const {
    if (fn) fn(context, world, t_s, rest);
  }
};

std::array<bool, kNumCables> PresentCables(const Condition& condition) {
  std::array<bool, kNumCables> present;
  present.fill(true);
  for (int i : condition.broken_cables) present[i] = false;
  return present;
}

bool BodiesSane(const World& world) {
  for (int i = 0; i < World::kNumBodies; ++i) {
    const btRigidBody& body = world.body(i);
    const btVector3& p = body.getWorldTransform().getOrigin();
    const btVector3& v = body.getLinearVelocity();
    const btVector3& w = body.getAngularVelocity();
    const bool finite = std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) &&
                        std::isfinite(v.length2()) && std::isfinite(w.length2());
    if (!finite || std::abs(p.x()) > kSaneHorizontal_m || std::abs(p.y()) > kSaneHorizontal_m ||
        p.z() < kSaneBelow_m || p.z() > kSaneAbove_m || v.length() > kSaneSpeed_m_s) {
      return false;
    }
  }
  return true;
}

int SampleEvery(const Episode& episode) {
  return std::max(1, static_cast<int>(std::lround(kSamplePeriod_s / episode.dt_s)));
}

// The drop pose: placed (§4), then with start jitter a seeded yaw and node displacements; the structure
// is lifted again so that its lowest cap is at the drop height.
NodePositions DropPose(const RobotSpec& robot, const Condition& condition, uint64_t seed) {
  NodePositions nodes = PlacedNodePositions(robot);
  if (condition.start_jitter_m <= 0) return nodes;
  internal::Rng rng(seed ^ kJitterStream);
  const double yaw = rng.Uniform(0.0, 2.0 * 3.14159265358979323846);
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (auto& p : nodes) {
    const double x = c * p[0] - s * p[1], y = s * p[0] + c * p[1];
    p[0] = x;
    p[1] = y;
    double d[3];
    do {
      for (double& x_k : d) x_k = rng.Uniform(-1.0, 1.0);
    } while (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 1.0);
    for (int k = 0; k < 3; ++k) p[k] += condition.start_jitter_m * d[k];
  }
  double min_z = nodes[0][2];
  for (const auto& p : nodes) min_z = std::min(min_z, p[2]);
  for (auto& p : nodes) p[2] += robot.drop_height_m + robot.rod_radius_m - min_z;
  return nodes;
}

std::string SettleKey(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                      uint64_t seed) {
  std::vector<int> broken = condition.broken_cables;
  std::sort(broken.begin(), broken.end());
  nlohmann::json key = {
      {"robot", ToJson(robot)}, {"broken", broken}, {"settle_s", episode.settle_s}, {"dt_s", episode.dt_s}};
  if (condition.start_jitter_m > 0) {
    key["jitter_m"] = condition.start_jitter_m;
    key["seed"] = seed;
  }
  return key.dump();
}

// Whether `stop` is raised, looked at every kStopCheckSteps steps only.
bool StopAt(long step, const std::stop_token& stop) {
  return step % kStopCheckSteps == 0 && stop.stop_requested();
}

// Drops the robot and lets it settle with the controller off (DESIGN.md §6) in a world of its own. Null
// when `stop` was raised before the end.
std::shared_ptr<const SettledState> Settle(const RobotSpec& robot, const Condition& condition,
                                           const Episode& episode, uint64_t seed, const Observer& observe,
                                           const std::stop_token& stop) {
  World world(robot.Settling(), DropPose(robot, condition, seed), PresentCables(condition), {});
  std::array<double, kNumCables> rest;
  rest.fill(robot.settle_rest_length_m());
  const long steps = std::lround(episode.settle_s / episode.dt_s);
  const int sample_every = SampleEvery(episode);
  bool stable = true;
  observe(world, 0.0, rest);
  for (long k = 0; k < steps && stable; ++k) {
    if (StopAt(k, stop)) return nullptr;
    world.Sense();
    stable = world.ActuateAndStep(rest, episode.dt_s);
    if ((k + 1) % sample_every == 0 || k + 1 == steps) stable = stable && BodiesSane(world);
    observe(world, (k + 1) * episode.dt_s, rest);
  }
  auto state = std::make_shared<SettledState>(world.GetState());
  state->stable = stable;
  return state;
}

std::shared_ptr<const SettledState> SettledFor(const RobotSpec& robot, const Condition& condition,
                                               const Episode& episode, uint64_t seed, SettledCache* cache,
                                               const std::stop_token& stop) {
  if (!cache) return Settle(robot, condition, episode, seed, {}, stop);
  const std::string key = SettleKey(robot, condition, episode, seed);
  if (auto found = cache->Find(key)) return found;
  auto state = Settle(robot, condition, episode, seed, {}, stop);
  if (state) cache->Insert(key, state);
  return state;
}

struct Com {
  btVector3 p, v;
};

Com CentreOfMass(const World& world) {
  btVector3 p(0, 0, 0), v(0, 0, 0);
  double mass = 0;
  for (int i = 0; i < World::kNumBodies; ++i) {
    const double m = world.body_mass_kg(i);
    p += world.body(i).getWorldTransform().getOrigin() * m;
    v += world.body(i).getLinearVelocity() * m;
    mass += m;
  }
  return {p / mass, v / mass};
}

// The structure's angular velocity: its angular momentum about the centre of mass divided by its inertia
// tensor about that point, w = I^-1 L, over all bodies.
btVector3 StructureAngularVelocity(const World& world, const Com& com) {
  btVector3 L(0, 0, 0);
  btMatrix3x3 I(0, 0, 0, 0, 0, 0, 0, 0, 0);
  for (int i = 0; i < World::kNumBodies; ++i) {
    const btRigidBody& body = world.body(i);
    const double m = world.body_mass_kg(i);
    const btMatrix3x3& R = body.getWorldTransform().getBasis();
    const btVector3 I_B = body.getLocalInertia();
    const btMatrix3x3 I_W = R.scaled(I_B) * R.transpose();
    const btVector3 r = body.getWorldTransform().getOrigin() - com.p;
    L += r.cross(body.getLinearVelocity() - com.v) * m + I_W * body.getAngularVelocity();
    const double r2 = r.length2();
    const btMatrix3x3 parallel(r2 - r.x() * r.x(), -r.x() * r.y(), -r.x() * r.z(),  //
                               -r.y() * r.x(), r2 - r.y() * r.y(), -r.y() * r.z(),  //
                               -r.z() * r.x(), -r.z() * r.y(), r2 - r.z() * r.z());
    for (int a = 0; a < 3; ++a) I[a] += I_W[a] + parallel[a] * m;
  }
  return I.inverse() * L;
}

// The obstacles of one evaluation's control phase (none without the condition).
std::vector<Obstacle> ObstacleLayout(const RobotSpec& robot, const Condition& condition,
                                     const Episode& episode, uint64_t seed) {
  if (!condition.obstacles) return {};
  return PlaceObstacles(*condition.obstacles, robot.rod_length_m, episode, seed);
}

// Runs the control phase from a settled state and measures it.
Evaluation Control(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                   const Policy& policy, uint64_t seed, const SettledState* settled, const Observer& observe,
                   const std::stop_token& stop) {
  Evaluation out;
  out.seed = seed;
  if (!settled) {
    out.stopped = true;
    return out;
  }
  if (!settled->stable) {
    out.stable = false;
    return out;
  }
  const std::array<bool, kNumCables> present = PresentCables(condition);
  World world(robot, PlacedNodePositions(robot), present, ObstacleLayout(robot, condition, episode, seed));
  world.SetState(*settled);

  const double l_g = robot.cable_length_m();
  const double target_min_m = kTargetMin_m, target_max_m = kTargetMaxRatio * l_g;
  const double max_step_m = condition.max_speed_m_s * episode.dt_s;
  const bool noisy = condition.noise > 0;
  internal::Rng noise_rng(seed ^ kNoiseStream);
  std::array<double, kNumCables> rest;
  rest.fill(robot.settle_rest_length_m());

  const long steps = std::lround(episode.duration_s / episode.dt_s);
  const int sample_every = SampleEvery(episode);
  const double sample_dt_s = sample_every * episode.dt_s;
  const double touch_z_m = robot.rod_radius_m + kTouchMargin_m;
  const auto touching_mask = [&]() {
    unsigned mask = 0;
    for (int n = 0; n < kNumNodes; ++n) {
      if (world.node(n).p_WN[2] < touch_z_m) mask |= 1u << n;
    }
    return mask;
  };

  const Com start = CentreOfMass(world);
  btVector3 last_com = start.p;
  btVector3 rotation(0, 0, 0);
  unsigned face = touching_mask(), candidate = face;
  int candidate_samples = 0;
  const int face_debounce_samples = std::max(1, static_cast<int>(std::lround(kFaceDebounce_s / sample_dt_s)));
  long samples = 0, airborne_samples = 0, blocked_cable_steps = 0;
  double spin_sum = 0;
  bool stable = true;
  double settle_end_s = episode.settle_s;
  observe(world, settle_end_s, rest);

  // The motor model's step from rest length from_m towards the target to_m (clamped); *blocked when the
  // stretch limit stops a shortening.
  const auto motor_step_m = [&](int i, double to_m, double from_m, bool* blocked) {
    double delta = std::clamp(std::clamp(to_m, target_min_m, target_max_m) - from_m, -max_step_m, max_step_m);
    *blocked = delta < 0 && (world.cable_length_m(i) - from_m) / from_m > robot.max_stretch;
    if (*blocked || !present[i]) delta = 0;
    return delta;
  };
  std::array<double, kNumCables> clean_rest = rest;
  double deviation_sum = 0;
  long deviation_count = 0;

  for (long k = 0; k < steps && stable; ++k) {
    if (StopAt(k, stop)) {
      Evaluation stopped;
      stopped.stopped = true;
      stopped.seed = seed;
      return stopped;
    }
    const double t_s = k * episode.dt_s;
    world.Sense();
    // Motor model (DESIGN.md §5): the rest length follows the (noisy, clamped) sinusoid target at most
    // max_speed; a cable stretched past max_stretch is never shortened further.
    std::array<double, kNumCables> shortening_m;
    for (int i = 0; i < kNumCables; ++i) {
      const CableSignal& c = policy.cables[i];
      const double clean_target = c.C_m + c.A_m * std::sin(c.omega_rad_s * t_s + c.phi_rad);
      double target = clean_target;
      if (noisy) target += condition.noise * c.A_m * noise_rng.Normal();
      bool blocked = false;
      const double delta = motor_step_m(i, target, rest[i], &blocked);
      if (blocked && present[i]) ++blocked_cable_steps;
      rest[i] += delta;
      // Under noise, a noiseless twin of the motor (same model, same cable lengths) measures the noise's
      // realised effect on the rest length.
      if (noisy && present[i] && c.A_m > 0) {
        clean_rest[i] += motor_step_m(i, clean_target, clean_rest[i], &blocked);
        const double deviation = (rest[i] - clean_rest[i]) / c.A_m;
        deviation_sum += deviation * deviation;
        ++deviation_count;
      }
      shortening_m[i] = -delta;
      out.peak_motor_speed_m_s = std::max(out.peak_motor_speed_m_s, std::abs(delta) / episode.dt_s);
    }
    stable = world.ActuateAndStep(rest, episode.dt_s);
    for (int i = 0; i < kNumCables; ++i) {
      const double tension = world.cable_tension_N(i);
      if (shortening_m[i] > 0) out.energy_J += tension * shortening_m[i];
      out.peak_tension_N = std::max(out.peak_tension_N, tension);
    }
    observe(world, settle_end_s + (k + 1) * episode.dt_s, rest);

    if ((k + 1) % sample_every != 0) continue;
    // Measurements every sample period.
    stable = stable && BodiesSane(world);
    if (!stable) break;
    world.Sense();
    ++samples;
    const Com com = CentreOfMass(world);
    out.path_length_m += std::hypot(com.p.x() - last_com.x(), com.p.y() - last_com.y());
    last_com = com.p;
    const btVector3 w = StructureAngularVelocity(world, com);
    rotation += btVector3(w.x(), w.y(), 0) * sample_dt_s;
    for (int r = 0; r < kNumRods; ++r) {
      const btRigidBody& rod = world.body(r);
      spin_sum += std::abs(rod.getAngularVelocity().dot(rod.getWorldTransform().getBasis().getColumn(2)));
    }
    const unsigned mask = touching_mask();
    if (mask == 0) ++airborne_samples;
    if (mask != candidate) {
      candidate = mask;
      candidate_samples = 0;
    }
    if (candidate != face && ++candidate_samples >= face_debounce_samples) {
      face = candidate;
      ++out.face_changes;
    }
  }

  const Com end = CentreOfMass(world);
  out.stable = stable && std::isfinite(end.p.x()) && std::isfinite(end.p.y()) && std::isfinite(end.p.z());
  if (!out.stable) {
    // Documented penalty: a diverged rollout scores 0 and reports no measurements.
    Evaluation failed;
    failed.stable = false;
    failed.seed = seed;
    return failed;
  }
  out.distance_m = std::hypot(end.p.x() - start.p.x(), end.p.y() - start.p.y());
  out.final_com_m = {end.p.x(), end.p.y(), end.p.z()};
  out.rotation_rad = rotation.length();
  out.obstacles_touched = world.obstacles_touched();
  out.noise_rest_length_dev_rel = deviation_count ? std::sqrt(deviation_sum / deviation_count) : 0.0;
  out.rod_axial_spin_rad_s = samples ? spin_sum / (samples * kNumRods) : 0.0;
  out.airborne_fraction = samples ? static_cast<double>(airborne_samples) / samples : 0.0;
  const long present_count = std::count(present.begin(), present.end(), true);
  out.stretch_blocked_fraction = steps > 0 && present_count > 0
                                     ? static_cast<double>(blocked_cable_steps) / (steps * present_count)
                                     : 0.0;
  return out;
}

}  // namespace

Evaluation Evaluate(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                    const Policy& policy, uint64_t seed, SettledCache* cache, std::stop_token stop) {
  const auto settled = SettledFor(robot, condition, episode, seed, cache, stop);
  return Control(robot, condition, episode, policy, seed, settled.get(), {}, stop);
}

Trajectory RecordTrajectory(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            const Policy& policy, uint64_t seed, double fps, std::stop_token stop) {
  SIM_DEMAND(fps > 0);
  Trajectory trajectory;
  trajectory.fps = fps;
  trajectory.rod_radius_m = robot.rod_radius_m;
  trajectory.payload_radius_m = robot.payload_radius_m;
  trajectory.obstacles = ObstacleLayout(robot, condition, episode, seed);
  struct Recorder {
    Trajectory* trajectory;
    double fps;
    long next_frame = 0;
    static void Observe(void* context, const World& world, double t_s,
                        const std::array<double, kNumCables>& rest) {
      auto* self = static_cast<Recorder*>(context);
      // A frame whenever simulated time reaches the next frame time (within a rounding margin).
      if (t_s + 1e-9 < self->next_frame / self->fps) return;
      Frame frame;
      frame.t_s = t_s;
      for (int n = 0; n < kNumNodes; ++n) frame.nodes[n] = world.NodePosition(n);
      const btVector3& p = world.body(kNumRods).getWorldTransform().getOrigin();
      frame.payload = {p.x(), p.y(), p.z()};
      frame.rest_lengths_m = rest;
      for (int i = 0; i < kNumCables; ++i) {
        frame.tensions_N[i] = world.cable_tension_N(i);
        frame.cable_lengths_m[i] = world.CableSpan_m(i);
      }
      self->trajectory->frames.push_back(frame);
      while (self->next_frame / self->fps <= t_s + 1e-9) ++self->next_frame;
    }
  } recorder{&trajectory, fps};
  const Observer observe{&Recorder::Observe, &recorder};
  const auto settled = Settle(robot, condition, episode, seed, observe, stop);
  trajectory.evaluation = Control(robot, condition, episode, policy, seed, settled.get(), observe, stop);
  return trajectory;
}

nlohmann::json ToJson(const Evaluation& e, const Condition& condition, const Episode& episode) {
  return {{"distance_m", e.distance_m},
          {"path_length_m", e.path_length_m},
          {"final_com_m", e.final_com_m},
          {"rotation_rad", e.rotation_rad},
          {"face_changes", e.face_changes},
          {"rod_axial_spin_rad_s", e.rod_axial_spin_rad_s},
          {"airborne_fraction", e.airborne_fraction},
          {"energy_J", e.energy_J},
          {"peak_tension_N", e.peak_tension_N},
          {"peak_motor_speed_m_s", e.peak_motor_speed_m_s},
          {"stretch_blocked_fraction", e.stretch_blocked_fraction},
          {"obstacles_touched", e.obstacles_touched},
          {"noise_rest_length_dev_rel", e.noise_rest_length_dev_rel},
          {"stable", e.stable},
          {"seed", e.seed},
          {"condition", ToJson(condition)},
          {"episode", ToJson(episode)}};
}

nlohmann::json ToJson(const Trajectory& t) {
  nlohmann::json rods = nlohmann::json::array(), payload_cables = nlohmann::json::array();
  for (int r = 0; r < kNumRods; ++r) rods.push_back({2 * r, 2 * r + 1});
  for (int n : kPayloadNodes) payload_cables.push_back({n});
  const nlohmann::json layout = {{"rods", rods},
                                 {"cables", kCables},
                                 {"payload_cables", payload_cables},
                                 {"rod_radius_m", t.rod_radius_m},
                                 {"payload_radius_m", t.payload_radius_m}};
  nlohmann::json obstacles = nlohmann::json::array();
  for (const Obstacle& o : t.obstacles) {
    obstacles.push_back({{"center_m", {o.x_m, o.y_m, 0.0}}, {"radius_m", o.radius_m}});
  }
  nlohmann::json frames = nlohmann::json::array();
  for (const Frame& f : t.frames) {
    frames.push_back({{"t_s", f.t_s},
                      {"nodes", f.nodes},
                      {"payload", f.payload},
                      {"rest_lengths_m", f.rest_lengths_m},
                      {"tensions_N", f.tensions_N}});
  }
  return {{"fps", t.fps}, {"layout", layout}, {"obstacles", obstacles}, {"frames", frames}};
}

}  // namespace sim
