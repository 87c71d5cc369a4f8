// What an episode's fitness measures (objective.task; docs/evaluation.md "Tasks"), declared once for optim,
// whose ObjectiveSpec nests it, and sim, which draws each episode's goal from it (sim::DrawGoal) and
// measures the episode against it (sim::TaskFitness_m):
//   - distance: the horizontal distance the centre of mass rolls, in any direction (the default);
//   - heading:  the displacement of the centre of mass along the episode's goal heading (can be negative);
//   - target:   the progress toward a target point, |T - start| - |T - end|, where the target T lies
//               target_distance_m from the start of control along the episode's goal heading.
// The goal heading of an episode is heading_rad + 2 pi k / goal_headings + u, with k uniform in
// {0, ..., goal_headings - 1} and u uniform in [-heading_jitter_rad, heading_jitter_rad], both drawn from
// the episode's seed: one policy can so be trained to steer.
#pragma once

#include <numbers>

#include "base/fields.h"

namespace base {

enum class TaskKind { kDistance, kHeading, kTarget };

// The `objective.task` block. A value.
struct Task {
  TaskKind kind = TaskKind::kDistance;
  double heading_rad = 0.0;         // the first goal heading, from +x toward +y (heading, target)
  int goal_headings = 1;            // [-] headings spread evenly over the circle (1: heading_rad only)
  double heading_jitter_rad = 0.0;  // half-width of the uniform jitter added to the drawn heading
  double target_distance_m = 20.0;  // target: the target's distance from the start of control
  friend bool operator==(const Task&, const Task&) = default;
};

// The most goal headings a task spreads over the circle.
inline constexpr int kMaxGoalHeadings = 3600;
// The farthest target from the start (the simulation's sane box is 1e4 m).
inline constexpr double kMaxTargetDistance_m = 1000.0;

// The declaration of the task block: its parser, echo, schema and doc rows.
inline const Fields<Task>& TaskFields() {
  constexpr double kPi = std::numbers::pi;
  static const Fields<Task> fields = [] {
    Fields<Task> f(
        "What an episode's fitness measures (docs/evaluation.md \"Tasks\"): the distance rolled, the "
        "displacement along a goal heading, or the progress toward a target; the goal may be drawn per "
        "episode from its seed.");
    f.Enum(
         "kind", &Task::kind,
         {{"distance", TaskKind::kDistance}, {"heading", TaskKind::kHeading}, {"target", TaskKind::kTarget}},
         "distance: the horizontal distance rolled; heading: the displacement along the goal heading (can "
         "be negative); target: the progress toward the target T, dist(T, start) - dist(T, end)")
        .Number("heading_rad", &Task::heading_rad, -2 * kPi, 2 * kPi, "rad",
                "the first goal heading, from +x toward +y (heading and target)")
        .Integer("goal_headings", &Task::goal_headings, 1, kMaxGoalHeadings, "",
                 "goal headings heading_rad + 2 pi k / goal_headings, k drawn uniformly from the episode's "
                 "seed (1: always heading_rad)")
        .Number("heading_jitter_rad", &Task::heading_jitter_rad, 0, kPi, "rad",
                "a uniform draw in [-heading_jitter_rad, heading_jitter_rad] added to the goal heading")
        .Number("target_distance_m", &Task::target_distance_m, 0.1, kMaxTargetDistance_m, "m",
                "target: the target lies this far from the start of control along the goal heading");
    return f;
  }();
  return fields;
}

// Whether two episodes of one policy can have different goals: the goal is drawn per episode (more than
// one goal heading, or a jitter) for a task that has one (not distance).
inline bool GoalDrawnPerEpisode(const Task& task) {
  return task.kind != TaskKind::kDistance && (task.goal_headings > 1 || task.heading_jitter_rad > 0);
}

}  // namespace base
