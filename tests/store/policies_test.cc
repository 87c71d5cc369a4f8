// Tests of store/policies.cc: imports, best policies and the policy list.
#include <gtest/gtest.h>

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;

NewPolicy Imported(std::optional<double> fitness_m) {
  NewPolicy policy;
  policy.policy = {{"genome", std::vector<double>(96, 0.5)}};
  policy.fitness_m = fitness_m;
  policy.condition = "nominal";
  return policy;
}

class StorePoliciesTest : public testing::FreshStoreTest {};

TEST_F(StorePoliciesTest, ImportThenGet) {
  PolicyRecord imported = store_->ImportPolicy(Imported(3.5)).value();
  EXPECT_FALSE(imported.job_id);
  EXPECT_FALSE(imported.generation);
  EXPECT_EQ(imported.fitness_m, 3.5);
  PolicyRecord fetched = store_->GetPolicy(imported.id).value();
  EXPECT_EQ(fetched.policy, imported.policy);
  EXPECT_EQ(fetched.condition, "nominal");
  EXPECT_TRUE(fetched.robot.is_null());
  EXPECT_EQ(store_->GetPolicy(imported.id + 100).error().code, base::ErrorCode::kNotFound);

  NewPolicy bad = Imported(1.0);
  bad.policy = nlohmann::json::array();
  EXPECT_EQ(store_->ImportPolicy(bad).error().code, base::ErrorCode::kInvalidField);
}

// A job completes with its best's held-out test in the same transaction: the test is in the policy's
// body and its episodes in the job's progress; a later request may not store another over it (stored
// once), and a test of a policy body other than the stored one is refused (it changed meanwhile).
TEST_F(StorePoliciesTest, ACompletionStoresItsBestsTestOnceWithItsEpisodes) {
  const int64_t job = store_->CreateJob(MakeJob()).value().id;
  store_->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).value();
  store_->CommitGeneration(job, MakeCommit(1)).value();
  const PolicyRecord best = store_->BestPolicy(job).value().value();
  const nlohmann::json test = {{"mean_m", 1.5}, {"seeds", 2}, {"distances_m", {1.0, 2.0}}};

  // A test of another body is refused, and nothing of the transition is kept.
  JobTransition stale = Move({JobState::kRunning}, JobState::kCompleted, "budget spent");
  stale.best_test = PolicyTestUpdate{test, {{"genome", {0.5}}}, 2};
  EXPECT_EQ(store_->TransitionJob(job, stale).error().code, ErrorCode::kConflict);
  EXPECT_EQ(store_->GetJob(job).value().state, JobState::kRunning);
  EXPECT_FALSE(store_->BestPolicy(job).value()->policy.contains("test"));

  JobTransition completion = Move({JobState::kRunning}, JobState::kCompleted, "budget spent");
  completion.best_test = PolicyTestUpdate{test, best.policy, 2};
  const JobRecord completed = store_->TransitionJob(job, completion).value();
  EXPECT_EQ(completed.state, JobState::kCompleted);
  EXPECT_EQ(completed.progress.test_evaluations, 2);
  EXPECT_EQ(completed.progress.evaluations, 3);  // MakeCommit(1): not charged to the budget's count
  const PolicyRecord tested = store_->BestPolicy(job).value().value();
  EXPECT_EQ(tested.id, best.id);
  EXPECT_EQ(tested.policy.at("test"), test);
  nlohmann::json body = tested.policy;
  body.erase("test");
  EXPECT_EQ(body, best.policy);

  // Stored once: a request's test does not replace it.
  const PolicyTestUpdate other{{{"mean_m", 9.0}}, best.policy, 1};
  EXPECT_EQ(store_->SetPolicyTest(best.id, other).error().code, ErrorCode::kConflict);
  EXPECT_EQ(store_->GetPolicy(best.id).value().policy.at("test"), test);
  EXPECT_EQ(store_->SetPolicyTest(best.id + 100, other).error().code, ErrorCode::kNotFound);
}

// A request's test is stored with a policy that has none, and leaves job progress alone.
TEST_F(StorePoliciesTest, ARequestStoresATestWithAnUntestedPolicy) {
  const PolicyRecord imported = store_->ImportPolicy(Imported(3.5)).value();
  const nlohmann::json test = {{"mean_m", 2.5}, {"seeds", 1}};
  EXPECT_EQ(store_->SetPolicyTest(imported.id, {test, {{"genome", {0.1}}}, 1}).error().code,
            ErrorCode::kConflict);
  const PolicyRecord tested = store_->SetPolicyTest(imported.id, {test, imported.policy, 1}).value();
  EXPECT_EQ(tested.policy.at("test"), test);
  EXPECT_EQ(store_->GetPolicy(imported.id).value().policy.at("test"), test);
}

