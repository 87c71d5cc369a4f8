// Shared helpers of the sim tests: distorted starts, geometry measures, random genomes.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <array>
#include <cmath>
#include <vector>

#include "sim/evaluate.h"
#include "sim/placement.h"
#include "sim/rng.h"
#include "sim/world.h"

namespace sim::testing {

inline std::array<bool, kNumCables> AllCables() {
  std::array<bool, kNumCables> present;
  present.fill(true);
  return present;
}

inline std::array<double, kNumCables> SettleRestLengths(const RobotSpec& robot) {
  std::array<double, kNumCables> rest;
  rest.fill(robot.settle_rest_length_m());
  return rest;
}

// The rest geometry with each parallel pair squeezed to `pair_separation_ratio` x L apart and every node
// then moved by up to `max_move_m` in a random direction (the World rebuilds each rod from its ends).
inline NodePositions DistortedNodes(double rod_length_m, double pair_separation_ratio, double max_move_m,
                                    uint64_t seed) {
  NodePositions nodes = OctahedronNodePositions(rod_length_m, pair_separation_ratio * rod_length_m);
  internal::Rng rng(seed);
  for (auto& p : nodes) {
    double d[3];
    do {
      for (double& x : d) x = rng.Uniform(-1.0, 1.0);
    } while (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 1.0);
    for (int k = 0; k < 3; ++k) p[k] += max_move_m * d[k];
  }
  return nodes;
}

inline double Distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

// Distance between the axes of the two (parallel) rods of pair p: rods 0-1, 2-3, 4-5 are pairs.
inline double PairSeparation(const internal::World& world, int pair) {
  const btVector3 a = world.body(2 * pair).getWorldTransform().getOrigin();
  const btVector3 b = world.body(2 * pair + 1).getWorldTransform().getOrigin();
  const btVector3 axis = world.body(2 * pair).getWorldTransform().getBasis().getColumn(2);
  const btVector3 d = b - a;
  return (d - axis * d.dot(axis)).length();
}

inline std::vector<double> RandomGenome(internal::Rng& rng, int size = kGenomeSize) {
  std::vector<double> genome(size);
  for (double& g : genome) g = rng.Uniform();
  return genome;
}

// Bitwise equality of two evaluations, field by field.
inline bool SameBits(const Evaluation& a, const Evaluation& b) {
  return a.distance_m == b.distance_m && a.path_length_m == b.path_length_m &&
         a.final_com_m == b.final_com_m && a.rotation_rad == b.rotation_rad &&
         a.face_changes == b.face_changes && a.rod_axial_spin_rad_s == b.rod_axial_spin_rad_s &&
         a.energy_J == b.energy_J && a.peak_tension_N == b.peak_tension_N &&
         a.peak_motor_speed_m_s == b.peak_motor_speed_m_s &&
         a.stretch_blocked_fraction == b.stretch_blocked_fraction &&
         a.speed_capped_fraction == b.speed_capped_fraction &&
         a.acceleration_capped_fraction == b.acceleration_capped_fraction &&
         a.froude_number == b.froude_number && a.rotation_rate_rpm == b.rotation_rate_rpm &&
         a.stable == b.stable && a.airborne_fraction == b.airborne_fraction &&
         a.obstacles_touched == b.obstacles_touched &&
         a.noise_rest_length_dev_rel == b.noise_rest_length_dev_rel &&
         a.goal_heading_rad == b.goal_heading_rad && a.heading_displacement_m == b.heading_displacement_m &&
         a.target_progress_m == b.target_progress_m;
}

}  // namespace sim::testing
