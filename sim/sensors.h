// What a real ball tensegrity can measure, simulated (docs/model.md, "Sensing"): rod-end ground contacts,
// each actuated cable's length and tension, the payload's IMU (orientation, angular rate, specific force)
// and the base face. Sensors are read at a declared rate (zero-order hold between readings) with optional
// noise drawn from the evaluation seed's own stream; closed-loop controllers (sim/controller.h) act on
// readings only, and trajectories record them.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "sim/robot.h"

namespace sim {

namespace internal {
class World;
}

// The 20 faces of the icosahedron the 12 rod ends span: faces 0..7 are the closed cable triangles (in
// kTriangles' order, nodes ascending), faces 8..19 the open ones (two cables and the gap between the ends
// of a parallel rod pair). Each lists its 3 nodes.
extern const std::array<std::array<int, 3>, 20> kFaces;
inline constexpr int kNumFaces = 20;

// The `sensors` block of a condition: the rate and the noise of every sensor. Noise is Gaussian, drawn
// per reading and per channel from the evaluation seed (stochastic when any is > 0).
struct SensorSpec {
  double rate_hz = 100.0;                 // readings per second of control (<= 1 / dt_s: at most every step)
  double length_noise_m = 0.0;            // sd of each cable length reading
  double tension_noise_rel = 0.0;         // sd of each tension reading, as a fraction of it
  double orientation_noise_rad = 0.0;     // sd of a small random rotation applied to the IMU's orientation
  double rate_noise_rad_s = 0.0;          // sd of each gyro axis
  double accel_noise_m_s2 = 0.0;          // sd of each accelerometer axis
  double contact_miss_probability = 0.0;  // chance that a touching rod end reads as not touching
};

// One reading of every sensor, taken at control time t_s.
struct SensorReading {
  double t_s = 0.0;
  uint32_t contacts = 0;  // bit n set: rod end n touches the ground (or an obstacle)
  std::array<double, kNumCables> cable_length_m{};   // between the anchors (0 for a broken cable)
  std::array<double, kNumCables> cable_tension_N{};  // 0 for a broken or slack cable
  std::array<double, 9> orientation_WB{};            // payload body -> world rotation, row-major
  std::array<double, 3> rate_B_rad_s{};              // payload angular velocity in its body frame
  std::array<double, 3> specific_force_B_m_s2{};     // accelerometer: (a - g) in the body frame
  int base_face = 0;  // the face of kFaces whose outward normal (from the orientation and the rest
                      // geometry) points most nearly along gravity
};

struct Episode;

// The sensors of one episode (settle and control phases). Observe is called once per physics step, right
// after World::Sense and before the motor stage, with the time of that state; it takes a fresh reading when
// the time reaches the next reading time (every 1 / rate_hz from t = 0 of the phase, at most every step)
// and otherwise holds the last one. The accelerometer differentiates the payload's velocity over the last
// step, so Observe must see every step. Deterministic in (robot, spec, seed). Thread safety: none.
class Sensors {
 public:
  Sensors(const RobotSpec& robot, const SensorSpec& spec, const std::array<bool, kNumCables>& present,
          const Vector3& gravity_down, double dt_s, uint64_t seed);
  ~Sensors();
  Sensors(const Sensors&) = delete;
  Sensors& operator=(const Sensors&) = delete;

  // Returns true when this call took a fresh reading.
  bool Observe(const internal::World& world, double t_s);
  const SensorReading& reading() const { return reading_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  SensorReading reading_;
};

}  // namespace sim
