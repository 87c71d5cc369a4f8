// Internal: where the robot starts (DESIGN.md §4 placement).
#pragma once

#include <array>

#include "sim/robot.h"

namespace sim {

// The rest geometry rotated so that closed cable triangle `face` (kFaces[face], 0..7; triangle 0 is nodes
// 0, 4, 10) lies flat facing the ground, translated so that the structure's centre is above the origin and
// its lowest point (a rod end's cap) is `drop_height_m` above the ground.
NodePositions PlacedNodePositions(const RobotSpec& robot, int face = 0);

}  // namespace sim
