// Properties every algorithm must have, checked for each of them: improvement on analytic objectives,
// save -> load -> continue equal to an uninterrupted run, thread-count independence, and state JSON
// round trips.
#include "optim/optimizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <set>

#include "optim/json_util.h"
#include "optim/registry.h"
#include "tests/optim/test_objectives.h"

namespace optim {
namespace {

using nlohmann::json;
using testing::Make;

// One configuration under test: the algorithm block, the genome dimension, a generation budget for the
// relation tests, and the generations after which a run is cut, saved and resumed.
struct Case {
  std::string label;
  json config;
  int dimension;
  int64_t generations;
  std::vector<int64_t> cuts;
  // What the optimiser is told of the objective (noisy cases re-evaluate survivors and new bests).
  Problem problem = {};
  // An evaluations budget on top of `generations` (one that cuts the last generation short).
  std::optional<int64_t> evaluations = std::nullopt;
};

// The phase genes of the robot's genome layout: gene 4i+3 of every 4-gene group.
std::vector<int> PhaseGenes(int dimension) {
  std::vector<int> genes;
  for (int g = 3; g < dimension; g += 4) genes.push_back(g);
  return genes;
}

std::vector<Case> AllCases() {
  std::vector<Case> cases = {
      {"random", {{"name", "random"}, {"samples", 20}}, 96, 6, {1, 3, 5}},
      {"centralized", {{"name", "centralized"}}, 96, 12, {1, 5, 11}},
      {"centralized_crossover_new_only",
       {{"name", "centralized"},
        {"crossover", true},
        {"reevaluate_survivors", false},
        {"mutation_rate", 0.5}},
       96,
       12,
       {1, 6, 11}},
      {"ccea_average", {{"name", "ccea"}}, 96, 6, {1, 3, 5}},
      {"ccea_leniency", {{"name", "ccea"}, {"fitness", "leniency"}}, 96, 6, {1, 3, 5}},
      {"ccea_historical_repeats",
       {{"name", "ccea"}, {"fitness", "historical"}},
       96,
       6,
       {1, 4},
       testing::WithRepeats(2)},
      {"wave_grid", {{"name", "wave_grid"}}, 2, 8, {1, 4, 7}},
      // The hand-set controller: one candidate in one generation, cut before it.
      {"handcoded", {{"name", "handcoded"}}, 2, 1, {0}},
      {"cmaes", {{"name", "cmaes"}}, 96, 8, {1, 4, 7}},
      // At d = 10 the eigendecomposition is refreshed every 3 generations, so cuts fall between updates.
      {"cmaes_d10", {{"name", "cmaes"}}, 10, 20, {1, 7, 14}},
      // Nelder-Mead with a loose tolerance converges within a few dozen evaluations and restarts.
      {"nlopt_restarting",
       {{"name", "nlopt"}, {"nlopt_algorithm", "LN_NELDERMEAD"}, {"xtol_rel", 0.05}, {"samples", 10}},
       3,
       30,
       {4, 15, 27}},
  };
  // Noisy problems with periodic genes: survivors and new bests are re-evaluated, phases wrap; and
  // evaluations budgets that cut the last generation (12 x 10 - 5 for centralized's first 10 + 5 per
  // generation: 10 + 5 x 11 = 65 fits 12 generations, 62 cuts the 12th to 2 of its 5).
  const Problem noisy{true, PhaseGenes(96), {}};
  cases.push_back({"centralized_noisy", {{"name", "centralized"}, {"reeval", 3}}, 96, 8, {1, 4, 7}, noisy});
  cases.push_back({"centralized_truncated", {{"name", "centralized"}}, 96, 12, {1, 6, 11}, {}, 62});
  cases.push_back({"ccea_noisy", {{"name", "ccea"}, {"reeval", 2}}, 96, 6, {1, 3, 5}, noisy});
  cases.push_back(
      {"ccea_truncated_repeats", {{"name", "ccea"}}, 96, 4, {1, 3}, testing::WithRepeats(2), 310});
  // The robust objective: 3 repeats on common random numbers under noise.
  Problem robust = noisy;
  robust.objective = ObjectiveSpec{3, /*common_random_numbers=*/true};
  cases.push_back(
      {"centralized_noisy_crn", {{"name", "centralized"}, {"reeval", 3}}, 96, 6, {1, 3, 5}, robust});
  Problem robust10 = robust;
  robust10.periodic_genes = PhaseGenes(10);
  cases.push_back({"cmaes_crn_truncated", {{"name", "cmaes"}}, 10, 6, {1, 3, 5}, robust10, 170});
  cases.push_back({"cmaes_noisy", {{"name", "cmaes"}, {"reeval", 2}}, 96, 6, {1, 3, 5}, noisy});
  cases.push_back({"cmaes_truncated", {{"name", "cmaes"}}, 10, 8, {1, 4, 7}, {}, 75});
  cases.push_back({"random_noisy_truncated",
                   {{"name", "random"}, {"samples", 20}, {"reeval", 2}},
                   96,
                   6,
                   {1, 3, 5},
                   noisy,
                   110});
  cases.push_back({"wave_grid_truncated", {{"name", "wave_grid"}, {"samples", 10}}, 2, 8, {1, 4, 7}, {}, 75});
  cases.push_back({"handcoded_noisy_repeats",
                   {{"name", "handcoded"}, {"reeval", 3}},
                   2,
                   1,
                   {0},
                   Problem{true, {}, ObjectiveSpec{2}}});
  cases.push_back({"nlopt_noisy",
                   {{"name", "nlopt"}, {"nlopt_algorithm", "LN_SBPLX"}, {"samples", 10}, {"reeval", 2}},
                   8,
                   12,
                   {1, 5, 11},
                   Problem{true, PhaseGenes(8), {}}});
  for (const auto name : kNloptAlgorithmNames) {
    cases.push_back({"nlopt_" + std::string(name),
                     {{"name", "nlopt"}, {"nlopt_algorithm", name}, {"samples", 10}},
                     8,
                     12,
                     {1, 5, 11}});
  }
  return cases;
}

// Test names print the label, not the bytes of the struct.
void PrintTo(const Case& c, std::ostream* os) { *os << c.label; }

class EveryAlgorithmTest : public ::testing::TestWithParam<Case> {};

TEST_P(EveryAlgorithmTest, SaveLoadContinueEqualsAnUninterruptedRun) {
  const Case& c = GetParam();
  constexpr uint64_t kSeed = 2024;
  ThreadPool pool(2);
  const Budget full{c.generations, c.evaluations};

  // The uninterrupted run.
  auto reference = Make(c.config, c.dimension, kSeed, c.problem);
  const auto reference_rows = testing::RunToBudget(*reference, pool, testing::NoisySphere, kSeed, full);
  ASSERT_EQ(static_cast<int64_t>(reference_rows.size()), c.generations);
  if (c.evaluations) {
    EXPECT_LE(reference->evaluations(), *c.evaluations);
  }
  const json reference_state = reference->Save();

  for (int64_t cut : c.cuts) {
    SCOPED_TRACE("cut after generation " + std::to_string(cut));
    // Run to the cut, save through text (as the store does), destroy, load, continue.
    auto first = Make(c.config, c.dimension, kSeed, c.problem);
    std::vector<EvaluationRecord> evaluations;  // replayed by nlopt, as the daemon's table holds them
    auto rows = testing::RunToBudget(*first, pool, testing::NoisySphere, kSeed, Budget{cut, c.evaluations},
                                     &evaluations);
    const std::string checkpoint = first->Save().dump();
    first.reset();
    auto loaded = Load(json::parse(checkpoint), evaluations);
    ASSERT_TRUE(loaded.ok()) << base::ToString(loaded.error().code) << " " << loaded.error().field << " "
                             << loaded.error().message;
    auto second = std::move(loaded).value();
    EXPECT_EQ(second->generation(), cut);
    const auto rest = testing::RunToBudget(*second, pool, testing::NoisySphere, kSeed, full);
    rows.insert(rows.end(), rest.begin(), rest.end());

    // Same history, same best, same final state, bit for bit.
    EXPECT_EQ(rows, reference_rows);
    EXPECT_EQ(second->best().score, reference->best().score);
    EXPECT_TRUE(internal::BitEqual(second->best().genome, reference->best().genome));
    EXPECT_EQ(second->Save(), reference_state);
  }
}

TEST_P(EveryAlgorithmTest, OneAndTwoThreadsGiveBitIdenticalHistories) {
  const Case& c = GetParam();
  constexpr uint64_t kSeed = 77;
  std::vector<std::vector<json>> histories;
  std::vector<json> states;
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    auto optimizer = Make(c.config, c.dimension, kSeed, c.problem);
    histories.push_back(testing::RunToBudget(*optimizer, pool, testing::NoisySphere, kSeed,
                                             Budget{c.generations, c.evaluations}));
    states.push_back(optimizer->Save());
  }
  EXPECT_EQ(histories[0], histories[1]);
  EXPECT_EQ(states[0], states[1]);
}

TEST_P(EveryAlgorithmTest, StateJsonRoundTripsAtEveryStage) {
  const Case& c = GetParam();
  ThreadPool pool(2);
  auto optimizer = Make(c.config, c.dimension, 5, c.problem);
  std::vector<EvaluationRecord> evaluations;
  for (int64_t generation = 0; generation <= 2; ++generation) {
    // Fresh, then after one and two generations.
    if (generation > 0) {
      testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 5, Budget{generation, std::nullopt},
                           &evaluations);
    }
    const json state = optimizer->Save();
    auto loaded = Load(json::parse(state.dump()), evaluations);
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    EXPECT_EQ(loaded.value()->Save(), state);
    EXPECT_EQ(loaded.value()->Ask(), optimizer->Ask());
    // The population view is valid JSON with the documented shape.
    const json view = optimizer->population();
    EXPECT_NO_THROW(view.dump());
    ASSERT_TRUE(view.contains("populations"));
    for (const auto& population : view["populations"]) {
      for (const auto& member : population["members"]) {
        EXPECT_TRUE(member.contains("genome") && member.contains("fitness_m") &&
                    member.contains("history_length"));
      }
    }
  }
}

