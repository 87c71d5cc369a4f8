// The goal of one episode (objective.task, docs/evaluation.md "Tasks"): none (distance in any direction),
// a heading to roll along, or a target point to roll to. Drawn per episode from the task's declared
// distribution and the episode's seed; closed-loop controllers (sim/controller.h) see it.
#pragma once

#include <array>

namespace sim {

struct Goal {
  enum class Kind { kNone, kHeading, kTarget };
  Kind kind = Kind::kNone;
  double heading_rad = 0.0;          // kHeading: the direction (from +x toward +y); kTarget: its bearing
  std::array<double, 2> target_m{};  // kTarget: the point (x, y) in the world frame
};

// The unit horizontal direction the goal asks for at a centre of mass at (x_m, y_m): the heading; the
// direction to the target (the heading once within 1 mm of it); (1, 0) without a goal.
std::array<double, 2> GoalDirection(const Goal& goal, double x_m, double y_m);

}  // namespace sim
