#include "sim/evaluate.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "base/demand.h"
#include "base/history.h"
#include "sim/controller.h"
#include "sim/rng.h"
#include "sim/sensors.h"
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
  const auto [it, inserted] = states_.emplace(key, std::move(state));
  if (!inserted) return;
  inserted_.push_back(it);
  while (states_.size() > capacity_) {
    states_.erase(inserted_.front());
    inserted_.pop_front();
  }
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
// A rod end touches the ground when its node is within its cap radius plus this margin of the ground (z =
// 0, or the terrain's height under it); the margin covers contact penetration and the resting sag of a cap on
// its contact patch.
constexpr double kTouchMargin_m = 0.1;
// A new set of touching rod ends counts as a face change once it has held for this long, so that contact
// chatter and bounces within one face do not count (rolling over a 6 m edge takes seconds).
constexpr double kFaceDebounce_s = 0.2;
// The sane box: anything outside means the simulation diverged.
constexpr double kSaneHorizontal_m = 1e4, kSaneBelow_m = -10.0, kSaneAbove_m = 1e3, kSaneSpeed_m_s = 1e3;

using ObserveFn = void (*)(void* context, const World& world, double t_s,
                           const std::array<double, kNumCables>& rest_lengths_m,
                           const SensorReading& sensors);

// Per-step callback for trajectory recording (null in plain evaluations).
struct Observer {
  ObserveFn fn = nullptr;
  void* context = nullptr;
  void operator()(const World& world, double t_s, const std::array<double, kNumCables>& rest,
                  const SensorReading& sensors) const {
    if (fn) fn(context, world, t_s, rest, sensors);
  }
  bool recording() const { return fn != nullptr; }
};

// The reading of an episode without sensors (an open-loop controller that nobody records).
const SensorReading kNoReading{};

std::array<bool, kNumCables> PresentCables(const Condition& condition) {
  std::array<bool, kNumCables> present;
  present.fill(true);
  for (int i : condition.broken_cables) present[i] = false;
  return present;
}

// `below_m`: the lowest sane height (kSaneBelow_m under the lowest ground).
bool BodiesSane(const World& world, double below_m = kSaneBelow_m) {
  for (int i = 0; i < World::kNumBodies; ++i) {
    const btRigidBody& body = world.body(i);
    const btVector3& p = body.getWorldTransform().getOrigin();
    const btVector3& v = body.getLinearVelocity();
    const btVector3& w = body.getAngularVelocity();
    const bool finite = std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) &&
                        std::isfinite(v.length2()) && std::isfinite(w.length2());
    if (!finite || std::abs(p.x()) > kSaneHorizontal_m || std::abs(p.y()) > kSaneHorizontal_m ||
        p.z() < below_m || p.z() > kSaneAbove_m || v.length() > kSaneSpeed_m_s) {
      return false;
    }
  }
  return true;
}

int SampleEvery(const Episode& episode) {
  return std::max(1, static_cast<int>(std::lround(kSamplePeriod_s / episode.dt_s)));
}

