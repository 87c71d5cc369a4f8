// Job spec validation (jobs/spec.cc): every bad field is named, defaults are filled in.
#include "jobs/spec.h"

#include <gtest/gtest.h>

#include <fstream>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "base/task.h"
#include "optim/config.h"
#include "sim/evaluate.h"
#include "sim/policy.h"

namespace jobs {
namespace {

// CheckExtension on the blocks as JSON (as a stored spec holds them).
std::optional<Error> Extension(const nlohmann::json& algorithm, int repeats, const nlohmann::json& budget,
                               const nlohmann::json& extended, int64_t generation, int64_t evaluations,
                               bool completed) {
  return CheckExtension(*optim::AlgorithmFromJson(algorithm), repeats, *optim::BudgetFromJson(budget),
                        *optim::BudgetFromJson(extended), generation, evaluations, completed);
}

std::set<std::string> Fields(const Error& error) {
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
  EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidField);
  const auto fields = Fields(parsed.error());
  for (const char* field : {"name", "seed", "bogus", "algorithm.population", "algorithm.mutation_rate",
                            "algorithm.nope", "robot.rod_length_m", "robot.rod_mass_kg", "episode.dt_s",
                            "episode.duration_s", "budget.generations", "condition.noise"}) {
    EXPECT_TRUE(fields.count(field)) << "not named: " << field;
  }
}

// Every problem of a refused spec, as "field: message" lines.
std::vector<std::string> Problems(const nlohmann::json& spec) {
  auto parsed = ParseJobSpec(spec);
  std::vector<std::string> out;
  if (!parsed) {
    for (const auto& e : parsed.error().errors) out.push_back(e.field + ": " + e.message);
  }
  return out;
}

TEST(SpecTest, CrossFieldBoundsAreJudgedOnTheValuesGiven) {
  using Lines = std::vector<std::string>;
  // Issue 18 finding 10: the keys of a refused block were also read one at a time over the defaults, so
  // survivors 5000 was judged against the default population of 10.
  EXPECT_EQ(
      Problems(
          {{"algorithm",
            {{"name", "centralized"}, {"population", 10000}, {"survivors", 5000}, {"mutation_rate", 2}}}}),
      Lines{"algorithm.mutation_rate: must be in [0, 1], got 2"});
  EXPECT_EQ(
      Problems({{"algorithm", {{"name", "ccea"}, {"population", 100}, {"survivors", 50}, {"samples", 0}}}}),
      Lines{"algorithm.samples: must be in [1, 100000], got 0"});
  // Every bad key is still named, each once.
  EXPECT_EQ(Problems({{"algorithm", {{"name", "centralized"}, {"population", 1}, {"survivors", 9}, {"x", 1}}},
                      {"budget", {{"generations", 0}, {"evaluations", 0}}}}),
            (Lines{"algorithm.x: is not a known field; known: name, reeval, population, survivors, "
                   "mutation_scale, mutation_rate, crossover, reevaluate_survivors",
                   "algorithm.population: must be in [2, 10000], got 1",
                   "budget.generations: must be in [1, 10000000], got 0",
                   "budget.evaluations: must be in [1, 10000000000], got 0"}));
}

// The objective block: its defaults in the echo, its fields' errors named, and `repeats` in the algorithm
// block (where it was) refused with a message that says where it went. Repeats count in the job's steps.
TEST(SpecTest, TheObjectiveBlockIsReadEchoedAndChecked) {
  auto defaults = ParseJobSpec({{"algorithm", {{"name", "random"}}}});
  ASSERT_TRUE(defaults.ok());
  EXPECT_EQ(ToJson(*defaults).at("objective"),
            nlohmann::json({{"repeats", 1},
                            {"common_random_numbers", false},
                            {"task", base::TaskFields().Write(base::Task{})}}));
  EXPECT_EQ(ToJson(*defaults).at("objective").at("task").at("kind"), "distance");
  auto robust = ParseJobSpec({{"algorithm", {{"name", "random"}}},
                              {"objective", {{"repeats", 4}, {"common_random_numbers", true}}},
                              {"condition", {{"start_jitter_m", 0.05}}}});
  ASSERT_TRUE(robust.ok());
  EXPECT_EQ(robust->objective.repeats, 4);
  EXPECT_TRUE(robust->objective.common_random_numbers);
  EXPECT_EQ(JobSpecFromStored(ToJson(*robust)).value().objective.repeats, 4);
  EXPECT_EQ(Fields(ParseJobSpec({{"algorithm", {{"name", "random"}}},
                                 {"objective", {{"repeats", 0}, {"common_random_numbers", 1}, {"x", 1}}}})
                       .error()),
            (std::set<std::string>{"objective.repeats", "objective.common_random_numbers", "objective.x"}));
  auto moved = ParseJobSpec({{"algorithm", {{"name", "random"}, {"repeats", 2}}}});
  ASSERT_FALSE(moved.ok());
  EXPECT_EQ(Fields(moved.error()), std::set<std::string>{"algorithm.repeats"});
  EXPECT_NE(moved.error().errors.at(0).message.find("objective"), std::string::npos);
  // 10 samples x 1000 repeats x 10000 generations of a 65 s episode: past the steps of a job.
  auto heavy = ParseJobSpec({{"algorithm", {{"name", "random"}}},
                             {"objective", {{"repeats", 1000}}},
                             {"budget", {{"generations", 10000}}}});
  ASSERT_FALSE(heavy.ok());
  EXPECT_EQ(Fields(heavy.error()), std::set<std::string>{"budget"});
}

TEST(SpecTest, TheTaskBlockIsReadEchoedStoredAndChecked) {
  const nlohmann::json heading = {{"kind", "heading"}, {"heading_rad", 0.5}, {"goal_headings", 4}};
  auto spec = ParseJobSpec({{"algorithm", {{"name", "random"}}}, {"objective", {{"task", heading}}}});
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  EXPECT_EQ(spec->objective.task.kind, base::TaskKind::kHeading);
  EXPECT_EQ(spec->objective.task.goal_headings, 4);
  EXPECT_EQ(spec->objective.task.heading_jitter_rad, 0.0);
  // The echo has every field, and reads back as the same task.
  const nlohmann::json echo = ToJson(*spec).at("objective").at("task");
  EXPECT_EQ(echo.at("heading_rad"), 0.5);
  EXPECT_EQ(echo.at("target_distance_m"), base::Task{}.target_distance_m);
  EXPECT_EQ(JobSpecFromStored(ToJson(*spec)).value().objective.task, spec->objective.task);
  // Four goal headings make two episodes of one policy differ: the objective is noisy.
  EXPECT_TRUE(sim::Stochastic(spec->robot, spec->condition, spec->episode, spec->objective.task));
  EXPECT_FALSE(sim::Stochastic(spec->robot, spec->condition, spec->episode, base::Task{}));
  // A stored spec without a task, or with a null one, measures the distance.
  nlohmann::json stored = ToJson(*spec);
  stored["objective"].erase("task");
  EXPECT_EQ(JobSpecFromStored(stored).value().objective.task, base::Task{});
  stored["objective"]["task"] = nullptr;
  EXPECT_EQ(JobSpecFromStored(stored).value().objective.task, base::Task{});
  // Every bad value is named by its dotted path.
  auto bad = ParseJobSpec({{"algorithm", {{"name", "random"}}},
                           {"objective",
                            {{"task",
                              {{"kind", "north"},
                               {"goal_headings", 0},
                               {"heading_jitter_rad", -1},
                               {"target_distance_m", 1e6},
                               {"radius", 1}}}}}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(Fields(bad.error()),
            (std::set<std::string>{"objective.task.kind", "objective.task.goal_headings",
                                   "objective.task.heading_jitter_rad", "objective.task.target_distance_m",
                                   "objective.task.radius"}));
  auto not_object = ParseJobSpec({{"algorithm", {{"name", "random"}}}, {"objective", {{"task", "heading"}}}});
  ASSERT_FALSE(not_object.ok());
  EXPECT_EQ(Fields(not_object.error()), std::set<std::string>{"objective.task"});
}

TEST(SpecTest, AGridBudgetBeyondTheGridIsRefusedAtSubmit) {
  using Lines = std::vector<std::string>;
  const nlohmann::json grid = {{"name", "wave_grid"}, {"grid", {1, 1}}};
  // Issue 18 finding 10: grid [1, 1] with 3 generations stopped after 1.
  EXPECT_EQ(
      Problems({{"algorithm", grid}, {"budget", {{"generations", 3}}}}),
      Lines{"budget.generations: must be at most 1: the grid [1, 1] has 1 point, all asked in 1 generation, "
            "got 3"});
  // An empty budget is the grid's (at most 100 generations).
  for (const nlohmann::json& empty : {nlohmann::json(nullptr), nlohmann::json::object()}) {
    auto defaulted = ParseJobSpec({{"algorithm", grid}, {"budget", empty}});
    ASSERT_TRUE(defaulted.ok());
    EXPECT_EQ(optim::ToJson(defaulted->budget), nlohmann::json({{"generations", 1}}));
  }
  auto absent = ParseJobSpec({{"algorithm", {{"name", "wave_grid"}}}});
  ASSERT_TRUE(absent.ok());
  EXPECT_EQ(optim::ToJson(absent->budget),
            nlohmann::json({{"generations", 8}}));  // 16 x 8 points, 16 a generation
  // A job stored before the rule reads back as it was.
  nlohmann::json stored = ToJson(*absent);
  stored["budget"] = {{"generations", 100}};
  auto old = JobSpecFromStored(stored);
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(optim::ToJson(old->budget), stored["budget"]);
}

TEST(SpecTest, TheHandSetControllerIsOneCandidateAndRefusesTheGridSearchsKeys) {
  using Lines = std::vector<std::string>;
  // Its one candidate in one generation: an empty budget is that, a larger one is refused.
  auto absent = ParseJobSpec({{"algorithm", {{"name", "handcoded"}}}});
  ASSERT_TRUE(absent.ok());
  EXPECT_EQ(optim::ToJson(absent->budget), nlohmann::json({{"generations", 1}}));
  EXPECT_EQ(
      optim::ToJson(absent->algorithm),
      nlohmann::json({{"name", "handcoded"}, {"reeval", 10}, {"omega_rad_s", 4.0}, {"direction_rad", 0.0}}));
  EXPECT_EQ(
      Problems({{"algorithm", {{"name", "handcoded"}}}, {"budget", {{"generations", 5}}}}),
      Lines{"budget.generations: must be at most 1: the hand-set controller is 1 candidate, all asked in "
            "1 generation, got 5"});
  // The request of an earlier version's grid search names the algorithm it is now.
  const std::string now =
      "handcoded is now the paper's hand-set controller, evaluated as given; the grid search over its omega "
      "and wave direction is \"wave_grid\"";
  EXPECT_EQ(Problems({{"algorithm", {{"name", "handcoded"}, {"grid", {6, 6}}}}}),
            Lines{"algorithm.grid: " + now});
  EXPECT_EQ(Problems({{"algorithm", {{"name", "handcoded"}, {"samples", 36}}}}),
            Lines{"algorithm.samples: " + now});
}

TEST(SpecTest, AGridSearchStoredAsHandcodedReadsBackAsWaveGrid) {
  // What an earlier version stored for {"algorithm": {"name": "handcoded", "grid": [6, 6]}}: every
  // default filled in, the grid search under its old name.
  auto today = ParseJobSpec({{"algorithm", {{"name", "wave_grid"}, {"grid", {6, 6}}}}, {"seed", 11}});
  ASSERT_TRUE(today.ok());
  nlohmann::json stored = ToJson(*today);
  stored["algorithm"]["name"] = "handcoded";
  auto old = JobSpecFromStored(stored);
  ASSERT_TRUE(old.ok()) << old.error().message;
  EXPECT_EQ(ToJson(*old), ToJson(*today));
  EXPECT_EQ(UpgradeStoredSpec(stored), ToJson(*today));
  // A stored hand-set controller stays what it is.
  auto hand_set = ParseJobSpec({{"algorithm", {{"name", "handcoded"}}}});
  ASSERT_TRUE(hand_set.ok());
  EXPECT_EQ(UpgradeStoredSpec(ToJson(*hand_set)), ToJson(*hand_set));
  // An extension of the old job is judged as the grid search's: the 36 points take 3 generations of 16.
  auto beyond = Extension(UpgradeStoredSpec(stored)["algorithm"], 1, stored["budget"], {{"generations", 4}},
                          3, 36, true);
  ASSERT_TRUE(beyond);
  EXPECT_EQ(beyond->code, ErrorCode::kInvalidField);
}

TEST(SpecTest, AnExtensionThatCannotRunIsRefused) {
  const nlohmann::json grid = {{"name", "wave_grid"}, {"grid", {2, 2}}, {"samples", 2}};
  const nlohmann::json random = {{"name", "random"}};  // with 3 repeats (the objective's)
  const nlohmann::json g2 = {{"generations", 2}};
  // A grid walked: 409 (and a larger budget than the grid is a 422 whatever the state).
  auto walked = Extension(grid, 1, g2, {{"generations", 3}}, 2, 4, true);
  ASSERT_TRUE(walked);
  EXPECT_EQ(walked->code, ErrorCode::kInvalidField);
  EXPECT_EQ(walked->errors.at(0).field, "generations");
  // Completed with budget left: the algorithm ended by itself (an old stored grid job, or NLopt).
  auto ended = Extension(grid, 1, {{"generations", 5}}, {{"generations", 6}}, 2, 4, true);
  ASSERT_TRUE(ended);
  EXPECT_EQ(ended->code, ErrorCode::kConflict);
  EXPECT_NE(ended->message.find("the grid [2, 2] has 4 points, all asked"), std::string::npos)
      << ended->message;
  auto nlopt = Extension({{"name", "nlopt"}, {"nlopt_algorithm", "GN_DIRECT_L"}}, 1, g2, {{"generations", 3}},
                         1, 20, true);
  ASSERT_TRUE(nlopt);
  EXPECT_EQ(nlopt->code, ErrorCode::kConflict);
  // The other limit binds: extending one alone runs nothing.
  auto other = Extension(random, 3, {{"generations", 10}, {"evaluations", 30}},
                         {{"generations", 10}, {"evaluations", 60}}, 10, 30, true);
  ASSERT_TRUE(other);
  EXPECT_EQ(other->code, ErrorCode::kInvalidField);
  EXPECT_EQ(other->errors.at(0).field, "generations");
  // Too few evaluations for one more candidate of 3 repeats: 2 left after adding 2.
  auto few = Extension(random, 3, {{"evaluations", 30}}, {{"evaluations", 32}}, 10, 30, true);
  ASSERT_TRUE(few);
  EXPECT_EQ(few->errors.at(0).field, "evaluations");
  EXPECT_EQ(
      few->errors.at(0).message,
      "leaves 2 evaluations, and one more candidate needs 3 (objective.repeats): give at least 1 evaluations "
      "to add");
  // Budgets that let the job run.
  EXPECT_FALSE(Extension(random, 3, {{"evaluations", 30}}, {{"evaluations", 33}}, 10, 30, true));
  EXPECT_FALSE(Extension(random, 3, g2, {{"generations", 3}}, 2, 6, true));
  EXPECT_FALSE(Extension(grid, 1, {{"generations", 1}}, g2, 1, 2, true));
  EXPECT_FALSE(Extension(random, 3, g2, {{"generations", 3}}, 1, 3, false));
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
  EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidField);
  const std::set<std::string> fields = Fields(parsed.error());
  EXPECT_EQ(fields.size(), parsed.error().errors.size());  // no duplicates
  EXPECT_TRUE(fields.count("k19999"));
  EXPECT_TRUE(fields.count("episode.e19999"));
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
  for (const char* seed : {"-1", "1.5", "\"-1\"", "\"1.5\"", "\" 1\"", "\"18446744073709551616\"", "null"}) {
    auto parsed = ParseJobSpec(
        nlohmann::json::parse(std::string(R"({"algorithm": {"name": "random"}, "seed": )") + seed + "}"));
    ASSERT_FALSE(parsed.ok()) << seed;
    EXPECT_TRUE(Fields(parsed.error()).count("seed")) << seed;
  }
  auto big = ParseJobSpec(
      nlohmann::json::parse(R"({"algorithm": {"name": "random"}, "seed": 18446744073709551615})"));
  ASSERT_TRUE(big.ok());
  EXPECT_EQ(big->seed, 18446744073709551615ULL);
  // The same as a string of its digits (for clients whose numbers are doubles), exactly.
  auto text = ParseJobSpec(
      nlohmann::json::parse(R"({"algorithm": {"name": "random"}, "seed": "18446744073709551615"})"));
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->seed, 18446744073709551615ULL);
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
  EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidField);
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
  EXPECT_EQ(past.error().code, ErrorCode::kInvalidField);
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

// Specs and policies as main (commit bc05ee7, before the declared fields) stored and echoed them: a job
// spec with obstacles, a fixed layout seed, broken cables and a uint64 seed; one from a shorthand
// condition; an evaluation job's spec; a policy exported by GET /v1/jobs/1/best and what POST
// /v1/policies stored of it.
const nlohmann::json& Captured() {
  static const nlohmann::json captured = nlohmann::json::parse(
      R"json({"job_spec":{"algorithm":{"name":"random","reeval":10,"repeats":1,"samples":2},"budget":{"generations":1},"condition":{"broken_cables":[3,7],"max_speed_m_s":5.0,"noise":0.1,"obstacles":{"clearance_m":8.0,"density_per_100m2":1.2,"extent_m":null,"layout_seed":4611686018427387904,"radius_max_m":1.5,"radius_min_m":0.6},"start_jitter_m":0.0},"episode":{"dt_s":0.001,"duration_s":0.1,"settle_s":0.1},"name":"captured","robot":{"cable_anchor_offset_m":0.25,"damping_N_s_per_m":50.0,"drop_height_m":0.02,"friction":0.8,"gravity_m_per_s2":9.81,"ground":true,"max_stretch":0.25,"payload_damping_N_s_per_m":50.0,"payload_mass_kg":20.0,"payload_radius_m":1.0,"payload_rest_ratio":0.99,"payload_stiffness_N_per_m":2000.0,"restitution":0.0,"rod_axial_damping_N_m_s_per_rad":1.0,"rod_length_m":10.0,"rod_mass_kg":10.0,"rod_radius_m":0.25,"settle_damping_N_s_per_m":200.0,"settle_rest_ratio":0.85,"stiffness_N_per_m":2000.0},"seed":18446744073709551615},"job_spec_shorthand":{"algorithm":{"name":"cmaes","population":0,"reeval":10,"repeats":1,"sigma0":0.3},"budget":{"generations":100},"condition":{"broken_cables":[],"max_speed_m_s":5.0,"noise":0.2,"obstacles":null,"start_jitter_m":0.0},"episode":{"dt_s":0.001,"duration_s":60.0,"settle_s":5.0},"name":"","robot":{"cable_anchor_offset_m":0.25,"damping_N_s_per_m":50.0,"drop_height_m":0.02,"friction":1.0,"gravity_m_per_s2":9.81,"ground":true,"max_stretch":0.25,"payload_damping_N_s_per_m":50.0,"payload_mass_kg":20.0,"payload_radius_m":1.0,"payload_rest_ratio":0.99,"payload_stiffness_N_per_m":2000.0,"restitution":0.0,"rod_axial_damping_N_m_s_per_rad":1.0,"rod_length_m":10.0,"rod_mass_kg":10.0,"rod_radius_m":0.25,"settle_damping_N_s_per_m":200.0,"settle_rest_ratio":0.85,"stiffness_N_per_m":2000.0},"seed":1},"evaluation_spec":{"condition":{"broken_cables":[1,2],"max_speed_m_s":5.0,"noise":0.0,"obstacles":null,"start_jitter_m":0.0},"episode":{"dt_s":0.001,"duration_s":0.1,"settle_s":0.1},"policy":{"cables":[{"A_m":0.200804350499894,"C_m":4.402546628363718,"omega_rad_s":6.094485446872984,"phi_rad":4.1713273920856055},{"A_m":0.8553283058521037,"C_m":4.934572564607585,"omega_rad_s":1.11984238789017,"phi_rad":3.3665668119487475},{"A_m":1.1716022233331973,"C_m":4.938128077574389,"omega_rad_s":0.2662341736220386,"phi_rad":6.02360006615843},{"A_m":0.6394537753018829,"C_m":5.397969366986575,"omega_rad_s":11.742198521057787,"phi_rad":2.780505092239339},{"A_m":0.7856532210134224,"C_m":3.4928997448553014,"omega_rad_s":9.312131599999876,"phi_rad":5.638997663426407},{"A_m":1.1635194501764465,"C_m":3.8940559942413437,"omega_rad_s":0.6080626146758255,"phi_rad":1.9697397286673266},{"A_m":1.5810419297320246,"C_m":5.609566086135789,"omega_rad_s":0.04111974218807462,"phi_rad":3.0856045089664925},{"A_m":0.2733408054201072,"C_m":3.563580555006197,"omega_rad_s":12.044555625733516,"phi_rad":0.34012040483211214},{"A_m":1.341573886929239,"C_m":3.635941615947133,"omega_rad_s":8.254720283050139,"phi_rad":3.974027090869336},{"A_m":0.9234054092883485,"C_m":4.544783338374897,"omega_rad_s":7.862471071769114,"phi_rad":5.337914716736192},{"A_m":1.0679177555498744,"C_m":4.28684941377636,"omega_rad_s":4.08313051668638,"phi_rad":1.9529286797138226},{"A_m":0.07842724266519277,"C_m":4.0034043536123285,"omega_rad_s":3.8675855325063266,"phi_rad":4.064960437122221},{"A_m":0.3096565364464906,"C_m":4.226978816626897,"omega_rad_s":2.215493761075312,"phi_rad":4.08004222256679},{"A_m":0.3566031162200661,"C_m":4.80320219832817,"omega_rad_s":1.8632844372800712,"phi_rad":0.2936334473818309},{"A_m":1.4045415374505605,"C_m":3.930416002608449,"omega_rad_s":3.136418965138876,"phi_rad":4.685661403230912},{"A_m":0.42577377957311957,"C_m":5.518749275852407,"omega_rad_s":4.3293473913855784,"phi_rad":2.206868119040214},{"A_m":1.7236355344093925,"C_m":3.7179681757046317,"omega_rad_s":8.87038588965127,"phi_rad":1.780047169052765},{"A_m":0.24096770153212219,"C_m":4.848433081547826,"omega_rad_s":3.4756594890575854,"phi_rad":5.2518665714204635},{"A_m":0.6384069901280162,"C_m":6.108417993833407,"omega_rad_s":3.743074137393468,"phi_rad":4.483210840413081},{"A_m":1.1827555036625588,"C_m":4.700800083934615,"omega_rad_s":9.315646623265318,"phi_rad":1.1999323137854625},{"A_m":1.7280601830835354,"C_m":5.804606228413923,"omega_rad_s":11.727983804789346,"phi_rad":4.823013193640336},{"A_m":0.12261146904887248,"C_m":4.629697793761416,"omega_rad_s":5.492350118886376,"phi_rad":5.332955141951181},{"A_m":0.19978115850486125,"C_m":4.133000123457151,"omega_rad_s":7.1317244573415834,"phi_rad":5.195749351441967},{"A_m":1.2101832920545743,"C_m":3.2991154440359605,"omega_rad_s":3.0467030600743654,"phi_rad":3.1931053325132184}],"genome":[0.4378657077735456,0.10930404374571745,0.48498374223572704,0.6638873737050487,0.6116246509367413,0.46558175819929803,0.0891142257582761,0.5358057493707664,0.6127858766090776,0.6377394730392518,0.02118624237596667,0.958685725737782,0.762969412838856,0.3480745474635425,0.9344144686963449,0.4425311297220772,0.14077627967907202,0.42765544583487636,0.7410358874311103,0.8974743522179606,0.27179336209566973,0.6333397686079842,0.048388085417520044,0.3134938144218937,0.8320766119271992,0.8606102199530482,0.0032722051139482122,0.4910892100286578,0.1638605356092354,0.1487878887023656,0.9584752825903928,0.05413184367544721,0.18749355914946608,0.730260327826429,0.6568897684441795,0.6324860554929596,0.4843200227361599,0.502638239662736,0.6256755679945434,0.8495555129715392,0.40007915572016994,0.5813007974123224,0.324925202510001,0.31081825288238374,0.3075063867182556,0.042690383658479325,0.3077726776645411,0.6469585470409931,0.3805255005719146,0.16855566884698758,0.17630339173219522,0.6493588877451476,0.5687192689757952,0.194110150094571,0.14827546428966198,0.04673321460793234,0.2836684911013677,0.7645355753995696,0.24958829095450952,0.7457461739791064,0.8024159658923418,0.23176189018008497,0.34451851885050866,0.3512339698971634,0.21428332138437056,0.9382283470738687,0.7058828807352997,0.2833033058914822,0.5834916135762716,0.13116620294332704,0.276584194093883,0.8358605253006514,0.9950009627369505,0.3475047497865905,0.29786437566280133,0.7135251661749122,0.5352748784629525,0.6438105498759532,0.7413156040949993,0.19097515911465157,0.8957764556527006,0.9406368207500313,0.9332832975169594,0.7676063903652881,0.5120529677339333,0.06674123017395339,0.4370673353060629,0.8487661721288708,0.3498321879106533,0.10874708856866622,0.5675246000776389,0.8269291923484985,0.07748659205648734,0.6587403468389464,0.2424489260720195,0.5081984974825688]},"policy_id":"1","robot":{"cable_anchor_offset_m":0.25,"damping_N_s_per_m":50.0,"drop_height_m":0.02,"friction":0.8,"gravity_m_per_s2":9.81,"ground":true,"max_stretch":0.25,"payload_damping_N_s_per_m":50.0,"payload_mass_kg":20.0,"payload_radius_m":1.0,"payload_rest_ratio":0.99,"payload_stiffness_N_per_m":2000.0,"restitution":0.0,"rod_axial_damping_N_m_s_per_rad":1.0,"rod_length_m":10.0,"rod_mass_kg":10.0,"rod_radius_m":0.25,"settle_damping_N_s_per_m":200.0,"settle_rest_ratio":0.85,"stiffness_N_per_m":2000.0},"seeds":[1,2]},"exported_policy":{"cables":[{"A_m":0.200804350499894,"C_m":4.402546628363718,"omega_rad_s":6.094485446872984,"phi_rad":4.1713273920856055},{"A_m":0.8553283058521037,"C_m":4.934572564607585,"omega_rad_s":1.11984238789017,"phi_rad":3.3665668119487475},{"A_m":1.1716022233331973,"C_m":4.938128077574389,"omega_rad_s":0.2662341736220386,"phi_rad":6.02360006615843},{"A_m":0.6394537753018829,"C_m":5.397969366986575,"omega_rad_s":11.742198521057787,"phi_rad":2.780505092239339},{"A_m":0.7856532210134224,"C_m":3.4928997448553014,"omega_rad_s":9.312131599999876,"phi_rad":5.638997663426407},{"A_m":1.1635194501764465,"C_m":3.8940559942413437,"omega_rad_s":0.6080626146758255,"phi_rad":1.9697397286673266},{"A_m":1.5810419297320246,"C_m":5.609566086135789,"omega_rad_s":0.04111974218807462,"phi_rad":3.0856045089664925},{"A_m":0.2733408054201072,"C_m":3.563580555006197,"omega_rad_s":12.044555625733516,"phi_rad":0.34012040483211214},{"A_m":1.341573886929239,"C_m":3.635941615947133,"omega_rad_s":8.254720283050139,"phi_rad":3.974027090869336},{"A_m":0.9234054092883485,"C_m":4.544783338374897,"omega_rad_s":7.862471071769114,"phi_rad":5.337914716736192},{"A_m":1.0679177555498744,"C_m":4.28684941377636,"omega_rad_s":4.08313051668638,"phi_rad":1.9529286797138226},{"A_m":0.07842724266519277,"C_m":4.0034043536123285,"omega_rad_s":3.8675855325063266,"phi_rad":4.064960437122221},{"A_m":0.3096565364464906,"C_m":4.226978816626897,"omega_rad_s":2.215493761075312,"phi_rad":4.08004222256679},{"A_m":0.3566031162200661,"C_m":4.80320219832817,"omega_rad_s":1.8632844372800712,"phi_rad":0.2936334473818309},{"A_m":1.4045415374505605,"C_m":3.930416002608449,"omega_rad_s":3.136418965138876,"phi_rad":4.685661403230912},{"A_m":0.42577377957311957,"C_m":5.518749275852407,"omega_rad_s":4.3293473913855784,"phi_rad":2.206868119040214},{"A_m":1.7236355344093925,"C_m":3.7179681757046317,"omega_rad_s":8.87038588965127,"phi_rad":1.780047169052765},{"A_m":0.24096770153212219,"C_m":4.848433081547826,"omega_rad_s":3.4756594890575854,"phi_rad":5.2518665714204635},{"A_m":0.6384069901280162,"C_m":6.108417993833407,"omega_rad_s":3.743074137393468,"phi_rad":4.483210840413081},{"A_m":1.1827555036625588,"C_m":4.700800083934615,"omega_rad_s":9.315646623265318,"phi_rad":1.1999323137854625},{"A_m":1.7280601830835354,"C_m":5.804606228413923,"omega_rad_s":11.727983804789346,"phi_rad":4.823013193640336},{"A_m":0.12261146904887248,"C_m":4.629697793761416,"omega_rad_s":5.492350118886376,"phi_rad":5.332955141951181},{"A_m":0.19978115850486125,"C_m":4.133000123457151,"omega_rad_s":7.1317244573415834,"phi_rad":5.195749351441967},{"A_m":1.2101832920545743,"C_m":3.2991154440359605,"omega_rad_s":3.0467030600743654,"phi_rad":3.1931053325132184}],"condition":{"broken_cables":[3,7],"max_speed_m_s":5.0,"noise":0.1,"obstacles":{"clearance_m":8.0,"density_per_100m2":1.2,"extent_m":null,"layout_seed":4611686018427387904,"radius_max_m":1.5,"radius_min_m":0.6},"start_jitter_m":0.0},"created_at":"2026-12-17T19:56:42.602Z","episode":{"dt_s":0.001,"duration_s":0.1,"settle_s":0.1},"fitness_m":0.1574194988068768,"generation":1,"genome":[0.4378657077735456,0.10930404374571745,0.48498374223572704,0.6638873737050487,0.6116246509367413,0.46558175819929803,0.0891142257582761,0.5358057493707664,0.6127858766090776,0.6377394730392518,0.02118624237596667,0.958685725737782,0.762969412838856,0.3480745474635425,0.9344144686963449,0.4425311297220772,0.14077627967907202,0.42765544583487636,0.7410358874311103,0.8974743522179606,0.27179336209566973,0.6333397686079842,0.048388085417520044,0.3134938144218937,0.8320766119271992,0.8606102199530482,0.0032722051139482122,0.4910892100286578,0.1638605356092354,0.1487878887023656,0.9584752825903928,0.05413184367544721,0.18749355914946608,0.730260327826429,0.6568897684441795,0.6324860554929596,0.4843200227361599,0.502638239662736,0.6256755679945434,0.8495555129715392,0.40007915572016994,0.5813007974123224,0.324925202510001,0.31081825288238374,0.3075063867182556,0.042690383658479325,0.3077726776645411,0.6469585470409931,0.3805255005719146,0.16855566884698758,0.17630339173219522,0.6493588877451476,0.5687192689757952,0.194110150094571,0.14827546428966198,0.04673321460793234,0.2836684911013677,0.7645355753995696,0.24958829095450952,0.7457461739791064,0.8024159658923418,0.23176189018008497,0.34451851885050866,0.3512339698971634,0.21428332138437056,0.9382283470738687,0.7058828807352997,0.2833033058914822,0.5834916135762716,0.13116620294332704,0.276584194093883,0.8358605253006514,0.9950009627369505,0.3475047497865905,0.29786437566280133,0.7135251661749122,0.5352748784629525,0.6438105498759532,0.7413156040949993,0.19097515911465157,0.8957764556527006,0.9406368207500313,0.9332832975169594,0.7676063903652881,0.5120529677339333,0.06674123017395339,0.4370673353060629,0.8487661721288708,0.3498321879106533,0.10874708856866622,0.5675246000776389,0.8269291923484985,0.07748659205648734,0.6587403468389464,0.2424489260720195,0.5081984974825688],"id":"1","job_id":"1","reevaluation":{"mean_m":0.1574194988068768,"sd_m":0.00023055472157370514,"seeds":10,"training_fitness_m":0.1573764977819069},"robot":{"cable_anchor_offset_m":0.25,"damping_N_s_per_m":50.0,"drop_height_m":0.02,"friction":0.8,"gravity_m_per_s2":9.81,"ground":true,"max_stretch":0.25,"payload_damping_N_s_per_m":50.0,"payload_mass_kg":20.0,"payload_radius_m":1.0,"payload_rest_ratio":0.99,"payload_stiffness_N_per_m":2000.0,"restitution":0.0,"rod_axial_damping_N_m_s_per_rad":1.0,"rod_length_m":10.0,"rod_mass_kg":10.0,"rod_radius_m":0.25,"settle_damping_N_s_per_m":200.0,"settle_rest_ratio":0.85,"stiffness_N_per_m":2000.0},"updated_at":"2026-12-17T19:56:42.602Z"},"imported_policy":{"cables":[{"A_m":0.200804350499894,"C_m":4.402546628363718,"omega_rad_s":6.094485446872984,"phi_rad":4.1713273920856055},{"A_m":0.8553283058521037,"C_m":4.934572564607585,"omega_rad_s":1.11984238789017,"phi_rad":3.3665668119487475},{"A_m":1.1716022233331973,"C_m":4.938128077574389,"omega_rad_s":0.2662341736220386,"phi_rad":6.02360006615843},{"A_m":0.6394537753018829,"C_m":5.397969366986575,"omega_rad_s":11.742198521057787,"phi_rad":2.780505092239339},{"A_m":0.7856532210134224,"C_m":3.4928997448553014,"omega_rad_s":9.312131599999876,"phi_rad":5.638997663426407},{"A_m":1.1635194501764465,"C_m":3.8940559942413437,"omega_rad_s":0.6080626146758255,"phi_rad":1.9697397286673266},{"A_m":1.5810419297320246,"C_m":5.609566086135789,"omega_rad_s":0.04111974218807462,"phi_rad":3.0856045089664925},{"A_m":0.2733408054201072,"C_m":3.563580555006197,"omega_rad_s":12.044555625733516,"phi_rad":0.34012040483211214},{"A_m":1.341573886929239,"C_m":3.635941615947133,"omega_rad_s":8.254720283050139,"phi_rad":3.974027090869336},{"A_m":0.9234054092883485,"C_m":4.544783338374897,"omega_rad_s":7.862471071769114,"phi_rad":5.337914716736192},{"A_m":1.0679177555498744,"C_m":4.28684941377636,"omega_rad_s":4.08313051668638,"phi_rad":1.9529286797138226},{"A_m":0.07842724266519277,"C_m":4.0034043536123285,"omega_rad_s":3.8675855325063266,"phi_rad":4.064960437122221},{"A_m":0.3096565364464906,"C_m":4.226978816626897,"omega_rad_s":2.215493761075312,"phi_rad":4.08004222256679},{"A_m":0.3566031162200661,"C_m":4.80320219832817,"omega_rad_s":1.8632844372800712,"phi_rad":0.2936334473818309},{"A_m":1.4045415374505605,"C_m":3.930416002608449,"omega_rad_s":3.136418965138876,"phi_rad":4.685661403230912},{"A_m":0.42577377957311957,"C_m":5.518749275852407,"omega_rad_s":4.3293473913855784,"phi_rad":2.206868119040214},{"A_m":1.7236355344093925,"C_m":3.7179681757046317,"omega_rad_s":8.87038588965127,"phi_rad":1.780047169052765},{"A_m":0.24096770153212219,"C_m":4.848433081547826,"omega_rad_s":3.4756594890575854,"phi_rad":5.2518665714204635},{"A_m":0.6384069901280162,"C_m":6.108417993833407,"omega_rad_s":3.743074137393468,"phi_rad":4.483210840413081},{"A_m":1.1827555036625588,"C_m":4.700800083934615,"omega_rad_s":9.315646623265318,"phi_rad":1.1999323137854625},{"A_m":1.7280601830835354,"C_m":5.804606228413923,"omega_rad_s":11.727983804789346,"phi_rad":4.823013193640336},{"A_m":0.12261146904887248,"C_m":4.629697793761416,"omega_rad_s":5.492350118886376,"phi_rad":5.332955141951181},{"A_m":0.19978115850486125,"C_m":4.133000123457151,"omega_rad_s":7.1317244573415834,"phi_rad":5.195749351441967},{"A_m":1.2101832920545743,"C_m":3.2991154440359605,"omega_rad_s":3.0467030600743654,"phi_rad":3.1931053325132184}],"genome":[0.4378657077735456,0.10930404374571745,0.48498374223572704,0.6638873737050487,0.6116246509367413,0.46558175819929803,0.0891142257582761,0.5358057493707664,0.6127858766090776,0.6377394730392518,0.02118624237596667,0.958685725737782,0.762969412838856,0.3480745474635425,0.9344144686963449,0.4425311297220772,0.14077627967907202,0.42765544583487636,0.7410358874311103,0.8974743522179606,0.27179336209566973,0.6333397686079842,0.048388085417520044,0.3134938144218937,0.8320766119271992,0.8606102199530482,0.0032722051139482122,0.4910892100286578,0.1638605356092354,0.1487878887023656,0.9584752825903928,0.05413184367544721,0.18749355914946608,0.730260327826429,0.6568897684441795,0.6324860554929596,0.4843200227361599,0.502638239662736,0.6256755679945434,0.8495555129715392,0.40007915572016994,0.5813007974123224,0.324925202510001,0.31081825288238374,0.3075063867182556,0.042690383658479325,0.3077726776645411,0.6469585470409931,0.3805255005719146,0.16855566884698758,0.17630339173219522,0.6493588877451476,0.5687192689757952,0.194110150094571,0.14827546428966198,0.04673321460793234,0.2836684911013677,0.7645355753995696,0.24958829095450952,0.7457461739791064,0.8024159658923418,0.23176189018008497,0.34451851885050866,0.3512339698971634,0.21428332138437056,0.9382283470738687,0.7058828807352997,0.2833033058914822,0.5834916135762716,0.13116620294332704,0.276584194093883,0.8358605253006514,0.9950009627369505,0.3475047497865905,0.29786437566280133,0.7135251661749122,0.5352748784629525,0.6438105498759532,0.7413156040949993,0.19097515911465157,0.8957764556527006,0.9406368207500313,0.9332832975169594,0.7676063903652881,0.5120529677339333,0.06674123017395339,0.4370673353060629,0.8487661721288708,0.3498321879106533,0.10874708856866622,0.5675246000776389,0.8269291923484985,0.07748659205648734,0.6587403468389464,0.2424489260720195,0.5081984974825688],"condition":{"broken_cables":[3,7],"max_speed_m_s":5.0,"noise":0.1,"obstacles":{"clearance_m":8.0,"density_per_100m2":1.2,"extent_m":null,"layout_seed":4611686018427387904,"radius_max_m":1.5,"radius_min_m":0.6},"start_jitter_m":0.0},"episode":{"dt_s":0.001,"duration_s":0.1,"settle_s":0.1},"robot":{"cable_anchor_offset_m":0.25,"damping_N_s_per_m":50.0,"drop_height_m":0.02,"friction":0.8,"gravity_m_per_s2":9.81,"ground":true,"max_stretch":0.25,"payload_damping_N_s_per_m":50.0,"payload_mass_kg":20.0,"payload_radius_m":1.0,"payload_rest_ratio":0.99,"payload_stiffness_N_per_m":2000.0,"restitution":0.0,"rod_axial_damping_N_m_s_per_rad":1.0,"rod_length_m":10.0,"rod_mass_kg":10.0,"rod_radius_m":0.25,"settle_damping_N_s_per_m":200.0,"settle_rest_ratio":0.85,"stiffness_N_per_m":2000.0},"fitness_m":0.1574194988068768,"reevaluation":{"mean_m":0.1574194988068768,"sd_m":0.00023055472157370514,"seeds":10,"training_fitness_m":0.1573764977819069}}})json");
  return captured;
}

// The fields declared since the capture with the value a block stored without them meant
// (sim::FieldEffect::StoredWithoutMeans): the paper's preset, Bullet's capsule-box inertia, no ramp.
void AddStoredWithout(nlohmann::json& holder) {
  holder["robot"]["preset"] = "iscen2013";
  holder["robot"]["rod_inertia"] = "bullet_capsule_box";
  holder["episode"]["ramp_s"] = 0.0;
  // Declared since with the default the job ran with: flat ground.
  holder["condition"]["slope_deg"] = 0.0;
  holder["condition"]["slope_direction_rad"] = 0.0;
}

// What the build before those fields (commit 3c641ad) measured for tests/fixtures/handcoded_policy.json
// in the default episode at seed 0, bit for bit: 29.900725435137844 m. A spec stored then, read back
// today, must measure the same.
TEST(SpecTest, ASpecStoredBeforeTheModelChangedEvaluatesAsItDidThen) {
  std::ifstream in(std::string(TENSEGRITY_FIXTURES_DIR) + "/handcoded_policy.json");
  nlohmann::json stored = nlohmann::json::parse(in);
  const nlohmann::json& old = Captured().at("evaluation_spec");
  stored["robot"] = old.at("robot");
  stored["robot"]["friction"] = 1.0;
  stored["episode"] = {{"settle_s", 5.0}, {"duration_s", 60.0}, {"dt_s", 0.001}};
  stored["condition"] = {{"noise", 0.0},
                         {"broken_cables", nlohmann::json::array()},
                         {"obstacles", nullptr},
                         {"max_speed_m_s", 5.0},
                         {"start_jitter_m", 0.0}};
  auto spec = ParseEvaluationRequest("1", stored, nlohmann::json::object());
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  auto policy = sim::PolicyFromJson(stored, spec->robot);
  ASSERT_TRUE(policy.ok());
  const sim::Evaluation then = sim::Evaluate(spec->robot, spec->condition, spec->episode, *policy, 0);
  EXPECT_EQ(then.distance_m, 29.900725435137844);
  // Submitted today without those keys, the same policy runs on today's model.
  const sim::Evaluation now = sim::Evaluate({}, {}, {}, *policy, 0);
  EXPECT_NE(now.distance_m, then.distance_m);
}

TEST(SpecTest, SpecsStoredBeforeTheDeclaredFieldsReadBackAndEchoTheSame) {
  for (const char* key : {"job_spec", "job_spec_shorthand"}) {
    const nlohmann::json& stored = Captured().at(key);
    auto spec = JobSpecFromStored(stored);
    ASSERT_TRUE(spec.ok()) << key << ": " << spec.error().message;
    // The same, but for `repeats`, which has since moved from the algorithm block to the objective.
    // A spec stored before the held-out test existed reads with the default test block (its job, once
    // it completes, is tested as a new one is).
    nlohmann::json expected = stored;
    expected["test"] = {{"seeds", 10}, {"start_jitter_m", 0.05}};
    // Nor did it know tasks: it measured the distance.
    expected["objective"] = {{"repeats", stored["algorithm"]["repeats"]},
                             {"common_random_numbers", false},
                             {"task", base::TaskFields().Write(base::Task{})}};
    expected["algorithm"].erase("repeats");
    // The motor's acceleration limit came later too: unset, as the job ran; and so did the robot's
    // preset, its rod inertia and the control ramp: the capsule box and no ramp, as the job ran; and the
    // terrain: none, flat ground as the job ran.
    expected["condition"]["max_acceleration_m_s2"] = nullptr;
    // The start face, the sensors and the controller family came later still: the paper's face, the
    // default sensors, the sinusoid.
    expected["condition"]["start_face"] = 0;
    expected["condition"]["sensors"] = nullptr;
    expected["policy"] = {{"kind", "sinusoid"}};
    expected["condition"]["terrain"] = nullptr;
    // And the yaw of start jitter: the full turn, as the job ran.
    expected["condition"]["start_yaw_jitter_rad"] = std::numbers::pi;
    AddStoredWithout(expected);
    // The labels came later: none (they are never read by the run).
    expected["tags"] = nlohmann::json::array();
    expected["user_attrs"] = nlohmann::json::object();
    EXPECT_EQ(ToJson(*spec), expected) << key;
    nlohmann::json repeated = stored;
    repeated["algorithm"]["repeats"] = 3;
    EXPECT_EQ(JobSpecFromStored(repeated).value().objective.repeats, 3) << key;
  }
  const nlohmann::json& evaluation = Captured().at("evaluation_spec");
  auto spec = EvaluationSpecFromStored(evaluation);
  ASSERT_TRUE(spec.ok());
  nlohmann::json expected = evaluation;
  expected["condition"]["max_acceleration_m_s2"] = nullptr;
  expected["condition"]["start_face"] = 0;
  expected["condition"]["sensors"] = nullptr;
  expected["condition"]["terrain"] = nullptr;
  expected["condition"]["start_yaw_jitter_rad"] = std::numbers::pi;
  AddStoredWithout(expected);
  EXPECT_EQ(ToJson(*spec), expected);
}

TEST(SpecTest, AnExportedPolicyImportsAsBefore) {
  auto imported = ParsePolicyImport(Captured().at("exported_policy"));
  ASSERT_TRUE(imported.ok()) << imported.error().message;
  const nlohmann::json& before = Captured().at("imported_policy");
  EXPECT_EQ(imported->policy.at("cables"), before.at("cables"));
  EXPECT_EQ(imported->policy.at("genome"), before.at("genome"));
  EXPECT_EQ(imported->policy.at("reevaluation"), before.at("reevaluation"));
  nlohmann::json blocks = before;
  blocks["condition"]["max_acceleration_m_s2"] = nullptr;  // declared since: unset
  blocks["condition"]["start_face"] = 0;                   // and these: their defaults
  blocks["condition"]["sensors"] = nullptr;
  blocks["condition"]["terrain"] = nullptr;  // likewise
  blocks["condition"]["start_yaw_jitter_rad"] = std::numbers::pi;
  AddStoredWithout(blocks);
  EXPECT_EQ(imported->robot, blocks.at("robot"));
  EXPECT_EQ(imported->condition, blocks.at("condition"));
  EXPECT_EQ(imported->episode, blocks.at("episode"));
  EXPECT_EQ(imported->fitness_m, before.at("fitness_m").get<double>());
}

// Only an export (it has created_at) reads as stored: a hand-written file's partial robot is a submission
// and gets today's model for what it leaves out.
TEST(SpecTest, APolicyFileReadsAsStoredOnlyWhenItIsAnExport) {
  nlohmann::json file = {{"genome", std::vector<double>(96, 0.5)},
                         {"robot", {{"stiffness_N_per_m", 1000}}},
                         {"episode", {{"duration_s", 1}}}};
  auto submitted = ParsePolicyImport(file);
  ASSERT_TRUE(submitted.ok()) << submitted.error().message;
  EXPECT_EQ(submitted->robot.at("rod_inertia"), "solid_cylinder");
  EXPECT_EQ(submitted->episode.at("ramp_s"), 1.0);
  file["created_at"] = "2026-12-17T19:56:42.602Z";
  auto exported = ParsePolicyImport(file);
  ASSERT_TRUE(exported.ok()) << exported.error().message;
  EXPECT_EQ(exported->robot.at("rod_inertia"), "bullet_capsule_box");
  EXPECT_EQ(exported->robot.at("stiffness_N_per_m"), 1000.0);
  EXPECT_EQ(exported->episode.at("ramp_s"), 0.0);
}

TEST(SpecTest, APolicyImportNamesEveryBadField) {
  auto bad = ParsePolicyImport(nlohmann::json::parse(
      R"({"genome": [0.5], "robot": {"x": 1}, "evaluation_seed": -1, "reduced_genome": {}, "zz": 1})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidField);
  EXPECT_EQ(Fields(bad.error()),
            (std::set<std::string>{"zz", "evaluation_seed", "reduced_genome", "robot.x", "genome"}));
  // The informational blocks hold numbers only: nothing nested is stored.
  auto nested = ParsePolicyImport({{"genome", std::vector<double>(96, 0.5)},
                                   {"reevaluation", {{"seeds", {{"a", 1}}}}},
                                   {"reduced_genome", {{0.5}}}});
  ASSERT_FALSE(nested.ok());
  EXPECT_EQ(Fields(nested.error()), (std::set<std::string>{"reevaluation", "reduced_genome"}));
  auto none = ParsePolicyImport(nlohmann::json::parse(R"({"fitness_m": 3})"));
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(Fields(none.error()), std::set<std::string>{"cables"});
}

TEST(SpecTest, AnEvaluationRequestNamesEveryBadField) {
  const nlohmann::json& policy = Captured().at("exported_policy");
  auto bad = ParseEvaluationRequest(
      "1", policy, nlohmann::json::parse(R"({"seeds": [], "episode": {"dt_s": "a"}, "q": 1})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(Fields(bad.error()), (std::set<std::string>{"q", "episode.dt_s", "seeds"}));
  auto seeds = ParseEvaluationRequest("1", policy, nlohmann::json::parse(R"({"seeds": [1, -2, 1.5]})"));
  ASSERT_FALSE(seeds.ok());
  EXPECT_EQ(Fields(seeds.error()), (std::set<std::string>{"seeds[1]", "seeds[2]"}));
  // The policy's own condition and episode are the defaults.
  auto plain = ParseEvaluationRequest("1", policy, nlohmann::json::object());
  ASSERT_TRUE(plain.ok());
  nlohmann::json episode = policy.at("episode");
  episode["ramp_s"] = 0.0;  // stored before the ramp: none, as it was trained
  EXPECT_EQ(sim::ToJson(plain->episode), episode);
  EXPECT_EQ(plain->seeds, std::vector<uint64_t>{0});
}

TEST(SpecTest, SchemasAreDerivedFromTheDeclarations) {
  const nlohmann::json job = JobSpecSchema();
  EXPECT_EQ(job.at("additionalProperties"), false);
  EXPECT_EQ(job.at("required"), nlohmann::json::array({"algorithm"}));
  const nlohmann::json& condition = job.at("properties").at("condition");
  ASSERT_TRUE(condition.contains("oneOf")) << condition.dump();
  const nlohmann::json& noise = condition.at("oneOf").at(0).at("oneOf").at(0).at("properties").at("noise");
  EXPECT_EQ(noise.at("maximum"), 10.0);
  EXPECT_EQ(noise.at("default"), 0.0);
  EXPECT_EQ(job.at("properties").at("robot").at("properties").at("rod_length_m").at("default"), 10.0);
  EXPECT_EQ(job.at("properties").at("budget").at("default"), nlohmann::json({{"generations", 100}}));
  EXPECT_TRUE(job.at("properties").at("budget").at("properties").contains("evaluations"));
  EXPECT_TRUE(job.at("properties").at("algorithm").contains("oneOf"));  // the registry's rows
  EXPECT_EQ(EvaluationRequestSchema().at("properties").at("seeds").at("maxItems"), kMaxEvaluationSeeds);
  // The largest family's genome (cpg: 24 cables x 7 genes); each family's size is checked on reading.
  EXPECT_EQ(PolicyImportSchema().at("properties").at("genome").at("maxItems"), 168);
}

// A stored spec is decoded, not judged against today's request limits (which may have been tightened
// since it was accepted): a job stored under looser limits resumes. What is not a limit (a type, an
// unknown key) still fails, as an error, never a throw.
TEST(SpecTest, AStoredJobSpecIsDecodedWithoutTodaysRequestLimits) {
  auto accepted =
      ParseJobSpec({{"algorithm", {{"name", "random"}, {"samples", 4}}}, {"budget", {{"generations", 2}}}});
  ASSERT_TRUE(accepted.ok());
  nlohmann::json stored = ToJson(*accepted);
  stored["test"]["seeds"] = kMaxTestSeeds + 50;
  stored["name"] = std::string(kMaxJobNameLength + 10, 'n');
  stored["episode"]["duration_s"] = 7200.0;  // over the 3600 s of a request
  stored["algorithm"]["samples"] = optim::kMaxSamples * 2;
  stored["budget"]["generations"] = optim::kMaxGenerations * 10;  // and more steps than a job may have
  const auto refused = ParseJobSpec(stored);
  ASSERT_FALSE(refused.ok());
  std::set<std::string> fields;
  for (const auto& e : refused.error().errors) fields.insert(e.field);
  EXPECT_EQ(fields, (std::set<std::string>{"test.seeds", "name", "episode.duration_s", "algorithm.samples",
                                           "budget.generations"}));
  const auto resumed = JobSpecFromStored(stored);
  ASSERT_TRUE(resumed.ok()) << resumed.error().message;
  EXPECT_EQ(resumed->test.seeds, kMaxTestSeeds + 50);
  EXPECT_EQ(resumed->episode.duration_s, 7200.0);
  EXPECT_EQ(resumed->budget.generations, optim::kMaxGenerations * 10);
  EXPECT_EQ(optim::ToJson(resumed->algorithm).at("samples"), optim::kMaxSamples * 2);
  EXPECT_EQ(ToJson(*resumed), stored);

  for (const auto& [key, value] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"seed", "five"}, {"test", {{"seeds", 1.5}}}, {"unknown", 1}, {"algorithm", {{"name", "nope"}}}}) {
    nlohmann::json bad = ToJson(*accepted);
    bad[key] = value;
    EXPECT_FALSE(JobSpecFromStored(bad).ok()) << key;
  }
}

TEST(SpecTest, AStoredEvaluationSpecIsDecodedWithoutLimitsAndNeverThrows) {
  EvaluationSpec spec;
  spec.policy_id = "3";
  spec.policy = {{"genome", std::vector<double>(sim::kGenomeSize, 0.5)}};
  spec.seeds = {1, 2};
  spec.levels.push_back({"noise", 0.1, sim::Condition{}});
  nlohmann::json stored = ToJson(spec);
  stored["episode"]["settle_s"] = 900.0;  // over the 600 s of a request
  const auto decoded = EvaluationSpecFromStored(stored);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded->episode.settle_s, 900.0);
  EXPECT_EQ(decoded->seeds, (std::vector<uint64_t>{1, 2}));
  EXPECT_EQ(decoded->levels.size(), 1u);
  // Every malformed shape is an error (500), none an exception.
  std::vector<nlohmann::json> bad = {nlohmann::json::array(), nlohmann::json(3)};
  for (const char* key : {"policy", "robot", "condition", "episode", "seeds"}) {
    nlohmann::json b = stored;
    b.erase(key);
    bad.push_back(b);
  }
  for (const nlohmann::json& value :
       {nlohmann::json("x"), nlohmann::json::array(), nlohmann::json({-1}), nlohmann::json({"1"})}) {
    nlohmann::json b = stored;
    b["seeds"] = value;
    bad.push_back(b);
  }
  for (const nlohmann::json& value :
       {nlohmann::json(1), nlohmann::json({1}), nlohmann::json({{{"field", 1}}}),
        nlohmann::json({{{"field", "noise"}}})}) {
    nlohmann::json b = stored;
    b["levels"] = value;
    bad.push_back(b);
  }
  nlohmann::json id = stored;
  id["policy_id"] = 3;
  bad.push_back(id);
  for (const nlohmann::json& b : bad) {
    Result<EvaluationSpec> result = InvalidField("x", "unset");
    EXPECT_NO_THROW(result = EvaluationSpecFromStored(b)) << b.dump();
    EXPECT_FALSE(result.ok()) << b.dump();
  }
}

TEST(SpecTest, TheReferenceListsEveryBlock) {
  std::set<std::string> names;
  for (const SpecBlock& block : JobSpecBlocks()) {
    names.insert(block.name);
    EXPECT_FALSE(block.rows.empty()) << block.name;
  }
  EXPECT_EQ(names, (std::set<std::string>{"job", "condition", "obstacles", "terrain", "sensors", "controller",
                                          "episode", "robot", "algorithm", "budget", "objective", "test",
                                          "evaluate", "policy"}));
}

TEST(SpecTest, ExtendRequestNeedsOnePositiveAmount) {
  auto both = ParseExtendRequest({{"generations", 3}, {"evaluations", 100}});
  ASSERT_TRUE(both.has_value());
  EXPECT_EQ(both->generations, 3);
  EXPECT_EQ(both->evaluations, 100);
  auto one = ParseExtendRequest({{"evaluations", 7}});
  ASSERT_TRUE(one.has_value());
  EXPECT_FALSE(one->generations.has_value());

  // Nothing to add, a zero, a fraction and an unknown key: each named.
  auto empty = ParseExtendRequest(nlohmann::json::object());
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidField);
  EXPECT_EQ(empty.error().errors.at(0).field, "generations");
  EXPECT_EQ(empty.error().errors.at(0).message, "is required, unless evaluations is given");
  auto bad = ParseExtendRequest({{"generations", 0}, {"evaluations", 1.5}, {"epochs", 2}});
  ASSERT_FALSE(bad.has_value());
  std::vector<std::string> fields;
  for (const auto& e : bad.error().errors) fields.push_back(e.field);
  EXPECT_EQ(fields, (std::vector<std::string>{"generations", "evaluations", "epochs"}));
  EXPECT_EQ(ParseExtendRequest(nlohmann::json::array()).error().errors.at(0).field, "body");
  // The schema says the same: both keys optional, at least one, nothing else.
  const nlohmann::json schema = ExtendRequestSchema();
  EXPECT_EQ(schema["anyOf"],
            nlohmann::json::parse(R"([{"required": ["generations"]}, {"required": ["evaluations"]}])"));
  EXPECT_EQ(schema["additionalProperties"], false);
  EXPECT_EQ(schema["properties"]["generations"]["minimum"], 1);
}

TEST(SpecTest, BackupRequestNeedsAPathString) {
  auto ok = ParseBackupRequest({{"path", "/tmp/x.db"}});
  ASSERT_TRUE(ok.has_value());
  EXPECT_EQ(ok->path, "/tmp/x.db");
  for (const nlohmann::json& body : {nlohmann::json::object(), nlohmann::json{{"path", 3}}}) {
    auto bad = ParseBackupRequest(body);
    ASSERT_FALSE(bad.has_value());
    EXPECT_EQ(bad.error().errors.at(0).field, "path") << body;
  }
  auto extra = ParseBackupRequest({{"path", "/tmp/x.db"}, {"overwrite", true}});
  ASSERT_FALSE(extra.has_value());
  EXPECT_EQ(extra.error().errors.at(0).field, "overwrite");
  EXPECT_EQ(BackupRequestSchema()["required"], nlohmann::json::array({"path"}));
}

}  // namespace
}  // namespace jobs
