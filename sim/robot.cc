#include "sim/robot.h"

#include <cmath>

#include "base/demand.h"

namespace sim {

const std::array<std::array<int, 2>, kNumCables> kCables = {{
    {0, 4},  {0, 5},  {0, 8}, {0, 10}, {1, 6},  {1, 7},  {1, 8}, {1, 10},  //
    {2, 4},  {2, 5},  {2, 9}, {2, 11}, {3, 6},  {3, 7},  {3, 9}, {3, 11},  //
    {4, 10}, {4, 11}, {5, 8}, {5, 9},  {6, 10}, {6, 11}, {7, 8}, {7, 9},
}};

const std::array<int, kNumPayloadCables> kPayloadNodes = {0, 1, 2, 3, 8, 9, 10, 11};

// Each triangle closes three cables of kCables: {0,4,10} {0,5,8} {1,6,10} {1,7,8} {2,4,11} {2,5,9}
// {3,6,11} {3,7,9} (node sets); tests/sim/robot_test.cc checks that they close and cover every cable once.
const std::array<std::array<int, 3>, kNumTriangles> kTriangles = {{
    {0, 3, 16},    // nodes 0, 4, 10
    {1, 2, 18},    // nodes 0, 5, 8
    {4, 7, 20},    // nodes 1, 6, 10
    {5, 6, 22},    // nodes 1, 7, 8
    {8, 11, 17},   // nodes 2, 4, 11
    {9, 10, 19},   // nodes 2, 5, 9
    {12, 15, 21},  // nodes 3, 6, 11
    {13, 14, 23},  // nodes 3, 7, 9
}};

double RobotSpec::cable_length_m() const { return std::sqrt(6.0) / 4.0 * rod_length_m; }

double RobotSpec::payload_cable_rest_length_m() const {
  return payload_rest_ratio * std::sqrt(5.0) / 4.0 * rod_length_m;
}

namespace {

Vector3 Sub(const Vector3& a, const Vector3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double Dot(const Vector3& a, const Vector3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vector3 Scale(const Vector3& a, double k) { return {a[0] * k, a[1] * k, a[2] * k}; }
Vector3 Unit(const Vector3& a) { return Scale(a, 1.0 / std::sqrt(Dot(a, a))); }
Vector3 Cross(const Vector3& a, const Vector3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
// The component of v perpendicular to the unit vector n.
Vector3 Perpendicular(const Vector3& v, const Vector3& n) { return Sub(v, Scale(n, Dot(v, n))); }

}  // namespace

std::array<Vector3, 3> RodAxes(const NodePositions& nodes, int rod) {
  const Vector3& a = nodes[2 * rod];
  const Vector3& b = nodes[2 * rod + 1];
  Vector3 centre{0, 0, 0};
  for (const Vector3& p : nodes) centre = {centre[0] + p[0], centre[1] + p[1], centre[2] + p[2]};
  centre = Scale(centre, 1.0 / kNumNodes);
  const Vector3 z = Unit(Sub(b, a));
  const Vector3 outward = Perpendicular(Sub(Scale({a[0] + b[0], a[1] + b[1], a[2] + b[2]}, 0.5), centre), z);
  BASE_DEMAND(Dot(outward, outward) > 1e-12);
  const Vector3 x = Unit(outward);
  return {x, Cross(z, x), z};
}

std::array<std::array<Vector3, 2>, kNumCables> CableAnchors(const RobotSpec& robot) {
  const NodePositions nodes = RestNodePositions(robot.rod_length_m);
  std::array<std::array<Vector3, 2>, kNumCables> anchors;
  for (int i = 0; i < kNumCables; ++i) {
    for (int e = 0; e < 2; ++e) {
      const int node = kCables[i][e], other = kCables[i][1 - e], rod = node / 2;
      const std::array<Vector3, 3> axes = RodAxes(nodes, rod);
      // Towards the other end, perpendicular to the axis; expressed in the body frame, where the node
      // sits at -L/2 or +L/2 on z.
      const Vector3 facing = Unit(Perpendicular(Sub(nodes[other], nodes[node]), axes[2]));
      const Vector3 offset_W = Scale(facing, robot.cable_anchor_offset_m);
      anchors[i][e] = {Dot(offset_W, axes[0]), Dot(offset_W, axes[1]),
                       (node % 2 ? 0.5 : -0.5) * robot.rod_length_m};
    }
  }
  return anchors;
}

double RobotSpec::anchored_cable_length_m() const {
  // Cable 0 in the rest geometry: each anchor is its node moved by its offset, rotated back to the world.
  const NodePositions nodes = RestNodePositions(rod_length_m);
  const auto anchors = CableAnchors(*this);
  Vector3 ends[2];
  for (int e = 0; e < 2; ++e) {
    const int node = kCables[0][e];
    const std::array<Vector3, 3> axes = RodAxes(nodes, node / 2);
    const Vector3& a = anchors[0][e];
    ends[e] = nodes[node];
    for (int k = 0; k < 3; ++k) ends[e][k] += a[0] * axes[0][k] + a[1] * axes[1][k];
  }
  return std::sqrt(Dot(Sub(ends[1], ends[0]), Sub(ends[1], ends[0])));
}

Vector3 SolidCylinderInertia_kg_m2(const RobotSpec& robot) {
  const double m = robot.rod_mass_kg, r = robot.rod_radius_m, L = robot.rod_length_m;
  const double transverse = m * (3.0 * r * r + L * L) / 12.0;
  return {transverse, transverse, m * r * r / 2.0};
}

std::array<std::array<double, 3>, kNumNodes> RestNodePositions(double rod_length_m) {
  return OctahedronNodePositions(rod_length_m, rod_length_m / 2);
}

std::array<std::array<double, 3>, kNumNodes> OctahedronNodePositions(double rod_length_m,
                                                                     double pair_separation_m) {
  const double h = rod_length_m / 2, s = pair_separation_m / 2;
  return {{{-s, -h, 0},
           {-s, h, 0},
           {s, -h, 0},
           {s, h, 0},
           {0, -s, -h},
           {0, -s, h},
           {0, s, -h},
           {0, s, h},
           {-h, 0, s},
           {h, 0, s},
           {-h, 0, -s},
           {h, 0, -s}}};
}

RobotSpec RobotPresetSpec(RobotPreset preset) {
  RobotSpec robot;
  if (preset == RobotPreset::kIscen2013) return robot;
  // SUPERball (docs/model.md, "Robot presets", for the source of each value): NTRTsim's
  // src/examples/SUPERball/T6Model.cpp, made SI.
  robot.preset = RobotPreset::kSuperball;
  robot.rod_length_m = 1.684;
  robot.rod_radius_m = 0.031;
  robot.rod_mass_kg = 3.5;
  robot.cable_anchor_offset_m = robot.rod_radius_m;
  robot.stiffness_N_per_m = 613.0;
  robot.damping_N_s_per_m = 200.0;
  robot.settle_damping_N_s_per_m = 200.0;
  // No payload on SUPERball: a vanishing one (10 g, 1 cm) on soft cables, so that the model's payload
  // moves nothing.
  robot.payload_mass_kg = 0.01;
  robot.payload_radius_m = 0.01;
  robot.payload_stiffness_N_per_m = 10.0;
  robot.payload_damping_N_s_per_m = 0.1;
  // Pretension 245 N: k (l_a - l_s) = 245 N, l_s = ratio x l_a.
  constexpr double kPretension_N = 245.2;
  robot.settle_rest_ratio = 1.0 - kPretension_N / (robot.stiffness_N_per_m * robot.anchored_cable_length_m());
  // Friction 0.99 on the rods against NTRTsim's 0.5 ground, which Bullet combines by product; ours is one
  // coefficient for both, so sqrt(0.99 x 0.5).
  robot.friction = std::sqrt(0.99 * 0.5);
  robot.restitution = 0.0;
  // The axial damping scaled with the axial inertia (3.5 x 0.031^2 / 2 = 1.7e-3 against 0.3125 kg m^2).
  robot.rod_axial_damping_N_m_s_per_rad = 0.005;
  // No published stretch limit: a strain of 1 (about 360 N at the limit) leaves the 70 % pretension
  // strain room to shorten.
  robot.max_stretch = 1.0;
  return robot;
}

const SimFields<RobotSpec>& RobotFields() {
  using R = RobotSpec;
  using Effect = FieldEffect<R>;
  static const std::vector<std::pair<std::string, RobotPreset>> kPresets = {
      {"iscen2013", RobotPreset::kIscen2013}, {"superball", RobotPreset::kSuperball}};
  // Ranges admit absurd-but-finite robots (the simulator reports them unstable); they exclude values
  // that make the model meaningless (zero or negative sizes and masses).
  static const auto* fields =
      &(*new SimFields<R>("Every physical parameter of the robot and its world (DESIGN.md §4)."))
           .Enum("preset", &R::preset, kPresets,
                 "the values every other field starts from: the paper's 10 m ball, or NASA's SUPERball "
                 "(docs/model.md, \"Robot presets\")",
                 Effect::Deterministic(Settle::kDepends).StoredWithoutMeans("iscen2013"))
           .Preset([](const nlohmann::json& value) -> std::optional<R> {
             for (const auto& [name, preset] : kPresets) {
               if (value == name) return RobotPresetSpec(preset);
             }
             return std::nullopt;
           })
           .Number("rod_length_m", &R::rod_length_m, 0.1, 100.0, "m", "rod length L",
                   Effect::Deterministic(Settle::kDepends))
           .Number("rod_radius_m", &R::rod_radius_m, 0.001, 5.0, "m", "rod radius",
                   Effect::Deterministic(Settle::kDepends))
           .Number("rod_mass_kg", &R::rod_mass_kg, 0.01, 1e4, "kg", "mass of one rod",
                   Effect::Deterministic(Settle::kDepends))
           .Enum("rod_inertia", &R::rod_inertia,
                 {{"solid_cylinder", RodInertia::kSolidCylinder},
                  {"bullet_capsule_box", RodInertia::kBulletCapsuleBox}},
                 "a rod's inertia: a solid cylinder of its length and radius, or the box Bullet puts "
                 "around a capsule (jobs stored before the field was added)",
                 Effect::Deterministic(Settle::kDepends).StoredWithoutMeans("bullet_capsule_box"))
           .Number("payload_radius_m", &R::payload_radius_m, 0.001, 10.0, "m",
                   "payload sphere radius, below the payload cable rest length",
                   Effect::Deterministic(Settle::kDepends))
           .Number("payload_mass_kg", &R::payload_mass_kg, 0.01, 1e4, "kg", "payload mass",
                   Effect::Deterministic(Settle::kDepends))
           .Number("stiffness_N_per_m", &R::stiffness_N_per_m, 0.0, 1e12, "N/m", "actuated cable stiffness",
                   Effect::Deterministic(Settle::kDepends))
           .Number("damping_N_s_per_m", &R::damping_N_s_per_m, 0.0, 1e9, "N s/m",
                   "actuated cable damping under control", Effect::Deterministic(Settle::kIndependent))
           .Number("settle_damping_N_s_per_m", &R::settle_damping_N_s_per_m, 0.0, 1e9, "N s/m",
                   "actuated cable damping while settling", Effect::Deterministic(Settle::kDepends))
           .Number("payload_stiffness_N_per_m", &R::payload_stiffness_N_per_m, 0.0, 1e12, "N/m",
                   "payload cable stiffness", Effect::Deterministic(Settle::kDepends))
           .Number("payload_damping_N_s_per_m", &R::payload_damping_N_s_per_m, 0.0, 1e9, "N s/m",
                   "payload cable damping", Effect::Deterministic(Settle::kDepends))
           .Number("payload_rest_ratio", &R::payload_rest_ratio, 0.1, 2.0, "",
                   "payload cable rest length, as a fraction of the centre-to-end distance sqrt(5)/4 L",
                   Effect::Deterministic(Settle::kDepends))
           .Number("settle_rest_ratio", &R::settle_rest_ratio, 0.1, 1.2, "",
                   "actuated rest length while settling, as a fraction of the anchored cable length",
                   Effect::Deterministic(Settle::kDepends))
           .Number("cable_anchor_offset_m", &R::cable_anchor_offset_m, 0.0, 5.0, "m",
                   "radial offset of the cable anchors from the rod axis, at most rod_radius_m",
                   Effect::Deterministic(Settle::kDepends))
           .Number("rod_axial_damping_N_m_s_per_rad", &R::rod_axial_damping_N_m_s_per_rad, 0.0, 1e6,
                   "N m s/rad", "damping of a rod's spin about its own axis",
                   Effect::Deterministic(Settle::kDepends))
           .Number("friction", &R::friction, 0.0, 10.0, "", "friction coefficient of ground and bodies",
                   Effect::Deterministic(Settle::kDepends))
           .Number("restitution", &R::restitution, 0.0, 1.0, "", "restitution coefficient",
                   Effect::Deterministic(Settle::kDepends))
           .Number("gravity_m_per_s2", &R::gravity_m_per_s2, 0.0, 100.0, "m/s^2", "gravity, along -z",
                   Effect::Deterministic(Settle::kDepends))
           .Number("drop_height_m", &R::drop_height_m, 0.0, 100.0, "m",
                   "lowest point above the ground at placement", Effect::Deterministic(Settle::kDepends))
           .Bool("ground", &R::ground, "false: no ground plane (form-finding tests)",
                 Effect::Deterministic(Settle::kDepends))
           .Number("max_stretch", &R::max_stretch, 0.0, 10.0, "",
                   "cable strain (l - l0)/l0 above which the motor never shortens",
                   Effect::Deterministic(Settle::kIndependent))
           .Check([](const R& r, const std::string& prefix, base::FieldErrors& errors) {
             if (r.cable_anchor_offset_m > r.rod_radius_m) {
               errors.Add(base::FieldPath(prefix, "cable_anchor_offset_m"),
                          "must be at most rod_radius_m (anchors sit on the end caps)");
             } else if (r.payload_radius_m >= r.payload_cable_rest_length_m()) {
               errors.Add(base::FieldPath(prefix, "payload_radius_m"),
                          "must be smaller than the payload cable rest length");
             }
           });
  return *fields;
}

nlohmann::json ToJson(const RobotSpec& r) { return RobotFields().Write(r); }

Result<RobotSpec> RobotFromJson(const nlohmann::json& j, const std::string& prefix, base::Limits limits) {
  return ReadFirstError(RobotFields(), j, prefix, false, limits);
}

}  // namespace sim