// Every key of an algorithm's population view is a common one or an extra its registry row declares (the
// OpenAPI Population schema is built from those), of the declared JSON type, and every declared extra
// shows up at some stage of a run.
TEST_P(EveryAlgorithmTest, PopulationViewAddsOnlyWhatItsRowDeclares) {
  const Case& c = GetParam();
  ThreadPool pool(2);
  auto optimizer = Make(c.config, c.dimension, 5, c.problem);
  const json& extras = AlgorithmOf(optimizer->config()).population_extras();
  const std::set<std::string> common = {"algorithm", "generation", "members_total", "populations",
                                        "next_after"};
  std::set<std::string> seen;
  const auto is_type = [](const json& value, const std::string& type) {
    if (type == "number") return value.is_number();
    if (type == "integer") return value.is_number_integer();
    if (type == "string") return value.is_string();
    if (type == "array") return value.is_array();
    return false;
  };
  for (int64_t generation = 0; generation <= 3; ++generation) {
    if (generation > 0)
      testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 5, Budget{generation, std::nullopt});
    for (const json& view : {optimizer->population(), (optimizer->Ask(), optimizer->population())}) {
      for (const auto& [key, value] : view.items()) {
        if (common.contains(key)) continue;
        ASSERT_TRUE(extras.contains(key)) << c.label << " adds the undeclared key " << key;
        EXPECT_TRUE(is_type(value, extras[key].at("type").get<std::string>()))
            << c.label << " " << key << ": " << value;
        seen.insert(key);
      }
    }
  }
  for (const auto& [key, schema] : extras.items())
    EXPECT_TRUE(seen.contains(key)) << c.label << " never shows " << key;
}

