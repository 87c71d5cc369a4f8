// The six-rod ball tensegrity of DESIGN.md §4 as an immutable, serialisable value, and its topology.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <vector>

#include "sim/error.h"

namespace sim {

inline constexpr int kNumRods = 6;
inline constexpr int kNumNodes = 12;   // rod ends; node 2r and 2r+1 are the ends of rod r
inline constexpr int kNumCables = 24;  // actuated cables
inline constexpr int kNumPayloadCables = 8;
inline constexpr int kNumTriangles = 8;

// Node pairs of the 24 actuated cables; cable i is kCables[i] (DESIGN.md §4).
extern const std::array<std::array<int, 2>, kNumCables> kCables;
// Nodes that hold the payload cables (ends of the y- and x-parallel rods).
extern const std::array<int, kNumPayloadCables> kPayloadNodes;
// The 8 closed cable triangles: each lists 3 cable indices; every cable is in exactly one.
extern const std::array<std::array<int, 3>, kNumTriangles> kTriangles;

// Every physical parameter of the robot and its world. Defaults are DESIGN.md §4; every field can be
// overridden by the `robot` block of a job. Thread safety: constant.
struct RobotSpec {
  double rod_length_m = 10.0;
  double rod_radius_m = 0.25;
  double rod_mass_kg = 10.0;
  double payload_radius_m = 1.0;
  double payload_mass_kg = 20.0;
  double stiffness_N_per_m = 2000.0;
  double damping_N_s_per_m = 50.0;
  // Actuated cable damping while settling only (controller off). The settle is an artificial phase that
  // only has to reach the resting equilibrium; with c = 50 the robot still rocks on its resting face at
  // 2-4 cm/s after 5 s, with 200 it is at rest (< 1 cm/s). Control uses damping_N_s_per_m.
  double settle_damping_N_s_per_m = 200.0;
  double payload_stiffness_N_per_m = 2000.0;
  double payload_damping_N_s_per_m = 50.0;
  double payload_rest_ratio = 0.99;  // [-] of the centre-to-end distance sqrt(5)/4 L
  double settle_rest_ratio = 0.85;   // [-] of l_g, actuated rest length while settling
  double rod_axial_damping_N_m_s_per_rad = 1.0;
  double friction = 1.0;           // [-] ground and bodies
  double restitution = 0.0;        // [-]
  double gravity_m_per_s2 = 9.81;  // magnitude, along -z
  double drop_height_m = 0.02;     // lowest point above the ground at placement
  bool ground = true;              // false: no ground plane (form-finding tests)
  double max_stretch = 0.25;       // [-] (l - l0)/l0 above which the motor never shortens

  // The robot as simulated during the settle phase (settle damping in place of the cable damping).
  RobotSpec Settling() const {
    RobotSpec settling = *this;
    settling.damping_N_s_per_m = settle_damping_N_s_per_m;
    return settling;
  }

  // Geometric cable length in the rest geometry, sqrt(6)/4 L.
  double cable_length_m() const;
  // Payload cable rest length, payload_rest_ratio * sqrt(5)/4 L.
  double payload_cable_rest_length_m() const;
};

// Node positions of the expanded octahedron centred at the origin (DESIGN.md §4), in metres.
std::array<std::array<double, 3>, kNumNodes> RestNodePositions(double rod_length_m);
// The same layout with the two rods of each parallel pair `pair_separation_m` apart (L/2 at rest).
std::array<std::array<double, 3>, kNumNodes> OctahedronNodePositions(double rod_length_m,
                                                                     double pair_separation_m);

// JSON with every field. Parsing starts from the defaults, applies the given keys, and rejects unknown
// keys, wrong types and out-of-range values with an Error naming `prefix.key`.
nlohmann::json ToJson(const RobotSpec& robot);
Result<RobotSpec> RobotFromJson(const nlohmann::json& j, const std::string& prefix = "robot");

}  // namespace sim
