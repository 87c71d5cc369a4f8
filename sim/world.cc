#include "sim/world.h"

#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "base/demand.h"
#include "sim/cable_law.h"
#include "sim/field_collision.h"
#include "sim/terrain_collision.h"
#include "sim/terrain_grid.h"

namespace sim::internal {
namespace {

btVector3 V(const std::array<double, 3>& a) { return btVector3(a[0], a[1], a[2]); }
std::array<double, 3> A(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

thread_local FieldCollision field_collision = FieldCollision::kNearChildren;

}  // namespace

ScopedFieldCollision::ScopedFieldCollision(FieldCollision use) : saved_(field_collision) {
  field_collision = use;
}
ScopedFieldCollision::~ScopedFieldCollision() { field_collision = saved_; }

struct World::Impl {
  RobotSpec robot;
  std::array<bool, kNumCables> cable_present{};
  double half_length_m = 0.0;  // node offset from the rod centre along its axis
  // Actuated cable anchors in their rods' body frames: anchor_B[i][e] for end e of cable i.
  std::array<std::array<btVector3, 2>, kNumCables> anchor_B;
  btVector3 up{0, 0, 1};  // against gravity (a unit vector): potential energy is m g (up . position)

  btDefaultCollisionConfiguration collision_config;
  btCollisionDispatcher dispatcher{&collision_config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &collision_config};

  std::unique_ptr<btCapsuleShapeZ> rod_shape;
  std::unique_ptr<btSphereShape> payload_shape;
  std::unique_ptr<btStaticPlaneShape> ground_shape;
  // Rough terrain in place of the ground plane: the height field's samples (the shape reads them, it does
  // not copy them) and the shape.
  std::vector<double> terrain_heights_m;
  std::unique_ptr<btHeightfieldTerrainShape> terrain_shape;
  // The obstacle field: one static body whose compound shape holds a sphere per obstacle (child k is
  // obstacle k), so that Bullet's per-step work over collision objects does not grow with the field; it
  // collides with the robot through FieldCollisionAlgorithm (sim/field_collision.h), whose work per step
  // does not grow with it either.
  std::vector<std::unique_ptr<btSphereShape>> obstacle_shapes;
  std::unique_ptr<btCompoundShape> field_shape;
  const btCollisionObject* field = nullptr;
  // Bodies 0..5 rods, 6 payload, then static ones (ground, obstacle field).
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  std::array<double, kNumBodies> mass_kg{};
  // Per obstacle: touched by a robot body yet.
  std::vector<char> obstacle_touched;
  int obstacles_touched = 0;

  ~Impl() {
    for (auto& body : bodies) world.removeRigidBody(body.get());
  }

  // A body of `shape`; its inertia is `inertia` when given, else what Bullet computes for the shape.
  btRigidBody* AddBody(btCollisionShape* shape, double mass_kg, const btTransform& X_WB,
                       std::optional<btVector3> given_inertia = std::nullopt) {
    btVector3 inertia(0, 0, 0);
    if (given_inertia) {
      inertia = *given_inertia;
    } else if (mass_kg > 0) {
      shape->calculateLocalInertia(mass_kg, inertia);
    }
    btRigidBody::btRigidBodyConstructionInfo info(mass_kg, nullptr, shape, inertia);
    info.m_startWorldTransform = X_WB;
    info.m_friction = robot.friction;
    info.m_restitution = robot.restitution;
    info.m_rollingFriction = 0;
    info.m_spinningFriction = 0;
    info.m_linearDamping = 0;
    info.m_angularDamping = 0;
    auto body = std::make_unique<btRigidBody>(info);
    // Bodies never sleep (set per object, never through Bullet's globals).
    body->setActivationState(DISABLE_DEACTIVATION);
    body->setSleepingThresholds(0, 0);
    world.addRigidBody(body.get());
    bodies.push_back(std::move(body));
    return bodies.back().get();
  }

  // Anchor e of actuated cable i from its rod's centre, in the world frame, in the current body state.
  btVector3 AnchorOffset(int i, int e) const {
    return bodies[kCables[i][e] / 2]->getWorldTransform().getBasis() * anchor_B[i][e];
  }

