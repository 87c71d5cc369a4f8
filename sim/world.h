// Internal: one rollout's Bullet world with the robot's rods, payload, cables and ground.
#pragma once

#include <LinearMath/btVector3.h>

#include <array>
#include <memory>
#include <vector>

#include "sim/condition.h"
#include "sim/evaluate.h"
#include "sim/placement.h"
#include "sim/robot.h"

class btRigidBody;

namespace sim::internal {

// The centre of mass of all bodies, m, and its velocity, m/s.
struct Com {
  btVector3 p, v;
};

// The state of one node (rod end): world position and velocity.
struct NodeState {
  std::array<double, 3> p_WN;
  std::array<double, 3> v_WN;
};

// How robot bodies collide with the obstacle field: through FieldCollisionAlgorithm (sim/field_collision.h,
// the default), or through Bullet's own compound algorithm, the reference it equals bit for bit at a cost
// that grows with the field. Tests and the benchmark choose it for the Worlds their thread constructs while
// a ScopedFieldCollision lives. The same choice picks how they collide with terrain: through
// TerrainCollisionAlgorithm (sim/terrain_collision.h, the default) or Bullet's convex-concave algorithm,
// which it also equals bit for bit.
enum class FieldCollision { kNearChildren, kBulletCompound };
class ScopedFieldCollision {
 public:
  explicit ScopedFieldCollision(FieldCollision use);
  ~ScopedFieldCollision();
  ScopedFieldCollision(const ScopedFieldCollision&) = delete;
  ScopedFieldCollision& operator=(const ScopedFieldCollision&) = delete;

 private:
  FieldCollision saved_;
};

// Owns a fresh btDiscreteDynamicsWorld with 6 capsule rods, the payload sphere, an optional ground (a
// plane, or a height field of rough terrain) and optional static half-sphere obstacles, and applies the cable
// forces each step. Never reused across rollouts. Thread safety: none (one World per thread).
class World {
 public:
  // Bodies start at rest in the pose given by `nodes` (each rod from its two ends; the payload at the
  // centre of the nodes). `cable_present[i]` false removes actuated cable i.
  // Gravity pulls along the unit vector `down` (GravityDown of the condition: -z unless on a slope). With
  // `terrain` (and robot.ground) the ground is its height field, sampled on its grid, instead of the plane
  // z = 0.
  World(const RobotSpec& robot, const NodePositions& nodes, const std::array<bool, kNumCables>& cable_present,
        const std::vector<Obstacle>& obstacles, const Vector3& down = {0.0, 0.0, -1.0},
        const TerrainLayout* terrain = nullptr);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // Sets every body's pose and velocity (a cached settled state).
  void SetState(const SettledState& state);
  SettledState GetState() const;

  // Reads the current body state: node positions and velocities, and actuated cable lengths between the
  // cables' anchors (RobotSpec::cable_anchor_offset_m).
  void Sense();
  // The physics stage of a control step: applies the cable forces of the cable law (sim/cable_law.h) for
  // the given actuated rest lengths (on the state of the last Sense), the payload cables and the rods'
  // axial damping, then advances exactly one Bullet step of dt_s. Returns false if a force became
  // non-finite (a diverged simulation).
  bool ActuateAndStep(const std::array<double, kNumCables>& rest_lengths_m, double dt_s);

  // As of the last Sense: node i's state, and actuated cable i's length.
  const NodeState& node(int i) const { return nodes_[i]; }
  // Node n's position in the current body state (not only as of the last Sense).
  std::array<double, 3> NodePosition(int n) const;
  double cable_length_m(int i) const { return cable_length_m_[i]; }
  // Actuated cable i's length between its anchors in the current body state (not only as of the last
  // Sense).
  double CableSpan_m(int i) const;
  // As of the last ActuateAndStep: tension of actuated cable i (0 when slack or broken).
  double cable_tension_N(int i) const { return cable_tension_N_[i]; }
  // Total mechanical energy, J: kinetic + cable springs (sim::CableEnergy_J, for the given rest lengths
  // and the cable lengths of the last Sense) + gravity.
  double MechanicalEnergy(const std::array<double, kNumCables>& rest_lengths_m) const;
  // Obstacles (indices into the constructor's list) that any robot body has touched since construction,
  // counted after every step.
  int obstacles_touched() const;
  // Total linear momentum, kg m/s.
  std::array<double, 3> LinearMomentum() const;
  // The centre of mass of all bodies and its velocity, in the current body state.
  Com CentreOfMass() const;
  // The structure's angular velocity in the world frame, rad/s: its angular momentum about the centre of
  // mass `com` (CentreOfMass) divided by its inertia tensor about that point, w = I^-1 L, over all
  // bodies.
  btVector3 StructureAngularVelocity(const Com& com) const;
  // The rod ends in contact with a static body (the ground, the terrain, an obstacle) in the current body
  // state: bit n for node n, set when a contact point of a rod and a static body lies within
  // `max_distance_m` on the rod's end cap at node n (in the last step's contact manifolds).
  uint32_t RodEndContacts(double max_distance_m) const;

  // Bodies: 0..5 rods, 6 payload.
  static constexpr int kNumBodies = kNumRods + 1;
  const btRigidBody& body(int i) const;
  double body_mass_kg(int i) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::array<NodeState, kNumNodes> nodes_{};
  std::array<double, kNumCables> cable_length_m_{};
  std::array<double, kNumCables> cable_dldt_m_s_{};
  std::array<double, kNumCables> cable_tension_N_{};
  // As of the last Sense: unit vector from anchor 0 to anchor 1, and each anchor from its rod's centre.
  std::array<btVector3, kNumCables> cable_direction_{};
  std::array<std::array<btVector3, 2>, kNumCables> anchor_offset_W_{};
};

}  // namespace sim::internal
