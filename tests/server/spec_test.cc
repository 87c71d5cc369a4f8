// Job spec validation (server/spec.cc): every bad field is named, defaults are filled in.
#include "server/spec.h"

#include <gtest/gtest.h>

#include <set>

namespace server {
namespace {

std::set<std::string> Fields(const ApiError& error) {
  std::set<std::string> fields;
  for (const auto& e : error.errors) fields.insert(e.field);
  return fields;
}

TEST(SpecTest, MinimalSpecGetsEveryDefault) {
  auto spec = ParseJobSpec(nlohmann::json::parse(R"({"algorithm": {"name": "ccea"}})"));
  ASSERT_TRUE(spec.ok());
  const nlohmann::json echoed = ToJson(*spec);
  // DESIGN.md §6/§8/§12 defaults: seed 1, 60 s of control, ccea with 50 samples, 100 generations.
  EXPECT_EQ(echoed["seed"], 1);
  EXPECT_EQ(echoed["episode"]["duration_s"], 60.0);
  EXPECT_EQ(echoed["algorithm"]["samples"], 50);
  EXPECT_EQ(echoed["budget"]["generations"], 100);
  EXPECT_EQ(echoed["robot"]["rod_length_m"], 10.0);
  EXPECT_EQ(echoed["condition"]["noise"], 0.0);
  // The echo parses back to the same spec (the store keeps the echo).
  auto again = ParseJobSpec(echoed);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(ToJson(*again), echoed);
}

TEST(SpecTest, EveryBadFieldIsNamed) {
  const auto spec = nlohmann::json::parse(R"({
    "name": 7, "seed": -1, "bogus": true,
    "algorithm": {"name": "centralized", "population": "ten", "mutation_rate": 2.0, "nope": 1},
    "robot": {"rod_length_m": -1, "rod_mass_kg": "heavy"},
    "episode": {"dt_s": 0, "duration_s": -5},
    "budget": {"generations": 0},
    "condition": {"noise": -0.5}
  })");
  auto parsed = ParseJobSpec(spec);
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.error().status, 422);
  const auto fields = Fields(parsed.error());
  for (const char* field : {"name", "seed", "bogus", "algorithm.population", "algorithm.mutation_rate",
                            "algorithm.nope", "robot.rod_length_m", "robot.rod_mass_kg", "episode.dt_s",
                            "episode.duration_s", "budget.generations", "condition.noise"}) {
    EXPECT_TRUE(fields.count(field)) << "not named: " << field;
  }
}

TEST(SpecTest, EveryUnknownKeyIsNamedOnce) {
  // 20,000 unknown keys at the top level and in a block: each named once (the list is capped only
  // when the problem is serialised). The old linear de-duplication made this quadratic.
  nlohmann::json spec = {{"algorithm", {{"name", "random"}}}, {"episode", nlohmann::json::object()}};
  for (int i = 0; i < 20000; ++i) {
    const std::string n = std::to_string(i);
    spec[std::string("k") += n] = 1;  // not "k" + n: GCC 12 warns falsely (-Wrestrict)
    spec["episode"][std::string("e") += n] = 1;
  }
  auto parsed = ParseJobSpec(spec);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().status, 422);
  const std::set<std::string> fields = Fields(parsed.error());
  EXPECT_EQ(fields.size(), parsed.error().errors.size());  // no duplicates
  EXPECT_TRUE(fields.count("k19999"));
  EXPECT_TRUE(fields.count("episode.e19999"));
  EXPECT_LT(DumpJson(ProblemJson(parsed.error(), "/v1/jobs")).size(), size_t{65536});
}

TEST(SpecTest, AlgorithmIsRequiredAndNamesAreChecked) {
  auto missing = ParseJobSpec(nlohmann::json::object());
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Fields(missing.error()).count("algorithm"));
  auto unknown = ParseJobSpec(nlohmann::json::parse(R"({"algorithm": {"name": "simulated_annealing"}})"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_TRUE(Fields(unknown.error()).count("algorithm.name"));
}

TEST(SpecTest, SeedMustBeANonNegativeInteger) {
  for (const char* seed : {"-1", "1.5", "\"1\"", "null"}) {
    auto parsed = ParseJobSpec(
        nlohmann::json::parse(std::string(R"({"algorithm": {"name": "random"}, "seed": )") + seed + "}"));
    ASSERT_FALSE(parsed.ok()) << seed;
    EXPECT_TRUE(Fields(parsed.error()).count("seed")) << seed;
  }
  auto big = ParseJobSpec(
      nlohmann::json::parse(R"({"algorithm": {"name": "random"}, "seed": 18446744073709551615})"));
  ASSERT_TRUE(big.ok());
  EXPECT_EQ(big->seed, 18446744073709551615ULL);
}

TEST(SpecTest, NameLengthIsLimitedAtTheEdge) {
  nlohmann::json spec = {{"algorithm", {{"name", "random"}}}, {"name", std::string(kMaxJobNameLength, 'x')}};
  EXPECT_TRUE(ParseJobSpec(spec).ok());
  spec["name"] = std::string(kMaxJobNameLength + 1, 'x');
  auto parsed = ParseJobSpec(spec);
  ASSERT_FALSE(parsed.ok());
  EXPECT_TRUE(Fields(parsed.error()).count("name"));
}

TEST(SpecTest, ConditionShorthandsAndUnknownCondition) {
  auto noisy =
      ParseJobSpec(nlohmann::json::parse(R"({"algorithm": {"name": "random"}, "condition": "noise:0.1"})"));
  ASSERT_TRUE(noisy.ok());
  EXPECT_EQ(noisy->condition.noise, 0.1);
  auto unknown =
      ParseJobSpec(nlohmann::json::parse(R"({"algorithm": {"name": "random"}, "condition": "windy"})"));
  ASSERT_FALSE(unknown.ok());
  bool named = false;
  for (const auto& e : unknown.error().errors) named = named || e.field.rfind("condition", 0) == 0;
  EXPECT_TRUE(named);
}

TEST(SpecTest, CceaGenomeMustFitTheRobot) {
  auto parsed = ParseJobSpec(nlohmann::json::parse(R"({"algorithm": {"name": "ccea", "agents": 10}})"));
  ASSERT_FALSE(parsed.ok());
  EXPECT_TRUE(Fields(parsed.error()).count("algorithm.agents"));
}

TEST(SpecTest, NonObjectSpecIsRefused) {
  auto parsed = ParseJobSpec(nlohmann::json::parse("[1, 2]"));
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.error().status, 422);
  EXPECT_TRUE(Fields(parsed.error()).count("spec"));
}

}  // namespace
}  // namespace server