  // Marks the obstacles in contact with a robot body: a contact point of the field's manifolds within
  // kTouchDistance_m (Bullet also keeps points up to its contact margin apart). A compound's contact
  // point names its child in m_index0 or m_index1, on the field's side.
  void MarkTouchedObstacles() {
    constexpr double kTouchDistance_m = 0.005;
    for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {
      const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(i);
      const bool field_first = manifold->getBody0() == field;
      if (!field_first && manifold->getBody1() != field) continue;
      for (int c = 0; c < manifold->getNumContacts(); ++c) {
        const btManifoldPoint& point = manifold->getContactPoint(c);
        const int k = field_first ? point.m_index0 : point.m_index1;
        if (point.getDistance() > kTouchDistance_m || k < 0 ||
            k >= static_cast<int>(obstacle_touched.size()) || obstacle_touched[k]) {
          continue;
        }
        obstacle_touched[k] = 1;
        ++obstacles_touched;
      }
    }
  }
};

World::World(const RobotSpec& robot, const NodePositions& nodes,
             const std::array<bool, kNumCables>& cable_present, const std::vector<Obstacle>& obstacles,
             const Vector3& down, const TerrainLayout* terrain)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.robot = robot;
  m.cable_present = cable_present;
  m.half_length_m = robot.rod_length_m / 2;
  m.up = -V(down);
  m.world.setGravity(V(down) * robot.gravity_m_per_s2);

  // Rods: capsules whose end-cap centres are the nodes, in the body frames of RodAxes (R: a rod's frame),
  // so that the anchors of CableAnchors sit on the caps facing their cables.
  m.rod_shape = std::make_unique<btCapsuleShapeZ>(robot.rod_radius_m, robot.rod_length_m);
  const std::optional<btVector3> rod_inertia = robot.rod_inertia == RodInertia::kSolidCylinder
                                                   ? std::optional(V(SolidCylinderInertia_kg_m2(robot)))
                                                   : std::nullopt;
  btVector3 centre(0, 0, 0);
  for (int r = 0; r < kNumRods; ++r) {
    const btVector3 a = V(nodes[2 * r]), b = V(nodes[2 * r + 1]);
    centre += (a + b) / (2.0 * kNumRods);
    const std::array<Vector3, 3> axes = RodAxes(nodes, r);
    const btMatrix3x3 R_WR(axes[0][0], axes[1][0], axes[2][0],  //
                           axes[0][1], axes[1][1], axes[2][1],  //
                           axes[0][2], axes[1][2], axes[2][2]);
    m.AddBody(m.rod_shape.get(), robot.rod_mass_kg, btTransform(R_WR, (a + b) / 2), rod_inertia);
    m.mass_kg[r] = robot.rod_mass_kg;
  }
  const auto anchors = CableAnchors(robot);
  for (int i = 0; i < kNumCables; ++i) {
    for (int e = 0; e < 2; ++e) m.anchor_B[i][e] = V(anchors[i][e]);
  }
  m.payload_shape = std::make_unique<btSphereShape>(robot.payload_radius_m);
  m.AddBody(m.payload_shape.get(), robot.payload_mass_kg, btTransform(btQuaternion::getIdentity(), centre));
  m.mass_kg[kNumRods] = robot.payload_mass_kg;

  if (robot.ground && terrain) {
    // The terrain's samples as a Bullet height field (z up, samples cell_m apart). Bullet centres the
    // field on its body in x and y, and in z on the middle of its height range: the body sits there.
    if (field_collision == FieldCollision::kNearChildren) UseTerrainCollision(m.dispatcher);
    m.terrain_heights_m = SampleTerrain(*terrain);
    const auto [lowest, highest] =
        std::minmax_element(m.terrain_heights_m.begin(), m.terrain_heights_m.end());
    const int n = terrain->samples_per_side;
    m.terrain_shape = std::make_unique<btHeightfieldTerrainShape>(n, n, m.terrain_heights_m.data(), *lowest,
                                                                  *highest, 2, false);
    m.terrain_shape->setLocalScaling(btVector3(terrain->cell_m, terrain->cell_m, 1.0));
    m.AddBody(m.terrain_shape.get(), 0,
              btTransform(btQuaternion::getIdentity(), btVector3(0, 0, (*lowest + *highest) / 2)));
  } else if (robot.ground) {
    m.ground_shape = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0);
    m.AddBody(m.ground_shape.get(), 0, btTransform::getIdentity());
  }
  if (!obstacles.empty()) {
    if (field_collision == FieldCollision::kNearChildren) UseFieldCollision(m.dispatcher);
    m.field_shape = std::make_unique<btCompoundShape>(true, static_cast<int>(obstacles.size()));
    for (const Obstacle& o : obstacles) {
      m.obstacle_shapes.push_back(std::make_unique<btSphereShape>(o.radius_m));
      m.field_shape->addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(o.x_m, o.y_m, o.z_m)),
                                   m.obstacle_shapes.back().get());
    }
    m.field = m.AddBody(m.field_shape.get(), 0, btTransform::getIdentity());
    m.obstacle_touched.assign(obstacles.size(), 0);
  }
  Sense();
}