// The drop pose: placed (§4), then with start jitter a seeded yaw in [-start_yaw_jitter_rad,
// start_yaw_jitter_rad] and node displacements; the structure is lifted again so that its lowest cap is
// at the drop height. The full turn (pi) is drawn in [0, 2 pi), the same distribution, as it always was.
NodePositions DropPose(const RobotSpec& robot, const Condition& condition, uint64_t seed) {
  NodePositions nodes = PlacedNodePositions(robot, condition.start_face);
  if (condition.start_jitter_m <= 0) return nodes;
  internal::Rng rng(seed ^ kJitterStream);
  const double w = condition.start_yaw_jitter_rad;
  const double yaw = w >= std::numbers::pi ? rng.Uniform(0.0, 2.0 * std::numbers::pi) : rng.Uniform(-w, w);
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

// The terrain of one evaluation (none without the condition or without ground).
std::optional<TerrainLayout> TerrainFor(const RobotSpec& robot, const Condition& condition,
                                        const Episode& episode, uint64_t seed) {
  if (!condition.terrain || !robot.ground) return std::nullopt;
  return LayTerrain(*condition.terrain, robot.rod_length_m, episode.duration_s, seed);
}

// The lowest sane height of a body: kSaneBelow_m under the lowest the ground can be (the terrain's K
// waves all at their troughs).
double SaneBelow_m(const std::optional<TerrainLayout>& terrain) {
  return terrain ? kSaneBelow_m - terrain->peak_m * kTerrainWaves : kSaneBelow_m;
}

// A drop pose moved up or down so that its lowest cap is the drop height above the terrain under it:
// min over nodes of z - rod_radius - h(x, y) becomes drop_height_m. Unchanged without terrain.
NodePositions OnTerrain(const RobotSpec& robot, const std::optional<TerrainLayout>& terrain,
                        NodePositions nodes) {
  if (!terrain) return nodes;
  double clearance_m = std::numeric_limits<double>::infinity();
  for (const auto& p : nodes) {
    clearance_m = std::min(clearance_m, p[2] - robot.rod_radius_m - TerrainHeight_m(*terrain, p[0], p[1]));
  }
  for (auto& p : nodes) p[2] += robot.drop_height_m - clearance_m;
  return nodes;
}

// Whether `stop` is raised, looked at every kStopCheckSteps steps only.
bool StopAt(long step, const std::stop_token& stop) {
  return step % kStopCheckSteps == 0 && stop.stop_requested();
}

// Drops the robot and lets it settle with the controller off (DESIGN.md §6) in a world of its own. Null
// when `stop` was raised before the end.
std::shared_ptr<const SettledState> SettleRobot(const RobotSpec& robot, const Condition& condition,
                                                const Episode& episode, uint64_t seed,
                                                const Observer& observe, const std::stop_token& stop) {
  const std::optional<TerrainLayout> terrain = TerrainFor(robot, condition, episode, seed);
  World world(robot.Settling(), OnTerrain(robot, terrain, DropPose(robot, condition, seed)),
              PresentCables(condition), {}, GravityDown(condition), terrain ? &*terrain : nullptr);
  std::array<double, kNumCables> rest;
  rest.fill(robot.settle_rest_length_m());
  const long steps = std::lround(episode.settle_s / episode.dt_s);
  const int sample_every = SampleEvery(episode);
  bool stable = true;
  // Sensors only for a recording: nothing in the settle reads them.
  std::optional<Sensors> sensors;
  if (observe.recording()) {
    sensors.emplace(robot, SensorsOf(condition), PresentCables(condition), GravityDown(condition),
                    episode.dt_s, seed);
    sensors->Observe(world, 0.0);
  }
  const auto reading = [&]() -> const SensorReading& { return sensors ? sensors->reading() : kNoReading; };
  observe(world, 0.0, rest, reading());
  for (long k = 0; k < steps && stable; ++k) {
    if (StopAt(k, stop)) return nullptr;
    world.Sense();
    if (sensors && k > 0) sensors->Observe(world, k * episode.dt_s);
    stable = world.ActuateAndStep(rest, episode.dt_s);
    if ((k + 1) % sample_every == 0 || k + 1 == steps)
      stable = stable && BodiesSane(world, SaneBelow_m(terrain));
    observe(world, (k + 1) * episode.dt_s, rest, reading());
  }
  auto state = std::make_shared<SettledState>(world.GetState());
  state->stable = stable;
  return state;
}

std::shared_ptr<const SettledState> SettledFor(const RobotSpec& robot, const Condition& condition,
                                               const Episode& episode, uint64_t seed, SettledCache* cache,
                                               const std::stop_token& stop) {
  if (!cache) return SettleRobot(robot, condition, episode, seed, {}, stop);
  const std::string key = SettleKey(robot, condition, episode, seed);
  if (auto found = cache->Find(key)) return found;
  auto state = SettleRobot(robot, condition, episode, seed, {}, stop);
  if (state) cache->Insert(key, state);
  return state;
}

using internal::Com;

// The obstacles of one evaluation's control phase (none without the condition), centred on the terrain
// when there is one.
std::vector<Obstacle> ObstacleLayout(const RobotSpec& robot, const Condition& condition,
                                     const Episode& episode, uint64_t seed) {
  if (!condition.obstacles) return {};
  std::vector<Obstacle> obstacles = PlaceObstacles(*condition.obstacles, robot.rod_length_m, episode, seed);
  if (const std::optional<TerrainLayout> terrain = TerrainFor(robot, condition, episode, seed)) {
    for (Obstacle& o : obstacles) o.z_m = TerrainHeight_m(*terrain, o.x_m, o.y_m);
  }
  return obstacles;
}

// One control step is a chain of named stages, as MuJoCo's forward pass is (docs/model.md, "The control
// step"): World::Sense (sensors), Motor::Step (motor), World::ActuateAndStep (physics), GaitMeter::
// ObserveStep (per-step statistics), then every sample period BodiesSane (stability check), World::Sense
// and GaitMeter::ObserveSample (sampled statistics). The stages keep the operations, and their order, of
// the single loop they replace: results are bit-identical to it.

// What one motor step did, for the gait meter.
struct MotorStep {
  std::array<double, kNumCables> delta_m{};  // change of each rest length this step, m (0 for a broken cable)
  int blocked_cables = 0;              // present cables whose shortening the stretch limit blocked this step
  int speed_capped_cables = 0;         // present cables that the speed limit held back this step
  int acceleration_capped_cables = 0;  // present cables that the acceleration limit held back this step
  // Under noise: (l0 - l0') / A_i of each present cable with A_i > 0, in cable order, where l0' is the
  // rest length of the motor's noiseless twin; the first noise_deviations entries are set.
  std::array<double, kNumCables> noise_deviation_rel{};
  int noise_deviations = 0;
};

// The motor stage (DESIGN.md §5). Reads the controller's target y_i(t) (sim/controller.h: the policy's
// signal, or its response to the latest sensor reading and the goal; blended in from the settled rest
// length over the episode's ramp_s), the actuation noise (drawn from the
// evaluation seed's noise stream, one draw per cable and step) and the cable lengths of the World's last
// Sense; writes the actuated rest lengths l0, which follow the (noisy, clamped) target at most max_speed,
// and never shortens a cable stretched past max_stretch. Under noise a noiseless twin of the motor (same
// model, same cable lengths) measures the noise's realised effect on the rest lengths. Thread safety: none.
class Motor {
 public:
  Motor(const RobotSpec& robot, const Condition& condition, const Episode& episode, Controller& controller,
        uint64_t seed, const std::array<bool, kNumCables>& present)
      : robot_(robot),
        condition_(condition),
        controller_(controller),
        present_(present),
        target_max_m_(kTargetMaxRatio * robot.cable_length_m()),
        settle_rest_m_(robot.settle_rest_length_m()),
        ramp_s_(episode.ramp_s),
        max_step_m_(condition.max_speed_m_s * episode.dt_s),
        max_step_change_m_(condition.max_acceleration_m_s2
                               ? std::optional(*condition.max_acceleration_m_s2 * episode.dt_s * episode.dt_s)
                               : std::nullopt),
        noisy_(condition.noise > 0),
        noise_rng_(seed ^ kNoiseStream) {
    rest_m_.fill(settle_rest_m_);
    clean_rest_m_ = rest_m_;
  }

  // The actuated rest lengths, m: the settle rest length until the first Step.
  const std::array<double, kNumCables>& rest_lengths_m() const { return rest_m_; }

  // Advances every rest length by one step towards its target at control time t_s, given the latest sensor
  // reading and the goal's direction.
  MotorStep Step(const World& world, double t_s, const SensorReading& reading,
                 const std::array<double, 2>& goal) {
    MotorStep step;
    controller_.Targets(t_s, reading, goal, targets_m_);
    const std::array<double, kNumCables>& amplitude_m = controller_.amplitudes_m();
    // The ramp's weight w of the policy's signal (1 after the ramp).
    const bool ramping = t_s < ramp_s_;
    const double w = ramping ? 0.5 * (1.0 - std::cos(std::numbers::pi * t_s / ramp_s_)) : 1.0;
    for (int i = 0; i < kNumCables; ++i) {
      double clean_target = targets_m_[i];
      if (ramping) clean_target = settle_rest_m_ + w * (clean_target - settle_rest_m_);
      double target = clean_target;
      if (noisy_) target += condition_.noise * amplitude_m[i] * noise_rng_.Normal();
      Limits limits;
      const double delta = StepTowards(world, i, target, rest_m_[i], step_m_[i], &limits);
      if (present_[i]) {
        step.blocked_cables += limits.blocked;
        step.speed_capped_cables += limits.speed_capped;
        step.acceleration_capped_cables += limits.acceleration_capped;
      }
      rest_m_[i] += delta;
      step_m_[i] = delta;
      if (noisy_ && present_[i] && amplitude_m[i] > 0) {
        const double clean_delta =
            StepTowards(world, i, clean_target, clean_rest_m_[i], clean_step_m_[i], &limits);
        clean_rest_m_[i] += clean_delta;
        clean_step_m_[i] = clean_delta;
        step.noise_deviation_rel[step.noise_deviations++] = (rest_m_[i] - clean_rest_m_[i]) / amplitude_m[i];
      }
      step.delta_m[i] = delta;
    }
    return step;
  }

 private:
  // Which limits held back one motor step.
  struct Limits {
    bool blocked = false;              // the stretch limit stopped a shortening
    bool speed_capped = false;         // the speed limit cut the step
    bool acceleration_capped = false;  // the acceleration limit cut the step (braking included)
  };

  // The motor model's step of cable i from rest length from_m towards the target to_m (clamped to the
  // target bounds, then to the speed limit); `limits` says which limits cut it. Under an acceleration
  // limit a the step is also within a dt^2 of the previous step last_step_m and no larger than lets the
  // motor stop at the target.
  double StepTowards(const World& world, int i, double to_m, double from_m, double last_step_m,
                     Limits* limits) const {
    const double wanted = std::clamp(to_m, kTargetMin_m, target_max_m_) - from_m;
    double delta = std::clamp(wanted, -max_step_m_, max_step_m_);
    limits->speed_capped = delta != wanted;
    if (max_step_change_m_) {
      const double speed_limited = delta;
      delta = AcceleratedStep(wanted, delta, last_step_m);
      limits->acceleration_capped = delta != speed_limited;
      limits->speed_capped = limits->speed_capped && !limits->acceleration_capped;
    }
    limits->blocked = delta < 0 && (world.cable_length_m(i) - from_m) / from_m > robot_.max_stretch;
    if (limits->blocked || !present_[i]) delta = 0;
    return delta;
  }

  // The step of a motor limited to acceleration a that moved last_step_m in the previous step and is
  // `wanted` from its target, given the speed-limited step `delta`: at most the step from which it can
  // still stop at the target (speed sqrt(2 a d), d the distance left after this step), and within
  // a dt^2 of the previous step.
  double AcceleratedStep(double wanted, double delta, double last_step_m) const {
    const double a_step_m = *max_step_change_m_;
    // Within one step's change of speed of the target it steps onto it; farther, no faster than stops it.
    const double stoppable_m = std::abs(wanted) <= a_step_m
                                   ? std::abs(wanted)
                                   : std::sqrt(2.0 * a_step_m * std::abs(wanted)) - a_step_m;
    if (std::abs(delta) > stoppable_m) delta = std::copysign(stoppable_m, wanted);
    return std::clamp(delta, last_step_m - a_step_m, last_step_m + a_step_m);
  }

  const RobotSpec& robot_;
  const Condition& condition_;
  Controller& controller_;
  const std::array<bool, kNumCables> present_;
  const double target_max_m_;                      // the upper target bound, kTargetMaxRatio l_g
  const double settle_rest_m_;                     // the settled rest length, where the ramp starts
  const double ramp_s_;                            // the episode's ramp time
  const double max_step_m_;                        // the speed limit's largest step
  const std::optional<double> max_step_change_m_;  // the acceleration limit's largest change of step, a dt^2
  const bool noisy_;
  internal::Rng noise_rng_;
  std::array<double, kNumCables> rest_m_;
  std::array<double, kNumCables> clean_rest_m_;  // the noiseless twin's rest lengths
  std::array<double, kNumCables> step_m_{};      // each rest length's last step (the motor's speed x dt)
  std::array<double, kNumCables> clean_step_m_{};
  std::array<double, kNumCables> targets_m_{};  // the controller's targets of this step
};

// The gait meter: accumulates every statistic of the control phase (Evaluation) from the state the other
// stages leave, and computes the evaluation at the end. Reads the World (bodies, cable tensions, sensed
// nodes) and the motor's steps; writes only its own sums. Thread safety: none.
class GaitMeter {
 public:
  // `world` in its state at the start of control, sensed; `goal` the episode's (a target from the start is
  // resolved here, at the start of control's centre of mass).
  GaitMeter(const RobotSpec& robot, const Episode& episode, const std::array<bool, kNumCables>& present,
            const World& world, const TerrainLayout* terrain, const Goal& goal)
      : terrain_(terrain),
        dt_s_(episode.dt_s),
        steps_(std::lround(episode.duration_s / episode.dt_s)),
        cap_warmup_steps_(std::lround(kCapWarmup_s / episode.dt_s)),
        duration_s_(episode.duration_s),
        froude_per_m2_(FroudePerSquareMetre(robot, episode)),
        present_count_(std::count(present.begin(), present.end(), true)),
        sample_dt_s_(SampleEvery(episode) * episode.dt_s),
        touch_z_m_(robot.rod_radius_m + kTouchMargin_m),
        face_debounce_samples_(std::max(1, static_cast<int>(std::lround(kFaceDebounce_s / sample_dt_s_)))),
        start_(world.CentreOfMass()),
        goal_(ResolveGoal(goal, start_.p.x(), start_.p.y())),
        last_com_(start_.p),
        face_(TouchingMask(world)),
        candidate_(face_) {}

  // The episode's goal, a target as a world point (what a closed-loop controller's stage reads).
  const Goal& goal() const { return goal_; }

  // Every step, after the physics stage: the motors' positive work against the cable tensions (a
  // shortening cable's tension times its shortening), peak motor speed and tension, blocked cable-steps
  // and the noise deviations.
  void ObserveStep(const MotorStep& motor, const World& world) {
    blocked_cable_steps_ += motor.blocked_cables;
    if (++step_ > cap_warmup_steps_) {
      speed_capped_cable_steps_ += motor.speed_capped_cables;
      acceleration_capped_cable_steps_ += motor.acceleration_capped_cables;
    }
    for (int j = 0; j < motor.noise_deviations; ++j) {
      const double deviation = motor.noise_deviation_rel[j];
      deviation_sum_ += deviation * deviation;
      ++deviation_count_;
    }
    for (int i = 0; i < kNumCables; ++i) {
      peak_motor_speed_m_s_ = std::max(peak_motor_speed_m_s_, std::abs(motor.delta_m[i]) / dt_s_);
    }
    for (int i = 0; i < kNumCables; ++i) {
      const double tension = world.cable_tension_N(i);
      const double shortening_m = -motor.delta_m[i];
      if (shortening_m > 0) energy_J_ += tension * shortening_m;
      peak_tension_N_ = std::max(peak_tension_N_, tension);
    }
  }

  // Every sample period, on the state of a fresh World::Sense: the centre of mass's xy path, the
  // structure's horizontal rotation, the rods' axial spin, airborne samples and debounced face changes.
  void ObserveSample(const World& world) {
    ++samples_;
    const Com com = world.CentreOfMass();
    path_length_m_ += std::hypot(com.p.x() - last_com_.x(), com.p.y() - last_com_.y());
    last_com_ = com.p;
    const btVector3 w = world.StructureAngularVelocity(com);
    rotation_ += btVector3(w.x(), w.y(), 0) * sample_dt_s_;
    for (int r = 0; r < kNumRods; ++r) {
      const btRigidBody& rod = world.body(r);
      spin_sum_ += std::abs(rod.getAngularVelocity().dot(rod.getWorldTransform().getBasis().getColumn(2)));
    }
    const unsigned mask = TouchingMask(world);
    if (mask == 0) ++airborne_samples_;
    if (mask != candidate_) {
      candidate_ = mask;
      candidate_samples_ = 0;
    }
    if (candidate_ != face_ && ++candidate_samples_ >= face_debounce_samples_) {
      face_ = candidate_;
      ++face_changes_;
    }
  }

  // The evaluation (without its seed) at the end of control, `stable` as the stability checks found it.
  // A diverged rollout scores 0 and reports no measurements (the documented penalty).
  Evaluation Finish(const World& world, bool stable) const {
    Evaluation out;
    const Com end = world.CentreOfMass();
    out.stable = stable && std::isfinite(end.p.x()) && std::isfinite(end.p.y()) && std::isfinite(end.p.z());
    if (!out.stable) return out;
    out.distance_m = std::hypot(end.p.x() - start_.p.x(), end.p.y() - start_.p.y());
    MeasureGoal(end, out);
    out.path_length_m = path_length_m_;
    out.final_com_m = {end.p.x(), end.p.y(), end.p.z()};
    out.rotation_rad = rotation_.length();
    out.face_changes = face_changes_;
    out.energy_J = energy_J_;
    out.peak_tension_N = peak_tension_N_;
    out.peak_motor_speed_m_s = peak_motor_speed_m_s_;
    out.obstacles_touched = world.obstacles_touched();
    out.noise_rest_length_dev_rel = deviation_count_ ? std::sqrt(deviation_sum_ / deviation_count_) : 0.0;
    out.rod_axial_spin_rad_s = samples_ ? spin_sum_ / (samples_ * kNumRods) : 0.0;
    out.airborne_fraction = samples_ ? static_cast<double>(airborne_samples_) / samples_ : 0.0;
    out.stretch_blocked_fraction = steps_ > 0 && present_count_ > 0
                                       ? static_cast<double>(blocked_cable_steps_) / (steps_ * present_count_)
                                       : 0.0;
    const long capped_steps = (steps_ - cap_warmup_steps_) * present_count_;
    if (capped_steps > 0) {
      out.speed_capped_fraction = static_cast<double>(speed_capped_cable_steps_) / capped_steps;
      out.acceleration_capped_fraction = static_cast<double>(acceleration_capped_cable_steps_) / capped_steps;
    }
    out.froude_number = base::FroudeNumber(out.distance_m, froude_per_m2_);
    if (duration_s_ > 0)
      out.rotation_rate_rpm = out.rotation_rad / (2.0 * std::numbers::pi) / duration_s_ * 60.0;
    return out;
  }

 private:
  // The goal's figures, start to `end` of control: its heading (a target's bearing), the displacement
  // along it and, toward a target, the progress |T - start| - |T - end|.
  void MeasureGoal(const Com& end, Evaluation& out) const {
    const double dx = end.p.x() - start_.p.x(), dy = end.p.y() - start_.p.y();
    if (goal_.kind == Goal::Kind::kNone) {
      out.heading_displacement_m = dx;
      return;
    }
    out.goal_heading_rad = goal_.heading_rad;
    if (goal_.kind == Goal::Kind::kTarget) {
      const double tx = goal_.target_m[0], ty = goal_.target_m[1];
      out.target_progress_m =
          std::hypot(tx - start_.p.x(), ty - start_.p.y()) - std::hypot(tx - end.p.x(), ty - end.p.y());
    }
    out.heading_displacement_m = dx * std::cos(out.goal_heading_rad) + dy * std::sin(out.goal_heading_rad);
  }

  // The rod ends (bit n for node n) within touch height of the ground (the terrain's height under them,
  // with terrain), as of the World's last Sense.
  unsigned TouchingMask(const World& world) const {
    unsigned mask = 0;
    for (int n = 0; n < kNumNodes; ++n) {
      const std::array<double, 3>& p = world.node(n).p_WN;
      const double ground_m = terrain_ ? TerrainHeight_m(*terrain_, p[0], p[1]) : 0.0;
      if (p[2] - ground_m < touch_z_m_) mask |= 1u << n;
    }
    return mask;
  }

  const TerrainLayout* const terrain_;  // null: the ground plane z = 0
  const double dt_s_;
  const long steps_;             // control steps of the episode
  const long cap_warmup_steps_;  // the first steps, not counted at the speed and acceleration caps
  const double duration_s_, froude_per_m2_;
  const long present_count_;  // present actuated cables
  const double sample_dt_s_;
  const double touch_z_m_;
  const int face_debounce_samples_;
  const Com start_;
  const Goal goal_;
  btVector3 last_com_;
  btVector3 rotation_{0, 0, 0};
  // The current face (touching set) and a candidate that becomes it once held for the debounce time.
  unsigned face_, candidate_;
  int candidate_samples_ = 0;
  int face_changes_ = 0;
  long samples_ = 0, airborne_samples_ = 0, blocked_cable_steps_ = 0;
  long step_ = 0, speed_capped_cable_steps_ = 0, acceleration_capped_cable_steps_ = 0;
  double spin_sum_ = 0, path_length_m_ = 0;
  double energy_J_ = 0, peak_tension_N_ = 0, peak_motor_speed_m_s_ = 0;
  double deviation_sum_ = 0;
  long deviation_count_ = 0;
};

// Runs the control phase from a settled state and measures it: the stages above, kStopCheckSteps steps
// between two looks at `stop`.
Evaluation Control(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                   const Policy& policy, uint64_t seed, const SettledState* settled, const Observer& observe,
                   const std::stop_token& stop, const Goal& goal) {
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
  const std::optional<TerrainLayout> terrain = TerrainFor(robot, condition, episode, seed);
  World world(robot, PlacedNodePositions(robot, condition.start_face), present,
              ObstacleLayout(robot, condition, episode, seed), GravityDown(condition),
              terrain ? &*terrain : nullptr);
  world.SetState(*settled);

  const std::unique_ptr<Controller> controller =
      MakeController(policy, robot, episode.dt_s, GravityDown(condition));
  Motor motor(robot, condition, episode, *controller, seed, present);
  GaitMeter meter(robot, episode, present, world, terrain ? &*terrain : nullptr, goal);
  const long steps = std::lround(episode.duration_s / episode.dt_s);
  const int sample_every = SampleEvery(episode);
  const double settle_end_s = episode.settle_s;
  bool stable = true;
  // Sensors when the controller reads them or the episode is recorded; the goal's direction.
  std::optional<Sensors> sensors;
  if (FamilyOf(policy.kind).closed_loop || observe.recording()) {
    sensors.emplace(robot, SensorsOf(condition), present, GravityDown(condition), episode.dt_s, seed);
    sensors->Observe(world, 0.0);
  }
  const auto reading = [&]() -> const SensorReading& { return sensors ? sensors->reading() : kNoReading; };
  // The goal's direction as a closed-loop controller sees it: from the centre of mass at each fresh
  // reading (constant for a heading; toward the target for a target).
  const auto direction = [&] {
    const Com com = world.CentreOfMass();
    return GoalDirection(meter.goal(), com.p.x(), com.p.y());
  };
  std::array<double, 2> goal_direction = sensors ? direction() : std::array<double, 2>{1.0, 0.0};
  observe(world, settle_end_s, motor.rest_lengths_m(), reading());

  for (long k = 0; k < steps && stable; ++k) {
    if (StopAt(k, stop)) {
      Evaluation stopped;
      stopped.stopped = true;
      stopped.seed = seed;
      return stopped;
    }
    // Sensors, motor, physics, the per-step statistics, then the recorder (trajectories only).
    world.Sense();
    if (sensors && k > 0 && sensors->Observe(world, k * episode.dt_s)) goal_direction = direction();
    const MotorStep motor_step = motor.Step(world, k * episode.dt_s, reading(), goal_direction);
    stable = world.ActuateAndStep(motor.rest_lengths_m(), episode.dt_s);
    meter.ObserveStep(motor_step, world);
    observe(world, settle_end_s + (k + 1) * episode.dt_s, motor.rest_lengths_m(), reading());

    // Every sample period: the stability check, then the sampled statistics on a fresh Sense.
    if ((k + 1) % sample_every != 0) continue;
    stable = stable && BodiesSane(world, SaneBelow_m(terrain));
    if (!stable) break;
    world.Sense();
    meter.ObserveSample(world);
  }

  out = meter.Finish(world, stable);
  out.seed = seed;
  return out;
}

}  // namespace

