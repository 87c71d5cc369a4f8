#include "sim/sensors.h"

#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <limits>

#include "sim/rng.h"
#include "sim/world.h"

namespace sim {

const std::array<std::array<int, 3>, kNumFaces> kFaces = {{
    // Closed: the cable triangles of kTriangles, in its order.
    {0, 4, 10},
    {0, 5, 8},
    {1, 6, 10},
    {1, 7, 8},
    {2, 4, 11},
    {2, 5, 9},
    {3, 6, 11},
    {3, 7, 9},
    // Open: two cables and the gap between the ends of a parallel rod pair.
    {0, 2, 4},
    {0, 2, 5},
    {0, 8, 10},
    {1, 3, 6},
    {1, 3, 7},
    {1, 8, 10},
    {2, 9, 11},
    {3, 9, 11},
    {4, 6, 10},
    {4, 6, 11},
    {5, 7, 8},
    {5, 7, 9},
}};

namespace {

// Stream of the evaluation seed for sensor noise (jitter, noise and obstacle streams are elsewhere).
constexpr uint64_t kSensorStream = 0xa54ff53a5f1d36f1ULL;
// A contact point of a rod's cap within this distance of a static body counts as touching (Bullet keeps
// points up to its contact margin apart; a resting cap sinks a few mm into the ground).
constexpr double kContactDistance_m = 0.01;

btVector3 Unit(const btVector3& v) { return v / v.length(); }

// The structure frame the IMU reports: x along the rods parallel to x in the rest geometry (rods 4 and 5,
// from node 2r to 2r+1), y along rods 0 and 1 made perpendicular to x, z = x cross y. It is the identity
// in the rest geometry of RestNodePositions, where the rod ends' body-frame positions are known.
btMatrix3x3 StructureFrame(const internal::World& world) {
  const auto axis = [&](int r) { return world.body(r).getWorldTransform().getBasis().getColumn(2); };
  const btVector3 x = Unit(axis(4) + axis(5));
  const btVector3 y_raw = axis(0) + axis(1);
  const btVector3 y = Unit(y_raw - x * x.dot(y_raw));
  const btVector3 z = x.cross(y);
  return btMatrix3x3(x.x(), y.x(), z.x(),  //
                     x.y(), y.y(), z.y(),  //
                     x.z(), y.z(), z.z());
}

// The rotation exp([v]x) of the rotation vector v (Rodrigues' formula).
btMatrix3x3 Rotation(const btVector3& v) {
  const double angle = v.length();
  if (angle == 0) return btMatrix3x3::getIdentity();
  return btMatrix3x3(btQuaternion(v / angle, angle));
}

}  // namespace

struct Sensors::Impl {
  SensorSpec spec;
  std::array<bool, kNumCables> present{};
  btVector3 gravity_m_s2;                          // along `down`, g in magnitude
  std::array<btVector3, kNumFaces> face_normal_B;  // each face's outward unit normal in the body frame
  double mass_kg = 0.0;
  double dt_s = 0.0;
  double period_s = 0.0;
  long readings = 0;  // readings taken so far
  bool noisy = false;
  internal::Rng rng;
  bool have_velocity = false;
  btVector3 last_payload_v{0, 0, 0};
  btVector3 payload_a{0, 0, 0};

