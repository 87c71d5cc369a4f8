#include "sim/goal.h"

#include <cmath>
#include <numbers>

#include "sim/rng.h"

namespace sim {

namespace {

// The stream of the evaluation seed the goal is drawn from, distinct from the jitter, noise and obstacle
// streams (evaluate.cc, condition.cc): the goal of an episode never shares a draw with its perturbations.
constexpr uint64_t kGoalStream = 0xa54ff53a5f1d36f1ULL;
// Within this distance of its target a goal asks for its heading (the direction to the target is not
// defined at it).
constexpr double kAtTarget_m = 1e-3;

}  // namespace

std::array<double, 2> GoalDirection(const Goal& goal, double x_m, double y_m) {
  switch (goal.kind) {
    case Goal::Kind::kNone:
      return {1.0, 0.0};
    case Goal::Kind::kHeading:
      return {std::cos(goal.heading_rad), std::sin(goal.heading_rad)};
    case Goal::Kind::kTarget: {
      const double dx = goal.target_m[0] - x_m, dy = goal.target_m[1] - y_m;
      const double r = std::hypot(dx, dy);
      if (!(r > kAtTarget_m)) return {std::cos(goal.heading_rad), std::sin(goal.heading_rad)};
      return {dx / r, dy / r};
    }
  }
  return {1.0, 0.0};
}

Goal DrawGoal(const base::Task& task, uint64_t seed) {
  if (task.kind == base::TaskKind::kDistance) return {};
  // The heading: the first one, turned by k of goal_headings equal steps and jittered.
  internal::Rng rng(seed ^ kGoalStream);
  double heading_rad = task.heading_rad;
  if (task.goal_headings > 1) {
    const auto k = static_cast<double>(rng.UniformInt(static_cast<uint64_t>(task.goal_headings)));
    heading_rad += 2.0 * std::numbers::pi * k / task.goal_headings;
  }
  if (task.heading_jitter_rad > 0)
    heading_rad += rng.Uniform(-task.heading_jitter_rad, task.heading_jitter_rad);
  Goal goal;
  goal.heading_rad = heading_rad;
  if (task.kind == base::TaskKind::kHeading) {
    goal.kind = Goal::Kind::kHeading;
    return goal;
  }
  goal.kind = Goal::Kind::kTarget;
  goal.target_m = {task.target_distance_m * std::cos(heading_rad),
                   task.target_distance_m * std::sin(heading_rad)};
  goal.target_from_start = true;
  return goal;
}

Goal ResolveGoal(const Goal& goal, double start_x_m, double start_y_m) {
  if (goal.kind != Goal::Kind::kTarget || !goal.target_from_start) return goal;
  Goal resolved = goal;
  resolved.target_m = {start_x_m + goal.target_m[0], start_y_m + goal.target_m[1]};
  resolved.target_from_start = false;
  return resolved;
}

}  // namespace sim