bool Stochastic(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                const base::Task& task) {
  return AnyStochastic(RobotFields(), robot) || AnyStochastic(ConditionFields(), condition) ||
         AnyStochastic(EpisodeFields(), episode) || base::GoalDrawnPerEpisode(task);
}

double TaskFitness_m(const base::Task& task, const Evaluation& evaluation) {
  switch (task.kind) {
    case base::TaskKind::kDistance:
      return evaluation.distance_m;
    case base::TaskKind::kHeading:
      return evaluation.heading_displacement_m;
    case base::TaskKind::kTarget:
      return evaluation.target_progress_m;
  }
  return evaluation.distance_m;
}

void UpgradeStoredBlocks(nlohmann::json& holder) {
  if (!holder.is_object()) return;
  if (holder.contains("robot")) UpgradeStoredBlock(RobotFields(), holder["robot"]);
  if (holder.contains("condition")) UpgradeStoredBlock(ConditionFields(), holder["condition"]);
  if (holder.contains("episode")) UpgradeStoredBlock(EpisodeFields(), holder["episode"]);
}

std::string SettleKey(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                      uint64_t seed) {
  nlohmann::json key;
  bool seeded = false;
  AddSettleKey(RobotFields(), robot, key["robot"], seeded);
  AddSettleKey(ConditionFields(), condition, key["condition"], seeded);
  AddSettleKey(EpisodeFields(), episode, key["episode"], seeded);
  if (seeded) key["seed"] = seed;
  return key.dump();
}