TEST_F(StorePoliciesTest, JobWithoutGenerationsHasNoBestPolicy) {
  const int64_t job = store_->CreateJob(MakeJob()).value().id;
  EXPECT_FALSE(store_->BestPolicy(job).value());
}

TEST_F(StorePoliciesTest, FitnessSortPagesVisitEveryPolicyOnce) {
  // Ties, missing fitness and a job's best policy mixed in; pages of 3.
  std::vector<std::optional<double>> fitness = {2.0, 5.0,          std::nullopt, 5.0, -1.0,
                                                2.0, std::nullopt, 7.5,          0.0};
  std::vector<int64_t> ids;
  for (const auto& f : fitness) ids.push_back(store_->ImportPolicy(Imported(f)).value().id);
  const int64_t job = store_->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store_->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  GenerationCommit commit = MakeCommit(1);
  commit.best_policy->fitness_m = 4.0;
  ids.push_back(*store_->CommitGeneration(job, commit).value().best_policy_id);

  PolicyQuery query;
  query.limit = 3;
  std::vector<PolicyRecord> seen;
  for (int pages = 0;; ++pages) {
    ASSERT_LT(pages, 20);
    Page<PolicyRecord> page = store_->ListPolicies(query).value();
    seen.insert(seen.end(), page.items.begin(), page.items.end());
    if (page.next_page_token.empty()) break;
    query.page_token = page.next_page_token;
  }
  ASSERT_EQ(seen.size(), ids.size());
  std::set<int64_t> unique;
  for (const PolicyRecord& p : seen) unique.insert(p.id);
  EXPECT_EQ(unique, std::set<int64_t>(ids.begin(), ids.end()));

  // Order: fitness descending, ties newest first, no fitness last.
  for (size_t i = 1; i < seen.size(); ++i) {
    const PolicyRecord& a = seen[i - 1];
    const PolicyRecord& b = seen[i];
    if (a.fitness_m && b.fitness_m) {
      EXPECT_TRUE(*a.fitness_m > *b.fitness_m || (*a.fitness_m == *b.fitness_m && a.id > b.id));
    } else {
      EXPECT_TRUE(a.fitness_m || (!a.fitness_m && !b.fitness_m && a.id > b.id)) << i;
    }
  }
  EXPECT_EQ(seen.front().fitness_m, 7.5);
  EXPECT_FALSE(seen.back().fitness_m);
}

TEST_F(StorePoliciesTest, CreatedSortAndJobFilter) {
  const int64_t first = store_->ImportPolicy(Imported(1.0)).value().id;
  const int64_t job = store_->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store_->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  const int64_t best = *store_->CommitGeneration(job, MakeCommit(1)).value().best_policy_id;
  const int64_t last = store_->ImportPolicy(Imported(0.5)).value().id;

  PolicyQuery created;
  created.sort = PolicySort::kCreatedDesc;
  created.limit = 2;
  Page<PolicyRecord> page = store_->ListPolicies(created).value();
  ASSERT_EQ(page.items.size(), 2u);
  EXPECT_EQ(page.items[0].id, last);
  EXPECT_EQ(page.items[1].id, best);
  created.page_token = page.next_page_token;
  page = store_->ListPolicies(created).value();
  ASSERT_EQ(page.items.size(), 1u);
  EXPECT_EQ(page.items[0].id, first);
  EXPECT_TRUE(page.next_page_token.empty());

  PolicyQuery of_job;
  of_job.job_id = job;
  page = store_->ListPolicies(of_job).value();
  ASSERT_EQ(page.items.size(), 1u);
  EXPECT_EQ(page.items[0].id, best);
}

TEST_F(StorePoliciesTest, ForeignTokensAreRefused) {
  PolicyQuery query;
  for (const char* token : {"1", "1:", "1:zz", "x:null", "1:7ff8000000000000" /* NaN */, "1:null:2"}) {
    query.page_token = token;
    EXPECT_EQ(store_->ListPolicies(query).error().code, base::ErrorCode::kInvalidId) << token;
  }
  query.sort = PolicySort::kCreatedDesc;
  query.page_token = "1:null";
  EXPECT_EQ(store_->ListPolicies(query).error().code, base::ErrorCode::kInvalidId);
}

}  // namespace
}  // namespace store
