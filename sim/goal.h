// The goal of one episode (objective.task, docs/evaluation.md "Tasks"): none (distance in any direction),
// a heading to roll along, or a target point to roll to. Drawn per episode from the task's declared
// distribution and the episode's seed; closed-loop controllers (sim/controller.h) see it.
#pragma once

#include <array>
#include <cstdint>

#include "base/task.h"

namespace sim {

struct Goal {
  enum class Kind { kNone, kHeading, kTarget };
  Kind kind = Kind::kNone;
  double heading_rad = 0.0;          // kHeading: the direction (from +x toward +y); kTarget: its bearing
  std::array<double, 2> target_m{};  // kTarget: the point (x, y) in the world frame
  // kTarget: target_m is an offset from the centre of mass at the start of control, not yet a point of
  // the world frame (DrawGoal's targets); the episode resolves it (ResolveGoal) once the settled start is
  // known, so that what a controller sees is always a world point.
  bool target_from_start = false;
};

// The unit horizontal direction the goal asks for at a centre of mass at (x_m, y_m): the heading; the
// direction to the target (the heading once within 1 mm of it); (1, 0) without a goal.
std::array<double, 2> GoalDirection(const Goal& goal, double x_m, double y_m);

// The goal of the episode seeded `seed` under `task` (base/task.h): none for distance; for heading the
// heading heading_rad + 2 pi k / goal_headings + u (k uniform in {0, ..., goal_headings - 1}, u uniform in
// [-heading_jitter_rad, heading_jitter_rad], drawn from the seed's goal stream, which no other draw of the
// episode uses); for target that heading as its bearing and the target target_distance_m along it from
// the start (target_from_start). Pure: the same task and seed give the same goal, bit for bit.
Goal DrawGoal(const base::Task& task, uint64_t seed);

// `goal` with a target from the start made a world point, for a start of control at (x_m, y_m); any
// other goal as it is.
Goal ResolveGoal(const Goal& goal, double start_x_m, double start_y_m);

}  // namespace sim