Evaluation Evaluate(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                    const Policy& policy, uint64_t seed, SettledCache* cache, std::stop_token stop,
                    const Goal& goal) {
  const auto settled = SettledFor(robot, condition, episode, seed, cache, stop);
  return Control(robot, condition, episode, policy, seed, settled.get(), {}, stop, goal);
}

Trajectory TrajectoryHeader(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            uint64_t seed, double fps) {
  Trajectory trajectory;
  trajectory.fps = fps;
  trajectory.rod_radius_m = robot.rod_radius_m;
  trajectory.payload_radius_m = robot.payload_radius_m;
  trajectory.obstacles = ObstacleLayout(robot, condition, episode, seed);
  trajectory.terrain = TerrainFor(robot, condition, episode, seed);
  return trajectory;
}

Evaluation StreamTrajectory(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            const Policy& policy, uint64_t seed, double fps,
                            const std::function<void(const Frame&)>& on_frame, std::stop_token stop,
                            const Goal& goal) {
  BASE_DEMAND(fps > 0);
  struct Recorder {
    const std::function<void(const Frame&)>* on_frame;
    double fps;
    long next_frame = 0;
    static void Observe(void* context, const World& world, double t_s,
                        const std::array<double, kNumCables>& rest, const SensorReading& sensors) {
      auto* self = static_cast<Recorder*>(context);
      // A frame whenever simulated time reaches the next frame time (within a rounding margin).
      if (t_s + 1e-9 < self->next_frame / self->fps) return;
      Frame frame;
      frame.t_s = t_s;
      for (int n = 0; n < kNumNodes; ++n) frame.nodes[n] = world.NodePosition(n);
      const btVector3& p = world.body(kNumRods).getWorldTransform().getOrigin();
      frame.payload = {p.x(), p.y(), p.z()};
      frame.rest_lengths_m = rest;
      frame.sensors = sensors;
      for (int i = 0; i < kNumCables; ++i) {
        frame.tensions_N[i] = world.cable_tension_N(i);
        frame.cable_lengths_m[i] = world.CableSpan_m(i);
      }
      (*self->on_frame)(frame);
      while (self->next_frame / self->fps <= t_s + 1e-9) ++self->next_frame;
    }
  } recorder{&on_frame, fps};
  const Observer observe{&Recorder::Observe, &recorder};
  const auto settled = SettleRobot(robot, condition, episode, seed, observe, stop);
  return Control(robot, condition, episode, policy, seed, settled.get(), observe, stop, goal);
}

