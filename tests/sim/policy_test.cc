#include "sim/policy.h"

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace sim {
namespace {

TEST(PolicyTest, GenomeMapsInsideTheBoundsAndBack) {
  const RobotSpec robot;
  internal::Rng rng(3);
  const auto genome = testing::RandomGenome(rng);
  const Policy p = GenomeToPolicy(genome, robot);
  const double l_g = robot.cable_length_m();
  for (const CableSignal& c : p.cables) {
    EXPECT_GE(c.C_m, 0.5 * l_g);
    EXPECT_LE(c.C_m, 1.0 * l_g);
    EXPECT_GE(c.A_m, 0.0);
    EXPECT_LE(c.A_m, 0.3 * l_g);
    EXPECT_LE(c.omega_rad_s, 4 * M_PI);
    EXPECT_LT(c.phi_rad, 2 * M_PI);
  }
  // Round trip within a few ulps of [0, 1].
  const auto back = PolicyToGenome(p, robot);
  for (int i = 0; i < kGenomeSize; ++i) EXPECT_NEAR(back[i], genome[i], 1e-14);
  // Corners map to the bounds.
  const Policy lo = GenomeToPolicy(std::vector<double>(kGenomeSize, 0.0), robot);
  EXPECT_DOUBLE_EQ(lo.cables[0].C_m, 0.5 * l_g);
  const Policy hi = GenomeToPolicy(std::vector<double>(kGenomeSize, 1.0), robot);
  EXPECT_DOUBLE_EQ(hi.cables[0].A_m, 0.3 * l_g);
  EXPECT_DOUBLE_EQ(hi.cables[0].omega_rad_s, 4 * M_PI);
}

TEST(PolicyTest, JsonWithGenomeOrCablesOrBoth) {
  const RobotSpec robot;
  internal::Rng rng(4);
  const auto genome = testing::RandomGenome(rng);
  const nlohmann::json full = ToJson(GenomeToPolicy(genome, robot), robot);
  auto from_genome = PolicyFromJson({{"genome", full["genome"]}}, robot);
  auto from_cables = PolicyFromJson({{"cables", full["cables"]}}, robot);
  auto from_both = PolicyFromJson(full, robot);
  ASSERT_TRUE(from_genome.ok());
  ASSERT_TRUE(from_cables.ok()) << from_cables.error().field << " " << from_cables.error().message;
  ASSERT_TRUE(from_both.ok());
  for (int i = 0; i < kNumCables; ++i) {
    EXPECT_EQ(from_genome->cables[i].C_m, GenomeToPolicy(genome, robot).cables[i].C_m);
    EXPECT_NEAR(from_cables->cables[i].phi_rad, from_genome->cables[i].phi_rad, 1e-12);
  }
}

TEST(PolicyTest, BadPoliciesNameTheField) {
  const RobotSpec robot;
  const nlohmann::json good = ToJson(GenomeToPolicy(std::vector<double>(kGenomeSize, 0.5), robot), robot);
  nlohmann::json short_genome = {{"genome", std::vector<double>(95, 0.5)}};
  EXPECT_EQ(PolicyFromJson(short_genome, robot).error().field, "genome");
  nlohmann::json out_of_range = {{"genome", good["genome"]}};
  out_of_range["genome"][7] = 1.5;
  EXPECT_EQ(PolicyFromJson(out_of_range, robot).error().field, "genome[7]");
  nlohmann::json bad_c = {{"cables", good["cables"]}};
  bad_c["cables"][2]["C_m"] = 100.0;
  EXPECT_EQ(PolicyFromJson(bad_c, robot).error().field, "cables[2].C_m");
  nlohmann::json missing = {{"cables", good["cables"]}};
  missing["cables"][4].erase("phi_rad");
  EXPECT_EQ(PolicyFromJson(missing, robot).error().field, "cables[4].phi_rad");
  nlohmann::json disagree = good;
  disagree["cables"][1]["A_m"] = 0.0;
  EXPECT_EQ(PolicyFromJson(disagree, robot).error().field, "cables[1]");
  EXPECT_FALSE(PolicyFromJson(nlohmann::json::object(), robot).ok());
}

TEST(PolicyTest, HandcodedControllerSharesOneSignalPerTriangle) {
  const RobotSpec robot;
  const Policy p = HandcodedPolicy(robot, 2.0, 0.3);
  for (const auto& triangle : kTriangles) {
    for (int cable : triangle) {
      EXPECT_EQ(p.cables[cable].phi_rad, p.cables[triangle[0]].phi_rad);
      EXPECT_EQ(p.cables[cable].omega_rad_s, 2.0);
    }
  }
  // Representable as a genome inside the bounds: the round trip changes nothing measurable.
  const Policy back = GenomeToPolicy(PolicyToGenome(p, robot), robot);
  for (int i = 0; i < kNumCables; ++i) EXPECT_NEAR(back.cables[i].C_m, p.cables[i].C_m, 1e-12);
  // The phases differ between triangles: a travelling wave, not a uniform pulse.
  EXPECT_NE(p.cables[kTriangles[0][0]].phi_rad, p.cables[kTriangles[7][0]].phi_rad);
}

}  // namespace
}  // namespace sim
