// One episode of DESIGN.md §6: settle, control, measure. Also the trajectory recorder.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "base/task.h"
#include "sim/condition.h"
#include "sim/goal.h"
#include "sim/policy.h"
#include "sim/robot.h"
#include "sim/sensors.h"

namespace sim {

// What one evaluation measured (DESIGN.md §12). When `stable` is false, distance_m is 0.
struct Evaluation {
  double distance_m = 0.0;                // xy distance of the centre of mass, start to end of control
  double path_length_m = 0.0;             // xy path length of the centre of mass during control
  std::array<double, 3> final_com_m{};    // centre of mass at the end of control
  double rotation_rad = 0.0;              // |integral of the structure's horizontal angular velocity|
  int face_changes = 0;                   // changes of the set of rod ends touching the ground
  double rod_axial_spin_rad_s = 0.0;      // mean |axial spin| of the rods during control
  double airborne_fraction = 0.0;         // [-] fraction of control samples with no body on the ground
  double energy_J = 0.0;                  // positive work of cable shortening by the motors
  double peak_tension_N = 0.0;            // largest actuated cable tension during control
  double peak_motor_speed_m_s = 0.0;      // largest |d l0/dt| of an actuated cable
  double stretch_blocked_fraction = 0.0;  // [-] cable-steps in which the stretch limit blocked shortening
  // [-] Cable-steps after the first kCapWarmup_s of control in which the speed limit, or the acceleration
  // limit, held the motor back (the start, when every motor leaves the settled rest length, not counted).
  double speed_capped_fraction = 0.0;
  double acceleration_capped_fraction = 0.0;
  // [-] The mean speed's Froude number v^2 / (g R), v = distance_m / duration, R = RollingRadius_m: a
  // ball that stays on the ground has at most 1 (docs/model.md, "How fast this ball can roll").
  double froude_number = 0.0;
  double rotation_rate_rpm = 0.0;  // rotation_rad in revolutions per minute of control
  int obstacles_touched = 0;       // distinct obstacles any robot body contacted during control
  // [-] Under noise: the RMS over control steps and present cables with A_i > 0 of (l0 - l0') / A_i, where
  // l0' is the rest length of a noiseless twin of the motor (same model and cable lengths, target without
  // noise). 0 without noise.
  double noise_rest_length_dev_rel = 0.0;
  // The episode's goal and how the centre of mass moved against it (docs/evaluation.md "Tasks"), start to
  // end of control: the goal heading (a target's bearing from the start; 0 without a goal), the
  // displacement along it (along +x without a goal; negative when the ball rolled away from it) and the
  // progress toward the target |T - start| - |T - end| (0 without a target). 0 when unstable.
  double goal_heading_rad = 0.0;
  double heading_displacement_m = 0.0;
  double target_progress_m = 0.0;
  bool stable = true;
  // The stop token was raised before the episode ended: the measurements are incomplete and callers
  // discard the evaluation (it is never stored, counted or reported).
  bool stopped = false;
  uint64_t seed = 0;
};

// The control time at the start of an episode not counted at the motor caps (speed_capped_fraction), s.
inline constexpr double kCapWarmup_s = 1.0;

// The radius the ball rolls on: the distance from its centre to a rod end in the rest geometry,
// sqrt(5)/4 L (5.59 m by default). The unit of the Froude number.
inline double RollingRadius_m(const RobotSpec& robot) { return std::sqrt(5.0) / 4.0 * robot.rod_length_m; }

// The Froude number of a distance d covered in an episode's control time T is (d / T)^2 / (g R), R =
// RollingRadius_m: d^2 times this factor, 1 / (T^2 g R) [1/m^2] (0 when T or g is 0). The one formula
// behind every Froude number (evaluations, tests, history rows).
inline double FroudePerSquareMetre(const RobotSpec& robot, const Episode& episode) {
  const double scale =
      episode.duration_s * episode.duration_s * robot.gravity_m_per_s2 * RollingRadius_m(robot);
  return scale > 0 ? 1.0 / scale : 0.0;
}

// The declaration of what an evaluation reports, once: ToJson writes it and the OpenAPI document's
// EvaluationResult schema is its RecordSchema (every member always present).
const base::Fields<Evaluation>& EvaluationFields();

// JSON of an evaluation (EvaluationFields), with the condition and episode echoed (DESIGN.md §12).
nlohmann::json ToJson(const Evaluation& evaluation, const Condition& condition, const Episode& episode);

// Whether two evaluations of one policy on different seeds can differ under this robot, condition and
// episode: whether any of their fields is stochastic at its value, as each field declares it
// (sim/field_effect.h): actuation noise, start jitter, obstacles without a layout_seed. When false, an
// evaluation does not depend on its seed, bit for bit. The optimiser's `noisy` (docs/algorithms.md).
// With a `task` whose goal is drawn per episode (base::GoalDrawnPerEpisode) two evaluations differ too.
bool Stochastic(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                const base::Task& task = {});

// The fitness of an evaluation under `task` (the task whose goal the episode had): distance_m for
// distance, heading_displacement_m for heading, target_progress_m for target. The one definition behind an
// optimisation's objective, a held-out test and an evaluation job's fitness summary.
double TaskFitness_m(const base::Task& task, const Evaluation& evaluation);

// A stored job spec, evaluation spec or policy in today's terms: its "robot", "condition" and "episode"
// objects (those present) get the value each field added since meant for a block stored without it
// (sim/field_effect.h, StoredWithoutMeans: the Bullet capsule-box rod inertia, no control ramp), so that
// what was trained before a field existed re-evaluates as it was trained.
void UpgradeStoredBlocks(nlohmann::json& holder);

// The settled-state cache's key of an evaluation: the JSON of every field of the robot, condition and
// episode that the settle depends on, as each field declares it (the robot but its control damping and
// stretch limit, the broken cables, the start jitter, settle_s and dt_s), plus `seed` when one of them is
// stochastic at its value (start jitter).
std::string SettleKey(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                      uint64_t seed);

// Body poses and velocities of a settled robot: the state after the settle phase. Depends only on the
// fields SettleKey holds.
struct SettledState {
  struct Body {
    std::array<double, 3> p_WB;  // position, m
    std::array<double, 9> R_WB;  // orientation matrix, row-major (kept whole: a quaternion
                                 // round trip would change the state by an ulp)
    std::array<double, 3> v_WB;  // linear velocity, m/s
    std::array<double, 3> w_WB;  // angular velocity, rad/s
  };
  std::vector<Body> bodies;  // 6 rods then the payload
  bool stable = true;        // false if the settle itself diverged
};

// A cache of settled states keyed by what they depend on. It holds at most `capacity` states and forgets
// the oldest first: under start jitter every seed settles differently, so a long-running daemon would
// otherwise keep one state per evaluation (a few KB each with its key). Forgetting changes no result (a state
// is settled again, bit-identically). Thread safety: basic (internally locked; one cache may be shared by all
// threads of a pool).
class SettledCache {
 public:
  static constexpr size_t kDefaultCapacity = 4096;
  explicit SettledCache(size_t capacity = kDefaultCapacity) : capacity_(std::max<size_t>(capacity, 1)) {}