Trajectory RecordTrajectory(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            const Policy& policy, uint64_t seed, double fps, std::stop_token stop,
                            const Goal& goal) {
  Trajectory trajectory = TrajectoryHeader(robot, condition, episode, seed, fps);
  trajectory.evaluation = StreamTrajectory(
      robot, condition, episode, policy, seed, fps,
      [&trajectory](const Frame& frame) { trajectory.frames.push_back(frame); }, stop, goal);
  return trajectory;
}

const base::Fields<Evaluation>& EvaluationFields() {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  static const base::Fields<Evaluation> fields = [] {
    base::Fields<Evaluation> f("What one episode measured (sim::Evaluation).");
    f.Number("distance_m", &Evaluation::distance_m, 0, kInf, "m",
             "horizontal distance of the centre of mass from its settled start to the end of control; 0 "
             "when unstable")
        .Number("path_length_m", &Evaluation::path_length_m, 0, kInf, "m",
                "horizontal path length of the centre of mass during control")
        .Custom(
            "final_com_m", "array", "3 numbers",
            {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}},
            [](const nlohmann::json&, const std::string&, Evaluation&, base::FieldErrors&) {},
            [](const Evaluation& e) { return nlohmann::json(e.final_com_m); }, "m",
            "the centre of mass at the end of control (x, y, z)")
        .Number("rotation_rad", &Evaluation::rotation_rad, 0, kInf, "rad",
                "|integral of the structure's horizontal angular velocity| during control")
        .Integer("face_changes", &Evaluation::face_changes, 0, std::numeric_limits<int>::max(), "",
                 "changes of the set of rod ends touching the ground")
        .Number("rod_axial_spin_rad_s", &Evaluation::rod_axial_spin_rad_s, 0, kInf, "rad/s",
                "mean |axial spin| of the rods during control")
        .Number("airborne_fraction", &Evaluation::airborne_fraction, 0, 1, "",
                "fraction of control samples with no body on the ground")
        .Number("energy_J", &Evaluation::energy_J, 0, kInf, "J",
                "positive work of cable shortening by the motors")
        .Number("peak_tension_N", &Evaluation::peak_tension_N, 0, kInf, "N",
                "largest actuated cable tension during control")
        .Number("peak_motor_speed_m_s", &Evaluation::peak_motor_speed_m_s, 0, kInf, "m/s",
                "largest |d l0/dt| of an actuated cable")
        .Number("stretch_blocked_fraction", &Evaluation::stretch_blocked_fraction, 0, 1, "",
                "cable-steps in which the stretch limit blocked shortening")
        .Number("speed_capped_fraction", &Evaluation::speed_capped_fraction, 0, 1, "",
                "cable-steps after the first second of control in which the speed limit held the motor back")
        .Number(
            "acceleration_capped_fraction", &Evaluation::acceleration_capped_fraction, 0, 1, "",
            "cable-steps after the first second of control in which the acceleration limit held the motor "
            "back")
        .Number("froude_number", &Evaluation::froude_number, 0, kInf, "",
                "the mean speed's Froude number v^2 / (g R) (at most 1 for a ball that stays on the ground)")
        .Number("rotation_rate_rpm", &Evaluation::rotation_rate_rpm, 0, kInf, "rpm",
                "rotation_rad in revolutions per minute of control")
        .Integer("obstacles_touched", &Evaluation::obstacles_touched, 0, std::numeric_limits<int>::max(), "",
                 "distinct obstacles any robot body contacted during control")
        .Number("noise_rest_length_dev_rel", &Evaluation::noise_rest_length_dev_rel, 0, kInf, "",
                "under noise, the RMS of the rest length's deviation from a noiseless twin, per amplitude; 0 "
                "without noise")
        .Number("goal_heading_rad", &Evaluation::goal_heading_rad, -kInf, kInf, "rad",
                "the episode's goal heading (a target's bearing from the start), from +x toward +y; 0 "
                "without a goal")
        .Number("heading_displacement_m", &Evaluation::heading_displacement_m, -kInf, kInf, "m",
                "displacement of the centre of mass along the goal heading (along +x without a goal), "
                "start to end of control; the heading task's fitness")
        .Number("target_progress_m", &Evaluation::target_progress_m, -kInf, kInf, "m",
                "progress toward the target, dist(T, start) - dist(T, end); 0 without a target; the target "
                "task's fitness")
        .Bool("stable", &Evaluation::stable, "false when the simulation became unstable")
        .Unsigned("seed", &Evaluation::seed, std::numeric_limits<uint64_t>::max(), "", "the episode's seed");
    return f;
  }();
  return fields;
}

