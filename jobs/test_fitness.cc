#include "jobs/test_fitness.h"

#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "optim/rng.h"
#include "optim/stats.h"

namespace jobs {

namespace {

// A figure of the block: null when it is not finite (the spread of one seed).
nlohmann::json Finite(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json();
}

// The "task" of the plan's test block: null for distance (a block without one, as before tasks existed).
nlohmann::json TaskOfTest(const PolicyTestPlan& plan) {
  if (plan.episodes.task == base::Task{}) return nullptr;
  return base::TaskFields().Write(plan.episodes.task);
}

}  // namespace

Result<PolicyTestPlan> PlanPolicyTest(const store::PolicyRecord& policy, uint64_t base_seed,
                                      const TestSpec& test) {
  if (test.seeds < 1) {
    return InvalidField("seeds", "must be at least 1 (the job's test block disables the test: give seeds)");
  }
  PolicyTestPlan plan;
  plan.test = test;
  plan.tested = policy.policy.is_object() ? policy.policy : nlohmann::json::object();
  plan.tested.erase("test");

  // The episodes as an evaluation request would give them: the policy's condition with the test's
  // start jitter, on the test seeds.
  nlohmann::json condition = policy.condition.is_object() ? policy.condition : nlohmann::json::object();
  condition["start_jitter_m"] = test.start_jitter_m;
  nlohmann::json seeds = nlohmann::json::array();
  for (int i = 0; i < test.seeds; ++i) seeds.push_back(optim::TestSeed(base_seed, static_cast<uint64_t>(i)));
  nlohmann::json stored = plan.tested;
  stored["robot"] = policy.robot;
  stored["condition"] = policy.condition;
  stored["episode"] = policy.episode;
  BASE_TRY(episodes, ParseEvaluationRequest(std::to_string(policy.id), stored,
                                            {{"condition", condition}, {"seeds", seeds}}));
  plan.episodes = std::move(episodes).value();
  return plan;
}

std::optional<nlohmann::json> StoredTest(const store::PolicyRecord& policy, const PolicyTestPlan& plan) {
  if (!policy.policy.is_object() || !policy.policy.contains("test")) return std::nullopt;
  const nlohmann::json& test = policy.policy.at("test");
  if (!test.is_object()) return std::nullopt;
  const nlohmann::json perturbation = {{"start_jitter_m", plan.test.start_jitter_m}};
  if (test.value("episode_seeds", nlohmann::json()) != nlohmann::json(plan.episodes.seeds) ||
      test.value("perturbation", nlohmann::json()) != perturbation ||
      test.value("task", nlohmann::json()) != TaskOfTest(plan)) {
    return std::nullopt;
  }
  return test;
}

Result<nlohmann::json> RunPolicyTest(const PolicyTestPlan& plan, EpisodePool& pool, sim::SettledCache* cache,
                                     std::stop_token stop, ObserveEvaluationFn observe) {
  std::vector<int64_t> indices(plan.episodes.EpisodeCount());
  std::iota(indices.begin(), indices.end(), int64_t{0});
  BASE_TRY(results, EvaluateSeeds(plan.episodes, indices, pool, cache, std::move(stop), std::move(observe)));

  // The fitnesses (the task's: the distances for distance) and distances in seed order, and their summary
  // (summed in that order: the same figures every time).
  std::vector<double> fitnesses, distances, froude, rpm;
  for (const nlohmann::json& evaluation : *results) {
    distances.push_back(evaluation.at("distance_m").get<double>());
    fitnesses.push_back(evaluation.value("fitness_m", distances.back()));
    froude.push_back(evaluation.value("froude_number", 0.0));
    rpm.push_back(evaluation.value("rotation_rate_rpm", 0.0));
  }
  const optim::SampleSummary summary = optim::Summarize(fitnesses);
  nlohmann::json test = {{"mean_m", Finite(summary.mean)},
                         {"sd_m", Finite(summary.sd)},
                         {"ci95_m", {Finite(summary.ci95_low), Finite(summary.ci95_high)}},
                         {"froude_number_mean", Finite(optim::Summarize(froude).mean)},
                         {"rotation_rate_rpm_mean", Finite(optim::Summarize(rpm).mean)},
                         {"seeds", plan.test.seeds},
                         {"perturbation", {{"start_jitter_m", plan.test.start_jitter_m}}},
                         {"episode_seeds", plan.episodes.seeds},
                         {"distances_m", distances}};
  // A task other than distance: what the figures measure, and each episode's fitness.
  if (const nlohmann::json task = TaskOfTest(plan); !task.is_null()) {
    test["task"] = task;
    test["fitnesses_m"] = fitnesses;
  }
  return test;
}

store::PolicyTestUpdate TestUpdate(const PolicyTestPlan& plan, nlohmann::json test) {
  return {std::move(test), plan.tested, static_cast<int64_t>(plan.episodes.EpisodeCount())};
}

std::optional<double> TestFigure(const nlohmann::json& policy_body, const char* key) {
  if (!policy_body.is_object() || !policy_body.contains("test")) return std::nullopt;
  const nlohmann::json& test = policy_body.at("test");
  if (!test.is_object() || !test.contains(key) || !test.at(key).is_number()) return std::nullopt;
  return test.at(key).get<double>();
}

nlohmann::json PolicyTestSchema() {
  const auto number = [](const char* description) {
    return nlohmann::json{{"type", "number"}, {"description", description}};
  };
  const auto nullable = [](const char* description) {
    return nlohmann::json{{"type", {"number", "null"}}, {"description", description}};
  };
  return {
      {"type", "object"},
      {"description",
       "The held-out test of a policy: its fitnesses under its task (the distances for distance) on `seeds` "
       "fresh seeds that training never used, "
       "under its condition with the start jitter set to perturbation.start_jitter_m."},
      {"properties",
       {{"mean_m",
         number("mean fitness over the test seeds (under the policy's task; the distance by default) [m]")},
        {"sd_m", nullable("their sample standard deviation [m] (null for one seed)")},
        {"ci95_m",
         {{"type", "array"},
          {"items", {{"type", {"number", "null"}}}},
          {"minItems", 2},
          {"maxItems", 2},
          {"description", "the two-sided 95 % confidence interval of the mean (Student t) [m]"}}},
        {"froude_number_mean",
         nullable("mean Froude number v^2 / (g R) of the episodes' mean speeds (1: the rolling bound, "
                  "docs/model.md); absent in tests stored before it was measured")},
        {"rotation_rate_rpm_mean",
         nullable("mean rotation rate of the episodes [rpm]; absent in tests stored before it was measured")},
        {"seeds",
         {{"type", "integer"}, {"minimum", 1}, {"maximum", kMaxTestSeeds}, {"description", "test episodes"}}},
        {"perturbation",
         {{"type", "object"},
          {"properties", {{"start_jitter_m", number("the test condition's start jitter [m]")}}},
          {"required", {"start_jitter_m"}},
          {"description", "how the test condition differs from the policy's"}}},
        {"episode_seeds",
         {{"type", "array"},
          {"items", {{"type", "integer"}, {"minimum", 0}}},
          {"description", "the episodes' seeds, in order (optim::TestSeed(job seed, i))"}}},
        {"distances_m",
         {{"type", "array"},
          {"items", {{"type", "number"}}},
          {"description", "the episodes' distances [m], in seed order"}}},
        {"task", base::TaskFields().Schema()},
        {"fitnesses_m",
         {{"type", "array"},
          {"items", {{"type", "number"}}},
          {"description",
           "the episodes' fitnesses under the task [m], in seed order (absent for distance)"}}}}},
      {"required", {"mean_m", "sd_m", "ci95_m", "seeds", "perturbation", "episode_seeds", "distances_m"}}};
}

}  // namespace jobs