  std::shared_ptr<const SettledState> Find(const std::string& key) const;
  void Insert(const std::string& key, std::shared_ptr<const SettledState> state);
  size_t size() const;

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  using States = std::map<std::string, std::shared_ptr<const SettledState>>;
  States states_;
  std::deque<States::iterator> inserted_;  // the entries of states_, oldest first (map iterators stay valid)
};

// Runs one episode of `policy` from a fresh Bullet world and returns what it measured. `seed` drives the
// actuation noise and start jitter. `goal` is the episode's goal (DrawGoal; a target from the start is
// resolved at the settled start), which the evaluation measures the episode against. `cache` may be null
// (then the settle is always simulated); results are bit-identical with and without it. `stop` is checked
// every kStopCheckSteps physics steps (settle and control); once it is raised the episode ends early with
// `stopped` set (a stopped settle is not cached). Thread safety: constant (any number of concurrent calls).
Evaluation Evaluate(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                    const Policy& policy, uint64_t seed, SettledCache* cache = nullptr,
                    std::stop_token stop = {}, const Goal& goal = {});

// Physics steps between two checks of a stop token: 256 steps of 1 ms take about 3 ms of CPU.
inline constexpr long kStopCheckSteps = 256;

// Frames of the 12 nodes and the payload from the drop to the end of control, `fps` per second, t_s from
// the drop. The control part is the same simulation as Evaluate's.
struct Frame {
  double t_s;
  std::array<std::array<double, 3>, kNumNodes> nodes;
  std::array<double, 3> payload;
  std::array<double, kNumCables> rest_lengths_m;
  std::array<double, kNumCables> tensions_N;       // as of the last step (0 at the drop)
  std::array<double, kNumCables> cable_lengths_m;  // between the anchors (not in the JSON)
  SensorReading sensors;                           // the latest reading as of the frame
};
// A recorded episode with what a viewer needs to draw it: the rod and payload radii (the topology is
// kCables and kPayloadNodes), the obstacle layout of the control phase and the terrain (none on flat
// ground).
struct Trajectory {
  double fps;
  double rod_radius_m = 0.0;
  double payload_radius_m = 0.0;
  std::vector<Obstacle> obstacles;
  std::optional<TerrainLayout> terrain;
  std::vector<Frame> frames;
  Evaluation evaluation;
};
// Records the frames of one episode. `stop` and `goal` as for Evaluate: once `stop` is raised, the
// recording ends early with `evaluation.stopped` set (the frames are then incomplete).
Trajectory RecordTrajectory(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            const Policy& policy, uint64_t seed, double fps, std::stop_token stop = {},
                            const Goal& goal = {});
// The same episode, each frame handed to `on_frame` as soon as it is recorded (on the calling thread)
// instead of kept: for replies that stream frames, whose memory must not grow with the episode. Returns
// what the episode measured. RecordTrajectory is this with a sink that keeps every frame.
Evaluation StreamTrajectory(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            const Policy& policy, uint64_t seed, double fps,
                            const std::function<void(const Frame&)>& on_frame, std::stop_token stop = {},
                            const Goal& goal = {});
// What a trajectory holds besides its frames (fps, radii, obstacle layout), as RecordTrajectory gives it.
Trajectory TrajectoryHeader(const RobotSpec& robot, const Condition& condition, const Episode& episode,
                            uint64_t seed, double fps);
// A terrain as the trajectory's JSON has it: {"peak_m", "waves": [{"k_rad_per_m": [kx, ky], "phase_rad"}],
// "cell_m", "extent_m", "samples_per_side"}, from which h = peak_m sum cos(kx x + ky y + phase_rad)
// (TerrainHeight_m) and the physics grid (samples cell_m apart over [-extent_m, extent_m]^2) follow.
nlohmann::json TerrainJson(const TerrainLayout& terrain);
// One frame as the trajectory's JSON has it: {"t_s", "nodes", "payload", "rest_lengths_m", "tensions_N",
// "sensors"}, the sensors as SensorReadingJson.
nlohmann::json FrameJson(const Frame& frame);
// A sensor reading's JSON: {"t_s", "contacts" (the touching rod ends' node indices), "cable_length_m",
// "cable_tension_N", "orientation" (row-major, body to world), "rate_rad_s", "specific_force_m_s2" (both in
// the body frame), "base_face"}.
nlohmann::json SensorReadingJson(const SensorReading& reading);
// One frame as a row of TrajectoryCsv (with its newline).
void AppendTrajectoryCsvRow(const Frame& frame, std::string& out);
// TrajectoryCsv's header row (with its newline).
std::string TrajectoryCsvHeader();
// {"fps", "layout": {"rods", "cables", "payload_cables", "rod_radius_m", "payload_radius_m"},
//  "obstacles": [{"center_m", "radius_m"}], "terrain": null or TerrainJson, "frames": [...]} (DESIGN.md
//  §12).
nlohmann::json ToJson(const Trajectory& trajectory);
// The frames as CSV, one row per frame: t_s, node{i}_x_m, node{i}_y_m, node{i}_z_m (i = 0..11),
// payload_x_m, payload_y_m, payload_z_m, rest_length{j}_m (j = 0..23), tension{j}_N (j = 0..23), then the
// latest sensor reading: sensed_t_s, contact{i} (0 or 1), sensed_length{j}_m, sensed_tension{j}_N,
// orientation{r}{c}, rate_{x,y,z}_rad_s, specific_force_{x,y,z}_m_s2, base_face; numbers
// in the shortest exact form (as the JSON has them; one not finite is empty). The header names come from
// TrajectoryCsvColumns.
std::vector<std::string> TrajectoryCsvColumns();
std::string TrajectoryCsv(const Trajectory& trajectory);

}  // namespace sim