// A corrupt saved state of every algorithm is an invalid_state Error naming the value, never an
// exception: the envelope's counters and bests made impossible, and each key of the algorithm's own state
// erased, given a value of the wrong type, or (for an array) given a wrong first element.
TEST_P(EveryAlgorithmTest, ACorruptStateIsAnInvalidStateErrorNotAnException) {
  const Case& c = GetParam();
  ThreadPool pool(1);
  auto optimizer = Make(c.config, c.dimension, 5, c.problem);
  std::vector<EvaluationRecord> evaluations;
  testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 5, Budget{1, std::nullopt}, &evaluations);
  const json good = optimizer->Save();
  ASSERT_TRUE(Load(good, evaluations).ok());

  // Each corrupt state with the start of the field its Error must name.
  std::vector<std::pair<json, std::string>> corruptions;
  json j = good;
  j["generation"] = -1;
  corruptions.push_back({j, "generation"});
  j = good;
  j["evaluations"] = -1;
  corruptions.push_back({j, "evaluations"});
  j = good;
  j["best"]["score"] = "high";
  corruptions.push_back({j, "best"});
  j = good;
  j["reported_best"]["genome"] = {2.0};
  corruptions.push_back({j, "reported_best.genome"});
  for (const auto& [key, value] : good["state"].items()) {
    j = good;
    j["state"].erase(key);
    corruptions.push_back({j, "state"});
    j = good;
    j["state"][key] = "corrupt";
    corruptions.push_back({j, "state"});
    if (value.is_array() && !value.empty()) {
      j = good;
      j["state"][key][0] = "corrupt";
      corruptions.push_back({j, "state"});
    }
  }
  for (const auto& [corrupt, field] : corruptions) {
    std::optional<Result<std::unique_ptr<Optimizer>>> loaded;
    EXPECT_NO_THROW(loaded.emplace(Load(corrupt, evaluations))) << corrupt.dump();
    ASSERT_TRUE(loaded.has_value());
    ASSERT_FALSE(loaded->ok()) << corrupt.dump();
    EXPECT_EQ(loaded->error().code, ErrorCode::kInvalidState) << loaded->error().field;
    EXPECT_EQ(loaded->error().field.substr(0, field.size()), field)
        << loaded->error().field << ": " << loaded->error().message;
  }
}