  double Normal(double sd) { return sd > 0 ? sd * rng.Normal() : 0.0; }
};

Sensors::Sensors(const RobotSpec& robot, const SensorSpec& spec, const std::array<bool, kNumCables>& present,
                 const Vector3& gravity_down, double dt_s, uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.spec = spec;
  m.present = present;
  m.gravity_m_s2 = btVector3(gravity_down[0], gravity_down[1], gravity_down[2]) * robot.gravity_m_per_s2;
  m.dt_s = dt_s;
  m.period_s = spec.rate_hz > 0 ? 1.0 / spec.rate_hz : dt_s;
  m.noisy = spec.length_noise_m > 0 || spec.tension_noise_rel > 0 || spec.orientation_noise_rad > 0 ||
            spec.rate_noise_rad_s > 0 || spec.accel_noise_m_s2 > 0 || spec.contact_miss_probability > 0;
  m.rng = internal::Rng(seed ^ kSensorStream);
  const NodePositions rest = RestNodePositions(robot.rod_length_m);
  for (int f = 0; f < kNumFaces; ++f) {
    btVector3 p[3];
    for (int k = 0; k < 3; ++k)
      p[k] = btVector3(rest[kFaces[f][k]][0], rest[kFaces[f][k]][1], rest[kFaces[f][k]][2]);
    btVector3 n = Unit((p[1] - p[0]).cross(p[2] - p[0]));
    if (n.dot(p[0] + p[1] + p[2]) < 0) n = -n;  // outward: away from the centre
    m.face_normal_B[f] = n;
  }
}

Sensors::~Sensors() = default;

bool Sensors::Observe(const internal::World& world, double t_s) {
  Impl& m = *impl_;
  // The payload's acceleration over the last step (none before the first).
  const btVector3& v = world.body(kNumRods).getLinearVelocity();
  m.payload_a = m.have_velocity ? (v - m.last_payload_v) / m.dt_s : btVector3(0, 0, 0);
  m.last_payload_v = v;
  m.have_velocity = true;
  if (t_s + 1e-9 < static_cast<double>(m.readings) * m.period_s) return false;
  while (static_cast<double>(m.readings) * m.period_s <= t_s + 1e-9) ++m.readings;

  SensorReading& out = reading_;
  out.t_s = t_s;
  out.contacts = world.RodEndContacts(kContactDistance_m);
  if (m.spec.contact_miss_probability > 0) {
    for (int n = 0; n < kNumNodes; ++n) {
      if ((out.contacts >> n & 1u) && m.rng.Uniform(0.0, 1.0) < m.spec.contact_miss_probability)
        out.contacts &= ~(1u << n);
    }
  }
  for (int i = 0; i < kNumCables; ++i) {
    if (!m.present[i]) {
      out.cable_length_m[i] = 0.0;
      out.cable_tension_N[i] = 0.0;
      continue;
    }
    out.cable_length_m[i] = world.cable_length_m(i) + m.Normal(m.spec.length_noise_m);
    out.cable_tension_N[i] = world.cable_tension_N(i) * (1.0 + m.Normal(m.spec.tension_noise_rel));
  }
  btMatrix3x3 R = StructureFrame(world);
  if (m.spec.orientation_noise_rad > 0) {
    const double sd = m.spec.orientation_noise_rad;
    const double a = m.Normal(sd), b = m.Normal(sd), c = m.Normal(sd);
    R = R * Rotation(btVector3(a, b, c));
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.orientation_WB[3 * r + c] = R[r][c];
  }
  // The structure's rate and the payload's specific force, in the (sensed) body frame.
  const btVector3 w_B = R.transpose() * world.StructureAngularVelocity(world.CentreOfMass());
  const btVector3 f_B = R.transpose() * (m.payload_a - m.gravity_m_s2);
  for (int k = 0; k < 3; ++k) {
    out.rate_B_rad_s[k] = w_B[k] + m.Normal(m.spec.rate_noise_rad_s);
    out.specific_force_B_m_s2[k] = f_B[k] + m.Normal(m.spec.accel_noise_m_s2);
  }
  // The base face: the outward normal most nearly along gravity.
  const btVector3 down_B = R.transpose() * Unit(m.gravity_m_s2);
  double best = -std::numeric_limits<double>::infinity();
  for (int f = 0; f < kNumFaces; ++f) {
    const double along = m.face_normal_B[f].dot(down_B);
    if (along > best) {
      best = along;
      out.base_face = f;
    }
  }
  return true;
}

}  // namespace sim
