// The controller families (sim/controller.h): genome layouts round-trip, policies of every kind serialise
// and re-evaluate bit for bit, the cpg's oscillators couple and reset as declared, and the feedback map is
// the same from any heading and any base face (the symmetry it is built on).
#include "sim/controller.h"

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "base/rng.h"
#include "sim/evaluate.h"

namespace sim {
namespace {

std::vector<double> RandomGenes(size_t n, uint64_t seed) {
  base::Rng rng(seed);
  std::vector<double> genes(n);
  for (double& g : genes) g = rng.Uniform();
  return genes;
}

Episode Short() {
  Episode episode;
  episode.settle_s = 1.0;
  episode.duration_s = 2.0;
  return episode;
}

TEST(ControllerTest, EveryFamilyHasARowAndItsGenomeRoundTrips) {
  const RobotSpec robot;
  ASSERT_EQ(PolicyFamilies().size(), 3u);
  for (const PolicyFamily& family : PolicyFamilies()) {
    EXPECT_EQ(&FamilyOf(family.kind), &family);
    EXPECT_EQ(PolicyKindNamed(family.name), family.kind);
    if (family.genes_per_cable > 0) {
      EXPECT_EQ(family.genome_size, kNumCables * family.genes_per_cable) << family.name;
      EXPECT_EQ(family.gene_names.size(), static_cast<size_t>(family.genes_per_cable));
    } else {
      EXPECT_EQ(family.gene_names.size(), static_cast<size_t>(family.genome_size));
    }
    for (int gene : family.periodic_genes) EXPECT_LT(gene, family.genome_size);
    const std::vector<double> genome = RandomGenes(family.genome_size, 7);
    const Policy policy = GenomeToPolicy(family.kind, genome, robot);
    EXPECT_EQ(policy.kind, family.kind);
    const std::vector<double> back = PolicyToGenome(policy, robot);
    ASSERT_EQ(back.size(), genome.size());
    for (size_t i = 0; i < genome.size(); ++i) EXPECT_NEAR(back[i], genome[i], 1e-12) << family.name << i;
  }
  EXPECT_FALSE(PolicyKindNamed("pid"));
}

TEST(ControllerTest, EveryKindSerialisesAndReEvaluatesBitForBit) {
  const RobotSpec robot;
  for (const PolicyFamily& family : PolicyFamilies()) {
    const std::vector<double> genome = RandomGenes(family.genome_size, 11);
    const Policy policy = GenomeToPolicy(family.kind, genome, robot);
    nlohmann::json stored = ToJson(policy, robot);
    stored["genome"] = genome;  // the optimiser's exact genome, as a job stores it
    const auto read = PolicyFromJson(nlohmann::json::parse(stored.dump()), robot);
    ASSERT_TRUE(read.ok()) << family.name << ": " << read.error().message;
    EXPECT_EQ(read->kind, family.kind);
    const Evaluation a = Evaluate(robot, {}, Short(), policy, 3);
    const Evaluation b = Evaluate(robot, {}, Short(), *read, 3);
    EXPECT_TRUE(a.stable) << family.name;
    EXPECT_EQ(a.distance_m, b.distance_m) << family.name;
    EXPECT_EQ(a.final_com_m, b.final_com_m) << family.name;
    // The exact form that travels keeps the genome as given.
    EXPECT_EQ(ExactPolicyJson(*read, stored, robot).at("genome"), stored.at("genome"));
  }
}

TEST(ControllerTest, APolicyOfAnotherKindNeedsItsGenomeAndAgreeingParameters) {
  const RobotSpec robot;
  const Policy cpg = GenomeToPolicy(PolicyKind::kCpg, RandomGenes(168, 5), robot);
  nlohmann::json j = ToJson(cpg, robot);
  EXPECT_TRUE(PolicyFromJson(j, robot).ok());
  j["oscillators"][3]["coupling_per_s"] = j["oscillators"][3]["coupling_per_s"].get<double>() + 0.1;
  auto refused = PolicyFromJson(j, robot);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().field, "oscillators");
  EXPECT_EQ(PolicyFromJson({{"kind", "cpg"}, {"genome", RandomGenes(96, 1)}}, robot).error().field, "genome");
  EXPECT_EQ(PolicyFromJson({{"kind", "feedback"},
                            {"cables", ToJson(Policy{}, robot).at("cables")},
                            {"genome", RandomGenes(9, 1)}},
                           robot)
                .error()
                .field,
            "cables");
  EXPECT_EQ(PolicyFromJson({{"kind", "pid"}, {"genome", RandomGenes(9, 1)}}, robot).error().field, "kind");
  EXPECT_EQ(PolicyFromJson({{"genome", RandomGenes(9, 1)}}, robot).error().field, "genome");
}

Policy CpgWith(double omega_rad_s, double coupling, double reset_gain) {
  Policy policy;
  policy.kind = PolicyKind::kCpg;
  for (int i = 0; i < kNumCables; ++i) {
    policy.cables[i] = {5.0, 1.0, omega_rad_s, 0.1 * i};
    policy.oscillators[i] = {coupling, 1.0, reset_gain};
  }
  return policy;
}

TEST(ControllerTest, AnUncoupledCpgWithoutResetIsTheSinusoid) {
  const Policy cpg = CpgWith(3.0, 0.0, 0.0);
  auto controller = MakeController(cpg, RobotSpec{}, 0.001, {0, 0, -1});
  SensorReading reading;
  std::array<double, kNumCables> targets;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * 0.001;
    reading.t_s = std::floor(t * 100) / 100;
    reading.contacts = (k / 700) % 2 ? 0xfffu : 0u;  // touchdowns, ignored without reset
    controller->Targets(t, reading, {1, 0}, targets);
    for (int i = 0; i < kNumCables; ++i)
      ASSERT_NEAR(targets[i], 5.0 + std::sin(3.0 * t + 0.1 * i), 1e-9) << k;
  }
}

