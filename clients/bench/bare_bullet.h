// A bare Bullet rollout of the same robot, written without any of sim/'s abstractions: the baseline that
// `tensegrity bench` compares one evaluation against.
#pragma once

#include "sim/evaluate.h"

namespace bench {

// Steps settle_s + duration_s of the robot of `robot` driven by `policy` in one plain loop: the same
// bodies, shapes, springs, motor rate limit and axial damping as sim::Evaluate, but no measurements,
// no state checks and no settled-state handling. Returns the final xy distance of the payload so that
// the work cannot be optimised away.
double BareBulletRollout(const sim::RobotSpec& robot, const sim::Episode& episode, const sim::Policy& policy);

}  // namespace bench
