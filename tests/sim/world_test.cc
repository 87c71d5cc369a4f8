// Physics of the Bullet world: form-finding, rest under gravity, energy and momentum, broken cables.
#include "sim/world.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "sim_test_util.h"

namespace sim {
namespace {

using internal::World;
using testing::AllCables;
using testing::DistortedNodes;
using testing::PairSeparation;
using testing::SettleRestLengths;

constexpr double kDt_s = 0.001;

void RunFor(World& world, const std::array<double, kNumCables>& rest, double seconds) {
  const long steps = std::lround(seconds / kDt_s);
  for (long k = 0; k < steps; ++k) {
    world.Sense();
    ASSERT_TRUE(world.ActuateAndStep(rest, kDt_s));
  }
  world.Sense();
}

double ComSpeed(const World& world) {
  btVector3 momentum(0, 0, 0);
  double mass = 0;
  for (int i = 0; i < World::kNumBodies; ++i) {
    momentum += world.body(i).getLinearVelocity() * world.body_mass_kg(i);
    mass += world.body_mass_kg(i);
  }
  return momentum.length() / mass;
}

// Form-finding: without gravity or ground, from a badly distorted start (pairs 0.4 L apart, nodes moved
// up to 0.5 m), equal rest lengths must pull the damped structure into the expanded octahedron.
TEST(WorldTest, FormFindingSettlesToTheExpandedOctahedron) {
  RobotSpec robot;
  robot.gravity_m_per_s2 = 0;
  robot.ground = false;
  World world(robot, DistortedNodes(robot.rod_length_m, 0.4, 0.5, 11), AllCables(), {});
  RunFor(world, SettleRestLengths(robot), 30.0);

  // With equal cable tensions the symmetric equilibrium of six rigid rods of length L has each parallel
  // pair L/2 apart, so every cable spans sqrt(6)/4 L. The rods are rigid, so the pretension strain
  // (l - l0)/l0 = 1/0.85 - 1 = 0.176 stretches the cables to exactly that length and shortens no rod:
  // the expected cable length is l_g x (1 + 0) = l_g.
  const double expected_separation_m = robot.rod_length_m / 2;
  for (int pair = 0; pair < 3; ++pair) {
    EXPECT_NEAR(PairSeparation(world, pair), expected_separation_m, 0.02 * expected_separation_m)
        << "pair " << pair;
  }
  double lo = 1e9, hi = 0, mean = 0;
  for (int i = 0; i < kNumCables; ++i) {
    lo = std::min(lo, world.cable_length_m(i));
    hi = std::max(hi, world.cable_length_m(i));
    mean += world.cable_length_m(i) / kNumCables;
  }
  EXPECT_LT((hi - lo) / mean, 0.01) << "cable lengths in [" << lo << ", " << hi << "]";
  EXPECT_NEAR(mean, robot.cable_length_m(), 0.01 * robot.cable_length_m());
}

// Under gravity on the ground the default robot settles on its face, keeps its shape within 5 %, and
// comes to rest within the 5 s settle of an episode.
TEST(WorldTest, SettlesUnderGravityHoldingItsShape) {
  const RobotSpec robot;
  World world(robot.Settling(), PlacedNodePositions(robot), AllCables(), {});
  RunFor(world, SettleRestLengths(robot), Episode{}.settle_s);
  for (int pair = 0; pair < 3; ++pair) {
    EXPECT_NEAR(PairSeparation(world, pair), robot.rod_length_m / 2, 0.05 * robot.rod_length_m / 2);
  }
  for (int i = 0; i < kNumCables; ++i) {
    EXPECT_NEAR(world.cable_length_m(i), robot.cable_length_m(), 0.05 * robot.cable_length_m())
        << "cable " << i;
  }
  EXPECT_LT(ComSpeed(world), 0.01);
  // Resting on the ground: the lowest node is about one cap radius up (within the contact margin).
  double min_z = 1e9;
  for (int n = 0; n < kNumNodes; ++n) min_z = std::min(min_z, world.node(n).p_WN[2]);
  EXPECT_NEAR(min_z, robot.rod_radius_m, 0.05);
}

RobotSpec Undamped() {
  RobotSpec robot;
  robot.gravity_m_per_s2 = 0;
  robot.ground = false;
  robot.damping_N_s_per_m = 0;
  robot.payload_damping_N_s_per_m = 0;
  robot.rod_axial_damping_N_m_s_per_rad = 0;
  return robot;
}

// Without damping, ground or gravity, the only forces are conservative springs: kinetic + spring energy
// must stay constant up to the integrator's error (semi-implicit Euler at dt = 1 ms, omega dt ~ 0.03 for
// the stiffest mode, bounded relative error well below 1 %).
TEST(WorldTest, EnergyIsConservedWithoutDamping) {
  const RobotSpec robot = Undamped();
  // Pairs squeezed to 0.47 L and nodes moved up to 5 cm: an oscillation of some 170 J on top of the
  // pretension energy, without rod-rod or rod-payload collisions (inelastic, restitution 0, they would
  // legitimately take energy out).
  World world(robot, DistortedNodes(robot.rod_length_m, 0.47, 0.05, 5), AllCables(), {});
  const auto rest = SettleRestLengths(robot);
  world.Sense();
  const double e0 = world.MechanicalEnergy(rest);
  // Energy of the rest geometry: 24 cables stretched by (1 - 0.85) l_g and 8 payload cables by 1 % of
  // sqrt(5)/4 L, 1/2 k x^2 each.
  const double stretch = (1 - robot.settle_rest_ratio) * robot.cable_length_m();
  const double payload_stretch =
      robot.payload_cable_rest_length_m() / robot.payload_rest_ratio - robot.payload_cable_rest_length_m();
  const double e_rest = 24 * 0.5 * robot.stiffness_N_per_m * stretch * stretch +
                        8 * 0.5 * robot.payload_stiffness_N_per_m * payload_stretch * payload_stretch;
  double worst = 0;
  for (long k = 0; k < 10000; ++k) {
    world.Sense();
    ASSERT_TRUE(world.ActuateAndStep(rest, kDt_s));
    if (k % 100 == 99) {
      world.Sense();
      worst = std::max(worst, std::abs(world.MechanicalEnergy(rest) - e0));
    }
  }
  // The distortion must store energy beyond the rest state for the check to mean anything.
  ASSERT_GT(e0 - e_rest, 100.0);
  EXPECT_LT(worst / e0, 0.01) << "energy drift " << worst << " J of " << e0 << " J";
  // Stricter: the drift is also small against the oscillation energy alone.
  EXPECT_LT(worst / (e0 - e_rest), 0.05) << "energy drift " << worst << " J of " << e0 - e_rest << " J";
}

// With gravity off, cable forces are equal and opposite: total linear momentum stays at its start value
// (zero), up to rounding of ~1e-16 relative on forces of ~1e3 N over 1e4 steps of 1 ms (~1e-12 kg m/s);
// the tolerance leaves a margin of 1e4.
TEST(WorldTest, LinearMomentumIsConservedWithoutGravity) {
  for (const bool damped : {false, true}) {
    RobotSpec robot = Undamped();
    if (damped) robot = RobotSpec{}, robot.gravity_m_per_s2 = 0, robot.ground = false;
    World world(robot, DistortedNodes(robot.rod_length_m, 0.6, 0.3, 9), AllCables(), {});
    RunFor(world, SettleRestLengths(robot), 10.0);
    const auto p = world.LinearMomentum();
    for (double component : p) EXPECT_NEAR(component, 0.0, 1e-8) << (damped ? "damped" : "undamped");
  }
}

TEST(WorldTest, BrokenCableCarriesNoForce) {
  const RobotSpec robot;
  auto present = AllCables();
  present[3] = false;
  World world(robot, PlacedNodePositions(robot), present, {});
  const auto rest = SettleRestLengths(robot);
  for (int k = 0; k < 2000; ++k) {
    world.Sense();
    ASSERT_TRUE(world.ActuateAndStep(rest, kDt_s));
    ASSERT_GT(world.cable_length_m(3), rest[3])
        << "the broken cable is stretched, so a present one would pull";
    ASSERT_EQ(world.cable_tension_N(3), 0.0);
    ASSERT_GT(world.cable_tension_N(2), 0.0);
  }
}

}  // namespace
}  // namespace sim
