#include "sim/placement.h"

#include <algorithm>
#include <cmath>

#include "base/demand.h"
#include "sim/sensors.h"

namespace sim {

NodePositions PlacedNodePositions(const RobotSpec& robot, int face) {
  BASE_DEMAND(face >= 0 && face < kNumTriangles);
  NodePositions nodes = RestNodePositions(robot.rod_length_m);
  // Outward normal of the triangle: its centroid direction, by the triangle's three-fold symmetry about
  // that axis. Rotate it onto -z by the shortest arc (Rodrigues' formula).
  double n[3] = {0, 0, 0};
  for (int node : kFaces[face]) {
    for (int k = 0; k < 3; ++k) n[k] += nodes[node][k];
  }
  const double norm = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (double& x : n) x /= norm;
  // Axis = n x (-z) = (-n_y, n_x, 0); cos(angle) = n . (-z) = -n_z.
  double axis[3] = {-n[1], n[0], 0};
  const double sin_a = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1]);
  const double cos_a = -n[2];
  if (sin_a > 0) {
    for (double& x : axis) x /= sin_a;
  }
  for (auto& p : nodes) {
    const double k_dot_p = axis[0] * p[0] + axis[1] * p[1] + axis[2] * p[2];
    const double k_cross_p[3] = {axis[1] * p[2] - axis[2] * p[1], axis[2] * p[0] - axis[0] * p[2],
                                 axis[0] * p[1] - axis[1] * p[0]};
    std::array<double, 3> q;
    for (int k = 0; k < 3; ++k) q[k] = p[k] * cos_a + k_cross_p[k] * sin_a + axis[k] * k_dot_p * (1 - cos_a);
    p = q;
  }
  // Lowest point: a rod end's cap, rod_radius_m below the lowest node.
  double min_z = nodes[0][2];
  for (const auto& p : nodes) min_z = std::min(min_z, p[2]);
  const double lift_m = robot.drop_height_m + robot.rod_radius_m - min_z;
  for (auto& p : nodes) p[2] += lift_m;
  return nodes;
}

}  // namespace sim
