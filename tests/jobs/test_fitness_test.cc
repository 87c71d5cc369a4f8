// Tests of jobs/test_fitness.cc: the held-out test of a policy on the real simulator, with tiny episodes.
#include "jobs/test_fitness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stop_token>
#include <vector>

#include "base/task.h"
#include "optim/rng.h"
#include "sim/condition.h"
#include "sim/evaluate.h"

namespace jobs {
namespace {

// A stored policy: the 96-gene genome of 0.4s, found under 0.01 noise, with a 0.2 s settle and 0.5 s of
// control.
store::PolicyRecord Policy() {
  store::PolicyRecord policy;
  policy.id = 4;
  policy.policy = {{"genome", std::vector<double>(96, 0.4)}};
  sim::Condition condition;
  condition.noise = 0.01;
  policy.condition = sim::ToJson(condition);
  policy.episode = {{"settle_s", 0.2}, {"duration_s", 0.5}};
  return policy;
}

TEST(TestFitnessTest, ThePlanRunsTheTestSeedsUnderTheConditionWithTheTestJitter) {
  auto plan = PlanPolicyTest(Policy(), 7, {3, 0.25});
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  ASSERT_EQ(plan->episodes.seeds.size(), 3u);
  for (uint64_t i = 0; i < 3; ++i) EXPECT_EQ(plan->episodes.seeds[i], optim::TestSeed(7, i));
  EXPECT_EQ(plan->episodes.condition.start_jitter_m, 0.25);
  EXPECT_EQ(plan->episodes.condition.noise, 0.01);  // the rest of the policy's condition
  EXPECT_EQ(plan->episodes.episode.duration_s, 0.5);
  EXPECT_FALSE(plan->tested.contains("test"));
  // Seeds 0 (a job's disabled test) are refused by name.
  auto none = PlanPolicyTest(Policy(), 7, {0, 0.25});
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().errors.at(0).field, "seeds");
}

// The same plan gives the same block bit for bit: again, and on another number of threads; its figures
// are those of its distances (mean, sample sd, Student-t CI); and a stored block is found only by the
// plan that computed it.
TEST(TestFitnessTest, RecomputingGivesTheSameNumbersAndTheStoredTestIsFoundOnlyByItsPlan) {
  const store::PolicyRecord policy = Policy();
  auto plan = PlanPolicyTest(policy, 7, {4, 0.05});
  ASSERT_TRUE(plan.ok());
  EpisodePool one(1), two(2);
  auto first = RunPolicyTest(*plan, one, nullptr, {}, nullptr);
  ASSERT_TRUE(first.ok()) << first.error().message;
  auto again = RunPolicyTest(*plan, one, nullptr, {}, nullptr);
  auto threads = RunPolicyTest(*plan, two, nullptr, {}, nullptr);
  ASSERT_TRUE(again.ok() && threads.ok());
  EXPECT_EQ(first->dump(), again->dump());
  EXPECT_EQ(first->dump(), threads->dump());

  const std::vector<double> distances = first->at("distances_m").get<std::vector<double>>();
  ASSERT_EQ(distances.size(), 4u);
  double sum = 0.0;
  for (double d : distances) sum += d;
  EXPECT_EQ(first->at("mean_m").get<double>(), sum / 4);
  // t(0.975, 3) = 3.182446305284263 (scipy.stats.t.ppf(0.975, 3)); tolerance: a few ulps of the sum.
  const double half = first->at("ci95_m")[1].get<double>() - first->at("mean_m").get<double>();
  EXPECT_NEAR(half, 3.182446305284263 * first->at("sd_m").get<double>() / 2.0, 1e-12);
  EXPECT_EQ(first->at("seeds"), 4);
  EXPECT_EQ(first->at("perturbation"), (nlohmann::json{{"start_jitter_m", 0.05}}));
  // Under 0.05 m of start jitter the episodes differ (the test is not one draw repeated).
  EXPECT_GT(std::set<double>(distances.begin(), distances.end()).size(), 1u);

  store::PolicyRecord stored = policy;
  EXPECT_FALSE(StoredTest(stored, *plan));
  EXPECT_FALSE(TestMean(stored.policy));
  stored.policy["test"] = *first;
  EXPECT_EQ(TestMean(stored.policy), first->at("mean_m").get<double>());
  EXPECT_EQ(StoredTest(stored, *plan), *first);
  EXPECT_FALSE(StoredTest(stored, *PlanPolicyTest(policy, 8, {4, 0.05})));  // other seeds
  EXPECT_FALSE(StoredTest(stored, *PlanPolicyTest(policy, 7, {3, 0.05})));
  EXPECT_FALSE(StoredTest(stored, *PlanPolicyTest(policy, 7, {4, 0.1})));  // another perturbation
  // The tested body is the policy's without its test.
  EXPECT_EQ(PlanPolicyTest(stored, 7, {4, 0.05})->tested, policy.policy);
}

// A policy trained for a task is tested on it: the figures are of its fitnesses (each the heading
// displacement of the episode whose distance is beside it), the block names the task, and a stored test
// of another task is not its test.
TEST(TestFitnessTest, ATaskPolicyIsTestedOnItsTask) {
  store::PolicyRecord policy = Policy();
  base::Task task;
  task.kind = base::TaskKind::kHeading;
  task.goal_headings = 3;
  policy.policy["task"] = base::TaskFields().Write(task);
  auto plan = PlanPolicyTest(policy, 7, {3, 0.05});
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  EXPECT_EQ(plan->episodes.task, task);
  EpisodePool pool(1);
  auto test = RunPolicyTest(*plan, pool, nullptr, {}, nullptr);
  ASSERT_TRUE(test.ok()) << test.error().message;
  EXPECT_EQ(test->at("task"), base::TaskFields().Write(task));
  const auto fitnesses = test->at("fitnesses_m").get<std::vector<double>>();
  const auto distances = test->at("distances_m").get<std::vector<double>>();
  ASSERT_EQ(fitnesses.size(), 3u);
  double sum = 0.0;
  for (size_t i = 0; i < 3; ++i) {
    sum += fitnesses[i];
    EXPECT_LE(std::abs(fitnesses[i]), distances[i] + 1e-9) << i;  // a displacement along h, |.| <= distance
  }
  EXPECT_EQ(test->at("mean_m").get<double>(), sum / 3);
  // The distance task's plan of the same policy body without its task: the distances, no fitnesses.
  auto distance_plan = PlanPolicyTest(Policy(), 7, {3, 0.05});
  auto distance_test = RunPolicyTest(*distance_plan, pool, nullptr, {}, nullptr);
  ASSERT_TRUE(distance_test.ok());
  EXPECT_FALSE(distance_test->contains("task"));
  EXPECT_FALSE(distance_test->contains("fitnesses_m"));
  EXPECT_EQ(distance_test->at("distances_m").get<std::vector<double>>(), distances);
  store::PolicyRecord stored = policy;
  stored.policy["test"] = *distance_test;
  EXPECT_FALSE(StoredTest(stored, *plan));
  stored.policy["test"] = *test;
  EXPECT_EQ(StoredTest(stored, *plan), *test);
}

TEST(TestFitnessTest, AStoppedTestReportsStopped) {
  auto plan = PlanPolicyTest(Policy(), 7, {2, 0.05});
  ASSERT_TRUE(plan.ok());
  EpisodePool pool(1);
  std::stop_source stop;
  stop.request_stop();
  auto test = RunPolicyTest(*plan, pool, nullptr, stop.get_token(), nullptr);
  ASSERT_FALSE(test.ok());
  EXPECT_EQ(test.error().code, ErrorCode::kCancelled);
}

}  // namespace
}  // namespace jobs