nlohmann::json ToJson(const Evaluation& e, const Condition& condition, const Episode& episode) {
  nlohmann::json j = EvaluationFields().Write(e);
  j["condition"] = ToJson(condition);
  j["episode"] = ToJson(episode);
  return j;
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
    obstacles.push_back({{"center_m", {o.x_m, o.y_m, o.z_m}}, {"radius_m", o.radius_m}});
  }
  nlohmann::json frames = nlohmann::json::array();
  for (const Frame& f : t.frames) frames.push_back(FrameJson(f));
  return {{"fps", t.fps},
          {"layout", layout},
          {"obstacles", obstacles},
          {"terrain", t.terrain ? TerrainJson(*t.terrain) : nullptr},
          {"frames", frames}};
}

nlohmann::json TerrainJson(const TerrainLayout& terrain) {
  nlohmann::json waves = nlohmann::json::array();
  for (const TerrainWave& w : terrain.waves) {
    waves.push_back({{"k_rad_per_m", {w.kx_rad_per_m, w.ky_rad_per_m}}, {"phase_rad", w.phase_rad}});
  }
  return {{"peak_m", terrain.peak_m},
          {"waves", waves},
          {"cell_m", terrain.cell_m},
          {"extent_m", terrain.extent_m},
          {"samples_per_side", terrain.samples_per_side}};
}