World::~World() = default;

int World::obstacles_touched() const { return impl_->obstacles_touched; }

const btRigidBody& World::body(int i) const { return *impl_->bodies[i]; }
double World::body_mass_kg(int i) const { return impl_->mass_kg[i]; }

void World::SetState(const SettledState& state) {
  BASE_DEMAND(state.bodies.size() == static_cast<size_t>(kNumBodies));
  for (int i = 0; i < kNumBodies; ++i) {
    const SettledState::Body& s = state.bodies[i];
    btRigidBody& body = *impl_->bodies[i];
    const auto& R = s.R_WB;
    btMatrix3x3 basis(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]);
    body.setCenterOfMassTransform(btTransform(basis, V(s.p_WB)));
    body.setLinearVelocity(V(s.v_WB));
    body.setAngularVelocity(V(s.w_WB));
  }
  Sense();
}

SettledState World::GetState() const {
  SettledState state;
  for (int i = 0; i < kNumBodies; ++i) {
    const btRigidBody& body = *impl_->bodies[i];
    const btMatrix3x3& b = body.getWorldTransform().getBasis();
    state.bodies.push_back({A(body.getWorldTransform().getOrigin()),
                            {b[0][0], b[0][1], b[0][2], b[1][0], b[1][1], b[1][2], b[2][0], b[2][1], b[2][2]},
                            A(body.getLinearVelocity()),
                            A(body.getAngularVelocity())});
  }
  return state;
}

std::array<double, 3> World::NodePosition(int n) const {
  const btTransform& X_WR = impl_->bodies[n / 2]->getWorldTransform();
  const btVector3 axis = X_WR.getBasis().getColumn(2) * impl_->half_length_m;
  return A(X_WR.getOrigin() + (n % 2 ? axis : -axis));
}

double World::CableSpan_m(int i) const {
  const Impl& m = *impl_;
  btVector3 p_WA[2];
  for (int e = 0; e < 2; ++e)
    p_WA[e] = m.bodies[kCables[i][e] / 2]->getWorldTransform().getOrigin() + m.AnchorOffset(i, e);
  return (p_WA[1] - p_WA[0]).length();
}

void World::Sense() {
  const Impl& m = *impl_;
  for (int r = 0; r < kNumRods; ++r) {
    const btRigidBody& rod = *m.bodies[r];
    const btTransform& X_WR = rod.getWorldTransform();
    const btVector3 axis = X_WR.getBasis().getColumn(2) * m.half_length_m;
    const btVector3& v = rod.getLinearVelocity();
    const btVector3& w = rod.getAngularVelocity();
    const btVector3 offsets[2] = {-axis, axis};
    for (int e = 0; e < 2; ++e) {
      nodes_[2 * r + e] = {A(X_WR.getOrigin() + offsets[e]), A(v + w.cross(offsets[e]))};
    }
  }
  // Actuated cables run between their anchors (p_RA: anchor A from rod R's centre, in the world frame).
  for (int i = 0; i < kNumCables; ++i) {
    btVector3 p_WA[2], v_WA[2];
    for (int e = 0; e < 2; ++e) {
      const btRigidBody& rod = *m.bodies[kCables[i][e] / 2];
      const btVector3 p_RA = m.AnchorOffset(i, e);
      p_WA[e] = rod.getWorldTransform().getOrigin() + p_RA;
      v_WA[e] = rod.getLinearVelocity() + rod.getAngularVelocity().cross(p_RA);
      anchor_offset_W_[i][e] = p_RA;
    }
    const btVector3 d = p_WA[1] - p_WA[0];
    const double l = d.length();
    cable_length_m_[i] = l;
    cable_direction_[i] = l > 0 ? d / l : btVector3(0, 0, 0);
    cable_dldt_m_s_[i] = l > 0 ? (v_WA[1] - v_WA[0]).dot(d) / l : 0.0;
  }
}