TEST_P(EveryAlgorithmTest, PopulationPagesTogetherAreTheWholeView) {
  // Pages of every size, laid end to end, give each population's members exactly once and in order,
  // with the same total; the extras of the view do not depend on the page.
  const Case& c = GetParam();
  ThreadPool pool(2);
  auto optimizer = Make(c.config, c.dimension, 5, c.problem);
  std::vector<EvaluationRecord> evaluations;
  testing::RunToBudget(*optimizer, pool, testing::NoisySphere, 5, Budget{2, std::nullopt}, &evaluations);
  const json whole = optimizer->population();
  const int64_t total = whole.at("members_total").get<int64_t>();
  int64_t counted = 0;
  for (const auto& population : whole["populations"])
    counted += static_cast<int64_t>(population["members"].size());
  ASSERT_EQ(total, counted);
  for (const int64_t limit : {int64_t{1}, int64_t{3}, int64_t{7}, total + 1}) {
    json joined = whole;
    for (auto& population : joined["populations"]) population["members"] = json::array();
    for (int64_t after = 0; after < total; after += limit) {
      const json page = optimizer->population({after, limit});
      EXPECT_EQ(page.at("members_total"), total);
      ASSERT_EQ(page["populations"].size(), whole["populations"].size());
      int64_t on_page = 0;
      for (size_t p = 0; p < page["populations"].size(); ++p) {
        for (const auto& member : page["populations"][p]["members"]) {
          joined["populations"][p]["members"].push_back(member);
          ++on_page;
        }
      }
      EXPECT_EQ(on_page, std::min(limit, total - after)) << "after " << after << ", limit " << limit;
    }
    EXPECT_EQ(joined, whole) << "limit " << limit;
  }
  EXPECT_EQ(optimizer->population({total, 10})["populations"].size(), whole["populations"].size());
}