TEST(ControllerTest, ATouchdownResetsTheCablesOfThatRodEnd) {
  const Policy cpg = CpgWith(3.0, 0.0, 1.0);
  auto controller = MakeController(cpg, RobotSpec{}, 0.001, {0, 0, -1});
  SensorReading reading;
  std::array<double, kNumCables> targets;
  controller->Targets(0.0, reading, {1, 0}, targets);
  reading.t_s = 0.001;
  reading.contacts = 1u << 4;  // node 4 touches down: cables 0 {0,4}, 8 {2,4}, 16 {4,10}, 17 {4,11}
  controller->Targets(0.001, reading, {1, 0}, targets);
  for (int i = 0; i < kNumCables; ++i) {
    const bool at_node_4 = kCables[i][0] == 4 || kCables[i][1] == 4;
    if (at_node_4) {
      EXPECT_NEAR(targets[i], 5.0 + std::sin(1.0), 1e-12) << i;  // reset to reset_phase 1 rad
    } else {
      EXPECT_NEAR(targets[i], 5.0 + std::sin(0.003 + 0.1 * i), 1e-12) << i;
    }
  }
  // Still touching is no new touchdown.
  reading.t_s = 0.002;
  controller->Targets(0.002, reading, {1, 0}, targets);
  EXPECT_NEAR(targets[0], 5.0 + std::sin(1.0 + 0.003), 1e-12);
}

// Upward zero crossings of cable i's target over `steps` steps.
int Cycles(Controller& controller, int cable, int steps) {
  std::array<double, kNumCables> targets;
  SensorReading reading;
  int cycles = 0;
  double last = 0.0;
  for (int k = 0; k < steps; ++k) {
    controller.Targets(k * 0.001, reading, {1, 0}, targets);
    const double x = targets[cable] - 5.0;
    if (k > 0 && last < 0 && x >= 0) ++cycles;
    last = x;
  }
  return cycles;
}

TEST(ControllerTest, CouplingLocksATrianglesOscillatorsToOneFrequency) {
  // Cable 0 at 4 rad/s, its triangle mates (3 and 16) at 3 rad/s: uncoupled they cycle at their own
  // rates, coupled they lock to one.
  for (double coupling : {0.0, 2.0}) {
    Policy cpg = CpgWith(3.0, coupling, 0.0);
    cpg.cables[0].omega_rad_s = 4.0;
    auto a = MakeController(cpg, RobotSpec{}, 0.001, {0, 0, -1});
    auto b = MakeController(cpg, RobotSpec{}, 0.001, {0, 0, -1});
    const int fast = Cycles(*a, 0, 200000), slow = Cycles(*b, 3, 200000);
    if (coupling == 0.0) {
      EXPECT_GE(fast - slow, 30) << "200 s at 4 vs 3 rad/s: 127 vs 95 cycles";
    } else {
      EXPECT_LE(std::abs(fast - slow), 1) << fast << " vs " << slow;
    }
  }
}

// The feedback map's targets for a reading with orientation R (body to world) and a goal heading.
std::array<double, kNumCables> FeedbackTargets(const Policy& policy, const btMatrix3x3& R, double heading_rad,
                                               uint32_t contacts, const btVector3& rate_B) {
  auto controller = MakeController(policy, RobotSpec{}, 0.001, {0, 0, -1});
  SensorReading reading;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) reading.orientation_WB[3 * r + c] = R[r][c];
  }
  reading.contacts = contacts;
  reading.rate_B_rad_s = {rate_B.x(), rate_B.y(), rate_B.z()};
  std::array<double, kNumCables> targets;
  controller->Targets(0.0, reading, {std::cos(heading_rad), std::sin(heading_rad)}, targets);
  return targets;
}