bool World::ActuateAndStep(const std::array<double, kNumCables>& rest_lengths_m, double dt_s) {
  Impl& m = *impl_;
  const RobotSpec& robot = m.robot;
  std::array<btVector3, kNumNodes> node_force;
  node_force.fill(btVector3(0, 0, 0));
  bool finite = true;

  // Actuated cables: the cable law (sim/cable_law.h) on the sensed length and its rate, applied equal and
  // opposite at the two anchors.
  for (int i = 0; i < kNumCables; ++i) {
    double tension = 0.0;
    const double l = cable_length_m_[i];
    if (m.cable_present[i] && l > rest_lengths_m[i]) {
      tension = CableTension_N(l - rest_lengths_m[i], cable_dldt_m_s_[i], robot.stiffness_N_per_m,
                               robot.damping_N_s_per_m);
      const btVector3 f = cable_direction_[i] * tension;
      m.bodies[kCables[i][0] / 2]->applyForce(f, anchor_offset_W_[i][0]);
      m.bodies[kCables[i][1] / 2]->applyForce(-f, anchor_offset_W_[i][1]);
    }
    finite = finite && std::isfinite(tension);
    cable_tension_N_[i] = tension;
  }

  // Payload cables: the cable law from the payload's centre to 8 rod ends.
  btRigidBody& payload = *m.bodies[kNumRods];
  const btVector3 p_payload = payload.getWorldTransform().getOrigin();
  const btVector3 v_payload = payload.getLinearVelocity();
  const double payload_rest_m = robot.payload_cable_rest_length_m();
  btVector3 payload_force(0, 0, 0);
  for (int n : kPayloadNodes) {
    const btVector3 d = V(nodes_[n].p_WN) - p_payload;
    const double l = d.length();
    if (l <= payload_rest_m) continue;
    const double dldt = (V(nodes_[n].v_WN) - v_payload).dot(d) / l;
    const double tension = CableTension_N(l - payload_rest_m, dldt, robot.payload_stiffness_N_per_m,
                                          robot.payload_damping_N_s_per_m);
    finite = finite && std::isfinite(tension);
    const btVector3 f = d * (tension / l);
    payload_force += f;
    node_force[n] -= f;
  }
  payload.applyCentralForce(payload_force);

  // Payload cables' forces at the rod ends, and a small axial damping torque -c (w . axis) axis (the
  // anchors' lever arms resist a rod's spin about its own axis; this damps what remains, DESIGN.md §4).
  for (int r = 0; r < kNumRods; ++r) {
    btRigidBody& rod = *m.bodies[r];
    const btVector3& origin = rod.getWorldTransform().getOrigin();
    for (int e = 0; e < 2; ++e) {
      const int n = 2 * r + e;
      rod.applyForce(node_force[n], V(nodes_[n].p_WN) - origin);
    }
    const btVector3 axis = rod.getWorldTransform().getBasis().getColumn(2);
    const double spin_rad_s = rod.getAngularVelocity().dot(axis);
    rod.applyTorque(axis * (-robot.rod_axial_damping_N_m_s_per_rad * spin_rad_s));
  }

  m.world.stepSimulation(dt_s, 0);
  if (!m.obstacle_touched.empty()) m.MarkTouchedObstacles();
  return finite;
}