TEST_P(EveryAlgorithmTest, AskIsRepeatableAndInsideTheBox) {
  const Case& c = GetParam();
  auto optimizer = Make(c.config, c.dimension, 9, c.problem);
  const auto batch = optimizer->Ask();
  ASSERT_FALSE(batch.empty());
  EXPECT_EQ(optimizer->Ask(), batch);
  for (const auto& genome : batch) {
    ASSERT_EQ(genome.size(), static_cast<size_t>(c.dimension));
    for (double gene : genome) {
      EXPECT_GE(gene, 0.0);
      EXPECT_LE(gene, 1.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, EveryAlgorithmTest, ::testing::ValuesIn(AllCases()),
                         [](const ::testing::TestParamInfo<Case>& info) { return info.param.label; });

TEST(LoadTest, RejectsMalformedStatesWithAnError) {
  ThreadPool pool(1);
  auto optimizer = Make({{"name", "centralized"}}, 96, 1);
  testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 1, Budget{2, std::nullopt});
  const json good = optimizer->Save();

  auto cmaes = Make({{"name", "cmaes"}}, 4, 1);
  testing::RunToBudget(*cmaes, pool, testing::ShiftedSphere, 1, Budget{2, std::nullopt});
  const json good_cmaes = cmaes->Save();

  // Each corruption is reported as an Error naming the most precise field, never a crash.
  std::vector<std::pair<std::string, json>> corruptions;
  json j = good;
  j["schema_version"] = 99;
  corruptions.push_back({"schema_version", j});
  j = good;
  j.erase("state");
  corruptions.push_back({"state", j});
  j = good;
  j["state"]["members"].erase(0);
  corruptions.push_back({"state.members", j});
  j = good;
  j["state"]["members"][0][0] = 1.5;
  corruptions.push_back({"state.members[0][0]", j});
  j = good;
  j["state"]["scored"][3] = -2;
  corruptions.push_back({"state.scored[3]", j});
  j = good;
  j["state"]["rng"] = "zero";
  corruptions.push_back({"state.rng", j});
  j = good;
  j["algorithm"]["survivors"] = 50;
  corruptions.push_back({"algorithm.survivors", j});
  j = good;
  j["dimension"] = 95;
  corruptions.push_back({"best.genome", j});
  j = good;
  j["problem"]["periodic_genes"] = {1.5};
  corruptions.push_back({"problem.periodic_genes[0]", j});
  j = good;
  j["candidates"] = 1000;
  corruptions.push_back({"evaluations", j});  // no longer candidates x repeats
  j = good_cmaes;
  j["candidates"] = 1000;
  j["evaluations"] = 1000;
  corruptions.push_back({"candidates", j});  // more than 2 generations of lambda ask
  j = good_cmaes;
  j["state"]["C"][4] = "x";
  corruptions.push_back({"state.C[4]", j});
  j = good_cmaes;
  j["state"]["candidates"][2][1] = nullptr;
  corruptions.push_back({"state.candidates[2][1]", j});
  j = good_cmaes;
  j["state"]["sigma"] = -1.0;
  corruptions.push_back({"state.sigma", j});
  corruptions.push_back({"", json(42)});
  for (const auto& [field, corrupt] : corruptions) {
    auto loaded = Load(corrupt);
    ASSERT_FALSE(loaded.ok()) << field;
    // The algorithm block is refused as a configuration is (invalid_field); the rest as a state.
    const ErrorCode code =
        field.starts_with("algorithm.") ? ErrorCode::kInvalidField : ErrorCode::kInvalidState;
    EXPECT_EQ(loaded.error().code, code) << field;
    EXPECT_EQ(loaded.error().field, field) << loaded.error().message;
  }
}

// A state saved before `repeats` moved from the algorithm block to the objective holds it in "algorithm":
// it loads with that objective (and its counters, candidates x repeats, agree), and continues as the
// state saved today does.
TEST(LoadTest, AStateWithRepeatsInItsAlgorithmBlockLoadsWithThatObjective) {
  ThreadPool pool(1);
  auto today = testing::Make({{"name", "random"}, {"samples", 3}}, 4, 5, testing::WithRepeats(2));
  testing::RunToBudget(*today, pool, testing::NoisySphere, 5, Budget{2, std::nullopt});
  const json saved = today->Save();
  ASSERT_EQ(saved["problem"]["objective"]["repeats"], 2);
  ASSERT_FALSE(saved["algorithm"].contains("repeats"));
  json old = saved;
  old["algorithm"]["repeats"] = 2;
  old["problem"].erase("objective");
  auto loaded = Load(old);
  ASSERT_TRUE(loaded.ok()) << loaded.error().field << ": " << loaded.error().message;
  EXPECT_EQ((*loaded)->repeats(), 2);
  EXPECT_EQ((*loaded)->Save(), saved);
  // An objective given in the problem wins over a stale algorithm key; the key is gone either way.
  json both = saved;
  both["algorithm"]["repeats"] = 7;
  EXPECT_EQ(Load(both).value()->Save(), saved);
}

TEST(LoadTest, AStatesTaskRoundTripsAndAStateWithoutOneMeasuredTheDistance) {
  ThreadPool pool(1);
  Problem problem = testing::WithRepeats(1);
  problem.objective.task.kind = base::TaskKind::kTarget;
  problem.objective.task.goal_headings = 3;
  problem.objective.task.target_distance_m = 12.5;
  auto run = testing::Make({{"name", "random"}, {"samples", 3}}, 4, 5, problem);
  testing::RunToBudget(*run, pool, testing::NoisySphere, 5, Budget{1, std::nullopt});
  const json saved = run->Save();
  EXPECT_EQ(saved["problem"]["objective"]["task"]["kind"], "target");
  auto loaded = Load(saved);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ((*loaded)->problem().objective.task, problem.objective.task);
  EXPECT_EQ((*loaded)->Save(), saved);
  // A state saved before tasks existed: its objective measured the distance.
  json old = saved;
  old["problem"]["objective"].erase("task");
  EXPECT_EQ(Load(old).value()->problem().objective.task, base::Task{});
  // A bad task is an error naming it, never an exception.
  json bad = saved;
  bad["problem"]["objective"]["task"]["kind"] = "up";
  auto refused = Load(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().field, "problem.objective.task.kind");
}

// "Substantial" improvement on the shifted sphere in [0,1]^96, with 5000 evaluations: the best error
// sum (x_i - c_i)^2 must be at most a quarter of E0 = E[error of a uniform random genome] (about 10.0,
// closed form in test_objectives.h). Random search with the same budget only reaches about 0.65 E0
// (trial: 6.6; the error's sd at a random genome is ~1.1, and the best of 5000 lies ~4 sd below E0), so
// passing needs real optimisation; the weakest here (centralized) reaches ~1.3 = 0.13 E0. (random and
// wave_grid have their own criteria in their tests; handcoded does not search.)
TEST(ImprovementTest, EveryAlgorithmImprovesSubstantiallyOnTheShiftedSphere) {
  constexpr int64_t kEvaluations = 5000;
  const double e0 = testing::SphereUniformMeanError(96);
  ThreadPool pool(2);
  const std::vector<json> configs = {{{"name", "centralized"}},
                                     {{"name", "ccea"}},
                                     {{"name", "ccea"}, {"fitness", "leniency"}},
                                     {{"name", "ccea"}, {"fitness", "historical"}},
                                     {{"name", "cmaes"}},
                                     {{"name", "nlopt"}, {"nlopt_algorithm", "LN_SBPLX"}}};
  for (const auto& config : configs) {
    auto optimizer = Make(config, 96, 3);
    const auto rows =
        testing::RunToBudget(*optimizer, pool, testing::ShiftedSphere, 3, Budget{std::nullopt, kEvaluations});
    EXPECT_LE(-optimizer->best().score, e0 / 4.0) << config.dump();
    EXPECT_GT(optimizer->best().score, rows.front()["best_m"].get<double>()) << config.dump();
  }
}

// The same on the separable Rastrigin, 10000 evaluations. At a uniform random genome the error has mean
// R0 ~ 2011 and sd S ~ 134 (quadrature, test_objectives.h); the best of N random genomes lies about
// sqrt(2 ln N) S ~ 4.3 S below R0 (normal extreme value), so requiring R0 - 5 S (~1340) asks for more than
// random search with the same budget can do (trial: ~1430). The weakest algorithm here, centralized,
// reaches ~1170-1240 on trial seeds.
TEST(ImprovementTest, EveryAlgorithmImprovesSubstantiallyOnTheSeparableRastrigin) {
  constexpr int64_t kEvaluations = 10000;
  const auto [r0, variance] = testing::RastriginUniformMoments(96);
  const double threshold = r0 - 5.0 * std::sqrt(variance);
  ThreadPool pool(2);
  const std::vector<json> configs = {{{"name", "centralized"}},
                                     {{"name", "ccea"}},
                                     {{"name", "ccea"}, {"fitness", "leniency"}},
                                     {{"name", "ccea"}, {"fitness", "historical"}},
                                     {{"name", "cmaes"}},
                                     {{"name", "nlopt"}, {"nlopt_algorithm", "LN_SBPLX"}}};
  for (const auto& config : configs) {
    auto optimizer = Make(config, 96, 4);
    const auto rows = testing::RunToBudget(*optimizer, pool, testing::SeparableRastrigin, 4,
                                           Budget{std::nullopt, kEvaluations});
    EXPECT_LE(-optimizer->best().score, threshold) << config.dump();
    EXPECT_GT(optimizer->best().score, rows.front()["best_m"].get<double>()) << config.dump();
  }
}

// Coevolution exploits separability: at equal evaluations (5000) CCEA must beat the centralized EA on
// the separable Rastrigin for each of three seeds (on trial seeds ~850 vs ~1250: a wide margin).
TEST(ImprovementTest, CceaBeatsCentralizedOnTheSeparableRastrigin) {
  constexpr int64_t kEvaluations = 5000;
  ThreadPool pool(2);
  for (uint64_t seed : {11u, 12u, 13u}) {
    auto ccea = Make({{"name", "ccea"}}, 96, seed);
    auto centralized = Make({{"name", "centralized"}}, 96, seed);
    testing::RunToBudget(*ccea, pool, testing::SeparableRastrigin, seed, Budget{std::nullopt, kEvaluations});
    testing::RunToBudget(*centralized, pool, testing::SeparableRastrigin, seed,
                         Budget{std::nullopt, kEvaluations});
    EXPECT_EQ(ccea->evaluations(), centralized->evaluations());
    EXPECT_GT(ccea->best().score, centralized->best().score) << "seed " << seed;
  }
}

}  // namespace
}  // namespace optim