TEST(ControllerTest, TheFeedbackMapIsTheSameTowardEveryHeadingAndFromEveryFace) {
  const Policy policy = GenomeToPolicy(PolicyKind::kFeedback, RandomGenes(9, 21), RobotSpec{});
  const btMatrix3x3 R(btQuaternion(btVector3(0.3, -0.5, 0.8).normalized(), 0.9));
  const btVector3 rate(0.4, -0.2, 0.7);
  const uint32_t contacts = (1u << 0) | (1u << 4) | (1u << 10);
  const auto base = FeedbackTargets(policy, R, 0.4, contacts, rate);
  // Yaw: turning the robot and the goal together about the vertical changes nothing.
  const btMatrix3x3 yaw(btQuaternion(btVector3(0, 0, 1), 1.3));
  const auto turned = FeedbackTargets(policy, yaw * R, 0.4 + 1.3, contacts, rate);
  for (int i = 0; i < kNumCables; ++i) EXPECT_NEAR(turned[i], base[i], 1e-12) << i;
  // A symmetry of the structure: a half turn about the body's z axis maps node (x, y, z) to (-x, -y, z),
  // every cable to a cable. The robot so turned (with its contacts and rate mapped alike) gives the
  // permuted targets: the same policy acts the same from the face it is then on.
  const NodePositions rest = RestNodePositions(10.0);
  std::array<int, kNumNodes> image{};
  for (int n = 0; n < kNumNodes; ++n) {
    for (int m = 0; m < kNumNodes; ++m) {
      if (std::abs(rest[m][0] + rest[n][0]) < 1e-9 && std::abs(rest[m][1] + rest[n][1]) < 1e-9 &&
          std::abs(rest[m][2] - rest[n][2]) < 1e-9)
        image[n] = m;
    }
  }
  const btMatrix3x3 half(-1, 0, 0, 0, -1, 0, 0, 0, 1);
  uint32_t mapped_contacts = 0;
  for (int n = 0; n < kNumNodes; ++n) {
    if (contacts >> n & 1u) mapped_contacts |= 1u << image[n];
  }
  // The body turned by `half` under the same world pose: R' = R half (half is its own inverse).
  const auto symmetric = FeedbackTargets(policy, R * half, 0.4, mapped_contacts, half * rate);
  for (int i = 0; i < kNumCables; ++i) {
    int j = 0;
    while (!((kCables[j][0] == std::min(image[kCables[i][0]], image[kCables[i][1]])) &&
             (kCables[j][1] == std::max(image[kCables[i][0]], image[kCables[i][1]]))))
      ++j;
    EXPECT_NEAR(symmetric[j], base[i], 1e-12) << i << " -> " << j;
  }
}

TEST(ControllerTest, AClosedLoopPolicyIsDeterministicAndReadsItsSensors) {
  const RobotSpec robot;
  const Policy policy = GenomeToPolicy(PolicyKind::kFeedback, RandomGenes(9, 4), robot);
  Condition slow;
  slow.sensors = SensorSpec{};
  slow.sensors->rate_hz = 2.0;
  const Evaluation a = Evaluate(robot, {}, Short(), policy, 9);
  const Evaluation b = Evaluate(robot, {}, Short(), policy, 9);
  const Evaluation c = Evaluate(robot, slow, Short(), policy, 9);
  EXPECT_EQ(a.final_com_m, b.final_com_m);
  EXPECT_NE(a.final_com_m, c.final_com_m) << "a slower sensor changes what the controller does";
}

}  // namespace
}  // namespace sim

namespace sim {
namespace {

// The goal reaches a closed-loop controller and no open-loop one: a feedback policy acts differently
// toward two headings, a sinusoid the same (only its measured figures follow the goal).
TEST(ControllerTest, TheGoalSteersAClosedLoopPolicyOnly) {
  const RobotSpec robot;
  Goal east, west;
  east.kind = west.kind = Goal::Kind::kHeading;
  east.heading_rad = 0.0;
  west.heading_rad = std::numbers::pi;
  const Policy feedback = GenomeToPolicy(PolicyKind::kFeedback, RandomGenes(9, 4), robot);
  const Policy sinusoid = GenomeToPolicy(PolicyKind::kSinusoid, RandomGenes(96, 4), robot);
  EXPECT_NE(Evaluate(robot, {}, Short(), feedback, 9, nullptr, {}, east).final_com_m,
            Evaluate(robot, {}, Short(), feedback, 9, nullptr, {}, west).final_com_m);
  const Evaluation a = Evaluate(robot, {}, Short(), sinusoid, 9, nullptr, {}, east);
  const Evaluation b = Evaluate(robot, {}, Short(), sinusoid, 9, nullptr, {}, west);
  EXPECT_EQ(a.final_com_m, b.final_com_m);
  EXPECT_NEAR(a.heading_displacement_m, -b.heading_displacement_m, 1e-9);
}

}  // namespace
}  // namespace sim