double World::MechanicalEnergy(const std::array<double, kNumCables>& rest_lengths_m) const {
  const Impl& m = *impl_;
  double energy_J = 0.0;
  for (int i = 0; i < kNumBodies; ++i) {
    const btRigidBody& body = *m.bodies[i];
    const btVector3& v = body.getLinearVelocity();
    const btVector3& w = body.getAngularVelocity();
    const btMatrix3x3& R = body.getWorldTransform().getBasis();
    const btVector3 w_B = R.transpose() * w;
    const btVector3 I = body.getLocalInertia();
    energy_J += 0.5 * m.mass_kg[i] * v.length2();
    energy_J += 0.5 * (I.x() * w_B.x() * w_B.x() + I.y() * w_B.y() * w_B.y() + I.z() * w_B.z() * w_B.z());
    energy_J += m.mass_kg[i] * m.robot.gravity_m_per_s2 * m.up.dot(body.getWorldTransform().getOrigin());
  }
  // The cables' elastic energy (sim/cable_law.h; a slack cable adds an exact 0).
  for (int i = 0; i < kNumCables; ++i) {
    if (m.cable_present[i]) {
      energy_J += CableEnergy_J(cable_length_m_[i] - rest_lengths_m[i], m.robot.stiffness_N_per_m);
    }
  }
  const btVector3 p_payload = m.bodies[kNumRods]->getWorldTransform().getOrigin();
  for (int n : kPayloadNodes) {
    const double stretch = (V(nodes_[n].p_WN) - p_payload).length() - m.robot.payload_cable_rest_length_m();
    energy_J += CableEnergy_J(stretch, m.robot.payload_stiffness_N_per_m);
  }
  return energy_J;
}

Com World::CentreOfMass() const {
  btVector3 p(0, 0, 0), v(0, 0, 0);
  double mass = 0;
  for (int i = 0; i < kNumBodies; ++i) {
    const double m = impl_->mass_kg[i];
    p += impl_->bodies[i]->getWorldTransform().getOrigin() * m;
    v += impl_->bodies[i]->getLinearVelocity() * m;
    mass += m;
  }
  return {p / mass, v / mass};
}

btVector3 World::StructureAngularVelocity(const Com& com) const {
  btVector3 L(0, 0, 0);
  btMatrix3x3 I(0, 0, 0, 0, 0, 0, 0, 0, 0);
  for (int i = 0; i < kNumBodies; ++i) {
    const btRigidBody& b = *impl_->bodies[i];
    const double m = impl_->mass_kg[i];
    const btMatrix3x3& R = b.getWorldTransform().getBasis();
    const btVector3 I_B = b.getLocalInertia();
    const btMatrix3x3 I_W = R.scaled(I_B) * R.transpose();
    const btVector3 r = b.getWorldTransform().getOrigin() - com.p;
    L += r.cross(b.getLinearVelocity() - com.v) * m + I_W * b.getAngularVelocity();
    const double r2 = r.length2();
    const btMatrix3x3 parallel(r2 - r.x() * r.x(), -r.x() * r.y(), -r.x() * r.z(),  //
                               -r.y() * r.x(), r2 - r.y() * r.y(), -r.y() * r.z(),  //
                               -r.z() * r.x(), -r.z() * r.y(), r2 - r.z() * r.z());
    for (int a = 0; a < 3; ++a) I[a] += I_W[a] + parallel[a] * m;
  }
  return I.inverse() * L;
}

uint32_t World::RodEndContacts(double max_distance_m) const {
  const Impl& m = *impl_;
  // A point on a rod's cap: farther from the rod's centre along its axis than the cylinder reaches.
  const double cap_from_m = m.half_length_m - m.robot.rod_radius_m;
  uint32_t touching = 0;
  const btCollisionDispatcher& dispatcher = m.dispatcher;
  for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {
    const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(i);
    for (int side = 0; side < 2; ++side) {
      const btCollisionObject* rod = side == 0 ? manifold->getBody0() : manifold->getBody1();
      const btCollisionObject* other = side == 0 ? manifold->getBody1() : manifold->getBody0();
      if (!other->isStaticObject()) continue;
      int r = 0;
      while (r < kNumRods && m.bodies[r].get() != rod) ++r;
      if (r == kNumRods) continue;
      for (int c = 0; c < manifold->getNumContacts(); ++c) {
        const btManifoldPoint& point = manifold->getContactPoint(c);
        if (point.getDistance() > max_distance_m) continue;
        const double z = (side == 0 ? point.m_localPointA : point.m_localPointB).z();
        if (z <= -cap_from_m) touching |= 1u << (2 * r);
        if (z >= cap_from_m) touching |= 1u << (2 * r + 1);
      }
    }
  }
  return touching;
}

std::array<double, 3> World::LinearMomentum() const {
  btVector3 momentum(0, 0, 0);
  for (int i = 0; i < kNumBodies; ++i) momentum += impl_->bodies[i]->getLinearVelocity() * impl_->mass_kg[i];
  return A(momentum);
}

}  // namespace sim::internal