nlohmann::json SensorReadingJson(const SensorReading& r) {
  nlohmann::json contacts = nlohmann::json::array();
  for (int n = 0; n < kNumNodes; ++n) {
    if (r.contacts >> n & 1u) contacts.push_back(n);
  }
  return {{"t_s", r.t_s},
          {"contacts", contacts},
          {"cable_length_m", r.cable_length_m},
          {"cable_tension_N", r.cable_tension_N},
          {"orientation", r.orientation_WB},
          {"rate_rad_s", r.rate_B_rad_s},
          {"specific_force_m_s2", r.specific_force_B_m_s2},
          {"base_face", r.base_face}};
}

nlohmann::json FrameJson(const Frame& f) {
  return {{"t_s", f.t_s},
          {"nodes", f.nodes},
          {"payload", f.payload},
          {"rest_lengths_m", f.rest_lengths_m},
          {"tensions_N", f.tensions_N},
          {"sensors", SensorReadingJson(f.sensors)}};
}

std::vector<std::string> TrajectoryCsvColumns() {
  std::vector<std::string> columns = {"t_s"};
  for (int n = 0; n < kNumNodes; ++n) {
    for (const char* axis : {"x", "y", "z"})
      columns.push_back("node" + std::to_string(n) + "_" + axis + "_m");
  }
  for (const char* axis : {"x", "y", "z"}) columns.push_back(std::string("payload_") + axis + "_m");
  for (int i = 0; i < kNumCables; ++i) columns.push_back("rest_length" + std::to_string(i) + "_m");
  for (int i = 0; i < kNumCables; ++i) columns.push_back("tension" + std::to_string(i) + "_N");
  // The latest sensor reading (docs/model.md, "Sensing").
  columns.push_back("sensed_t_s");
  for (int n = 0; n < kNumNodes; ++n) columns.push_back("contact" + std::to_string(n));
  for (int i = 0; i < kNumCables; ++i) columns.push_back("sensed_length" + std::to_string(i) + "_m");
  for (int i = 0; i < kNumCables; ++i) columns.push_back("sensed_tension" + std::to_string(i) + "_N");
  for (int k = 0; k < 9; ++k)
    columns.push_back("orientation" + std::to_string(k / 3) + std::to_string(k % 3));
  for (const char* axis : {"x", "y", "z"}) columns.push_back(std::string("rate_") + axis + "_rad_s");
  for (const char* axis : {"x", "y", "z"}) columns.push_back(std::string("specific_force_") + axis + "_m_s2");
  columns.push_back("base_face");
  return columns;
}

