// The cost of a job before it runs (jobs/estimate.cc): the closed-form episode count equals a whole run
// of the job's optimiser through the run's own generation loop, for every registered algorithm.
#include "jobs/estimate.h"

#include <gtest/gtest.h>

#include <string>

#include "jobs/job.h"
#include "optim/driver.h"
#include "optim/evaluator.h"
#include "optim/registry.h"

namespace jobs {
namespace {

// What a whole run of `spec`'s optimiser asks: optim::RunGenerations to the end of its budget, scored by
// a hash of each episode's seed (no physics; the scores only steer the optimiser).
struct Asked {
  int64_t generations = 0;
  int64_t candidates = 0;
  int64_t evaluations = 0;
  int64_t reevaluations = 0;
};
Asked RunWhole(const JobSpec& spec) {
  auto optimizer = optim::MakeOptimizer(spec.algorithm, GenomeSize(spec.algorithm, spec.policy.kind),
                                        spec.seed, SimProblem(spec));
  EXPECT_TRUE(optimizer.ok());
  optim::ThreadPool pool(1);
  const optim::Objective scored = [](std::span<const double>, uint64_t seed) -> std::optional<double> {
    return static_cast<double>(seed % 1000003) / 1000003.0;
  };
  auto run = optim::RunGenerations(**optimizer, pool, scored, spec.seed, spec.budget, {});
  EXPECT_TRUE(run.ok());
  return {run.ok() ? run->generations_run : -1, (*optimizer)->candidates(), (*optimizer)->evaluations(),
          (*optimizer)->reevaluations()};
}

// A valid spec.
JobSpec Spec(const nlohmann::json& json) {
  auto spec = ParseJobSpec(json);
  EXPECT_TRUE(spec.ok()) << json.dump();
  return *spec;
}

TEST(EstimateTest, EpisodesEqualAWholeRunOfEveryAlgorithm) {
  const nlohmann::json budgets[] = {
      {{"generations", 5}}, {{"evaluations", 123}}, {{"generations", 4}, {"evaluations", 77}}};
  int specs = 0;
  for (const std::string& name : optim::AlgorithmNames()) {
    for (const nlohmann::json& budget : budgets) {
      for (const double jitter_m : {0.0, 0.01}) {
        for (const int repeats : {1, 2}) {
          const nlohmann::json json = {{"algorithm", {{"name", name}}},
                                       {"budget", budget},
                                       {"objective", {{"repeats", repeats}}},
                                       {"condition", {{"start_jitter_m", jitter_m}}},
                                       {"test", {{"seeds", 3}}},
                                       {"seed", 7}};
          auto parsed = ParseJobSpec(json);
          if (!parsed.ok()) continue;
          ++specs;
          const JobSpec& spec = *parsed;
          auto counted = CountJobEpisodes(spec);
          ASSERT_TRUE(counted.ok()) << json.dump();
          const Asked whole = RunWhole(spec);
          SCOPED_TRACE(json.dump());
          EXPECT_EQ(counted->generations, whole.generations);
          EXPECT_EQ(counted->candidates, whole.candidates);
          EXPECT_EQ(counted->training, whole.evaluations);
          EXPECT_GE(whole.reevaluations, counted->reevaluations_min);
          EXPECT_LE(whole.reevaluations, counted->reevaluations_max);
          EXPECT_EQ(counted->test, 3);
        }
      }
    }
  }
  // Every algorithm with at least its default budget, the non-exhaustive ones with all four.
  EXPECT_GE(specs, static_cast<int>(optim::AlgorithmNames().size()) * 4);
}

TEST(EstimateTest, CentralizedFollowsItsClosedForm) {
  // Population P = 10, survivors k = 5 (the defaults), G = 100: without noise generation 1 evaluates P
  // members and every later one the k copies; under noise every member every generation, and a new best
  // is re-evaluated (reeval 10 episodes) at least once and at most once a generation.
  const JobSpec deterministic = Spec({{"algorithm", {{"name", "centralized"}}}});
  auto counted = CountJobEpisodes(deterministic);
  ASSERT_TRUE(counted.ok());
  EXPECT_EQ(counted->generations, 100);
  EXPECT_EQ(counted->training, 10 + 99 * 5);
  EXPECT_EQ(counted->reevaluations_max, 0);
  EXPECT_EQ(counted->test, 10);
  EXPECT_TRUE(counted->training_settles_shared);
  EXPECT_EQ(counted->settles, 1 + 10);  // the shared settle, and one per test seed (test jitter 0.05 m)

  const JobSpec noisy = Spec({{"algorithm", {{"name", "centralized"}}},
                              {"objective", {{"repeats", 3}, {"common_random_numbers", true}}},
                              {"condition", {{"start_jitter_m", 0.02}}}});
  counted = CountJobEpisodes(noisy);
  ASSERT_TRUE(counted.ok());
  EXPECT_EQ(counted->training, 10 * 100 * 3);
  EXPECT_EQ(counted->reevaluations_min, 10);
  EXPECT_EQ(counted->reevaluations_max, 100 * 10);
  EXPECT_FALSE(counted->training_settles_shared);
  // Common random numbers: a generation's candidates share its 3 seeds; re-evaluation and test seeds are
  // their own.
  EXPECT_EQ(counted->settles, 100 * 3 + 100 * 10 + 10);
}

TEST(EstimateTest, TimesFollowTheStepCost) {
  // 1 us a step: the default spec's simulated steps are its 515 episodes' 60,000 control steps and 11
  // settles of 5,000 steps; on 2 slots the population of 10 takes 5 waves, each later generation's 5 copies
  // 3 and the 10 test seeds 5 (each with its own settle), the shared settle once.
  const JobSpec spec = Spec({{"algorithm", {{"name", "centralized"}}}});
  auto counted = CountJobEpisodes(spec);
  ASSERT_TRUE(counted.ok());
  const JobEstimate e = EstimateJob(spec, *counted, StepCost{1e-6, 3000}, 2, 1);
  constexpr double kSumTol_s = 1e-9;  // sums of a few hundred terms of about 0.06 s
  EXPECT_EQ(e.episodes, 515);
  EXPECT_EQ(e.physics_steps, 515.0 * 65000);
  EXPECT_EQ(e.simulated_steps, 515.0 * 60000 + 11 * 5000);
  EXPECT_NEAR(e.core_seconds, e.simulated_steps * 1e-6, kSumTol_s);
  EXPECT_NEAR(e.wall_seconds, (5 + 99 * 3) * 0.060 + 5 * 0.065 + 0.005, kSumTol_s);
  EXPECT_EQ(e.limit_steps, 100.0 * 10 * 65000);  // the step limit's bound: generations x population
}

}  // namespace
}  // namespace jobs
