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


// Physics-step limits (issue 7): at the edge accepted, one step past it a 422 naming the field.
nlohmann::json SpecWith(const std::string& episode, const std::string& budget) {
  return nlohmann::json::parse(R"({"algorithm": {"name": "random", "samples": 10}, "episode": )" + episode +
                               R"(, "budget": )" + budget + "}");
}

TEST(SpecTest, StepsPerEpisodeAreLimitedAtTheEdge) {
  // 1 s + 1999 s at 1 ms: 1000 + 1999000 = 2e6 steps, exactly kMaxStepsPerEpisode.
  auto at_edge = ParseJobSpec(SpecWith(R"({"settle_s": 1, "duration_s": 1999})", R"({"generations": 1})"));
  ASSERT_TRUE(at_edge.ok());
  EXPECT_EQ(EpisodeSteps(at_edge->episode), kMaxStepsPerEpisode);
  // One more millisecond of control: 2e6 + 1 steps.
  auto past = ParseJobSpec(SpecWith(R"({"settle_s": 1, "duration_s": 1999.001})", R"({"generations": 1})"));
  ASSERT_FALSE(past.ok());
  EXPECT_EQ(past.error().status, 422);
  EXPECT_EQ(Fields(past.error()), std::set<std::string>{"episode"});
  // The issue's request: 3600 s at dt 1e-5 is 3.6e8 steps of control plus 5e5 of settling.
  auto huge = ParseJobSpec(SpecWith(R"({"duration_s": 3600, "dt_s": 1e-5})", R"({"generations": 1})"));
  ASSERT_FALSE(huge.ok());
  EXPECT_EQ(Fields(huge.error()), std::set<std::string>{"episode"});
}

TEST(SpecTest, StepsPerJobAreLimitedAtTheEdge) {
  // Episodes of 1 s + 9 s at 1 ms = 1e4 steps; 1e11 / 1e4 = 1e7 episodes per job.
  const std::string episode = R"({"settle_s": 1, "duration_s": 9})";
  EXPECT_TRUE(ParseJobSpec(SpecWith(episode, R"({"evaluations": 10000000})")).ok());
  auto past = ParseJobSpec(SpecWith(episode, R"({"evaluations": 10000001})"));
  ASSERT_FALSE(past.ok());
  EXPECT_EQ(Fields(past.error()), std::set<std::string>{"budget"});
  // By generations: 10 samples per generation, so 1e6 generations are 1e7 episodes.
  EXPECT_TRUE(ParseJobSpec(SpecWith(episode, R"({"generations": 1000000})")).ok());
  EXPECT_FALSE(ParseJobSpec(SpecWith(episode, R"({"generations": 1000001})")).ok());
  // Both: the smaller bound counts.
  EXPECT_TRUE(ParseJobSpec(SpecWith(episode, R"({"generations": 9000000, "evaluations": 10000000})")).ok());
}

}  // namespace
}  // namespace server