std::string TrajectoryCsvHeader() {
  std::string out;
  for (const std::string& column : TrajectoryCsvColumns()) {
    if (!out.empty()) out += ',';
    out += column;
  }
  out += '\n';
  return out;
}

void AppendTrajectoryCsvRow(const Frame& f, std::string& out) {
  // A value that is not finite is an empty cell (null in the JSON).
  const auto number = [&](double x) {
    if (std::isfinite(x)) out += base::ShortestNumber(x);
  };
  number(f.t_s);
  const auto cell = [&](double x) {
    out += ',';
    number(x);
  };
  for (const auto& node : f.nodes) {
    for (double x : node) cell(x);
  }
  for (double x : f.payload) cell(x);
  for (double x : f.rest_lengths_m) cell(x);
  for (double x : f.tensions_N) cell(x);
  const SensorReading& r = f.sensors;
  cell(r.t_s);
  for (int n = 0; n < kNumNodes; ++n) out += (r.contacts >> n & 1u) ? ",1" : ",0";
  for (double x : r.cable_length_m) cell(x);
  for (double x : r.cable_tension_N) cell(x);
  for (double x : r.orientation_WB) cell(x);
  for (double x : r.rate_B_rad_s) cell(x);
  for (double x : r.specific_force_B_m_s2) cell(x);
  out += ',' + std::to_string(r.base_face);
  out += '\n';
}

std::string TrajectoryCsv(const Trajectory& t) {
  std::string out = TrajectoryCsvHeader();
  for (const Frame& f : t.frames) AppendTrajectoryCsvRow(f, out);
  return out;
}

}  // namespace sim
