#include "bare_bullet.h"

#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <memory>
#include <vector>

#include "sim/cable_law.h"
#include "sim/placement.h"

namespace bench {

double BareBulletRollout(const sim::RobotSpec& robot, const sim::Episode& episode,
                         const sim::Policy& policy) {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  world.setGravity(btVector3(0, 0, -robot.gravity_m_per_s2));

  btCapsuleShapeZ rod_shape(robot.rod_radius_m, robot.rod_length_m);
  btSphereShape payload_shape(robot.payload_radius_m);
  btStaticPlaneShape ground_shape(btVector3(0, 0, 1), 0);
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  auto add = [&](btCollisionShape* shape, double mass, const btTransform& X) {
    btVector3 inertia(0, 0, 0);
    if (mass > 0) shape->calculateLocalInertia(mass, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, shape, inertia);
    info.m_startWorldTransform = X;
    info.m_friction = robot.friction;
    info.m_restitution = robot.restitution;
    bodies.push_back(std::make_unique<btRigidBody>(info));
    bodies.back()->setActivationState(DISABLE_DEACTIVATION);
    world.addRigidBody(bodies.back().get());
  };
  const auto nodes = sim::PlacedNodePositions(robot);
  btVector3 centre(0, 0, 0);
  for (int r = 0; r < 6; ++r) {
    const btVector3 a(nodes[2 * r][0], nodes[2 * r][1], nodes[2 * r][2]);
    const btVector3 b(nodes[2 * r + 1][0], nodes[2 * r + 1][1], nodes[2 * r + 1][2]);
    centre += (a + b) / 12;
    add(&rod_shape, robot.rod_mass_kg,
        btTransform(shortestArcQuat(btVector3(0, 0, 1), (b - a).normalized()), (a + b) / 2));
  }
  add(&payload_shape, robot.payload_mass_kg, btTransform(btQuaternion::getIdentity(), centre));
  add(&ground_shape, 0, btTransform::getIdentity());

  const double l_g = robot.cable_length_m();
  double rest[24];
  for (double& r : rest) r = robot.settle_rest_ratio * l_g;
  const double half = robot.rod_length_m / 2, payload_rest = robot.payload_cable_rest_length_m();
  const long settle_steps = std::lround(episode.settle_s / episode.dt_s);
  const long steps = settle_steps + std::lround(episode.duration_s / episode.dt_s);
  const double max_step = 5.0 * episode.dt_s;
  btVector3 p[12], v[12];
  for (long k = 0; k < steps; ++k) {
    for (int r = 0; r < 6; ++r) {
      const btTransform& X = bodies[r]->getWorldTransform();
      const btVector3 axis = X.getBasis().getColumn(2) * half;
      p[2 * r] = X.getOrigin() - axis;
      p[2 * r + 1] = X.getOrigin() + axis;
      v[2 * r] = bodies[r]->getLinearVelocity() - bodies[r]->getAngularVelocity().cross(axis);
      v[2 * r + 1] = bodies[r]->getLinearVelocity() + bodies[r]->getAngularVelocity().cross(axis);
    }
    const double damping = k < settle_steps ? robot.settle_damping_N_s_per_m : robot.damping_N_s_per_m;
    btVector3 f[12];
    for (auto& x : f) x.setZero();
    for (int i = 0; i < 24; ++i) {
      if (k >= settle_steps) {
        const sim::CableSignal& c = policy.cables[i];
        const double t = (k - settle_steps) * episode.dt_s;
        const double target = c.C_m + c.A_m * std::sin(c.omega_rad_s * t + c.phi_rad);
        rest[i] += std::fmax(-max_step, std::fmin(max_step, target - rest[i]));
      }
      const int a = sim::kCables[i][0], b = sim::kCables[i][1];
      const btVector3 d = p[b] - p[a];
      const double l = d.length();
      if (l <= rest[i]) continue;
      const double tension =
          sim::CableTension_N(l - rest[i], (v[b] - v[a]).dot(d) / l, robot.stiffness_N_per_m, damping);
      f[a] += d * (tension / l);
      f[b] -= d * (tension / l);
    }
    const btVector3 pc = bodies[6]->getWorldTransform().getOrigin();
    btVector3 fc(0, 0, 0);
    for (int n : sim::kPayloadNodes) {
      const btVector3 d = p[n] - pc;
      const double l = d.length();
      if (l <= payload_rest) continue;
      const double tension =
          sim::CableTension_N(l - payload_rest, (v[n] - bodies[6]->getLinearVelocity()).dot(d) / l,
                              robot.payload_stiffness_N_per_m, robot.payload_damping_N_s_per_m);
      fc += d * (tension / l);
      f[n] -= d * (tension / l);
    }
    bodies[6]->applyCentralForce(fc);
    for (int r = 0; r < 6; ++r) {
      const btVector3& o = bodies[r]->getWorldTransform().getOrigin();
      bodies[r]->applyForce(f[2 * r], p[2 * r] - o);
      bodies[r]->applyForce(f[2 * r + 1], p[2 * r + 1] - o);
      const btVector3 axis = bodies[r]->getWorldTransform().getBasis().getColumn(2);
      bodies[r]->applyTorque(
          axis * (-robot.rod_axial_damping_N_m_s_per_rad * bodies[r]->getAngularVelocity().dot(axis)));
    }
    world.stepSimulation(episode.dt_s, 0);
  }
  const btVector3 end = bodies[6]->getWorldTransform().getOrigin();
  for (auto& body : bodies) world.removeRigidBody(body.get());
  return std::hypot(end.x() - centre.x(), end.y() - centre.y());
}

}  // namespace bench
