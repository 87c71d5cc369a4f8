// Tests of store/experiments.cc: experiments and their jobs.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeJob;
using testing::Move;

// An experiment over two algorithms with `runs` runs each.
NewExperiment TwoArms(int64_t runs) {
  NewExperiment experiment;
  experiment.name = "ccea vs centralized";
  experiment.base = MakeJob().spec;
  experiment.vary = {{"algorithm.name", {"ccea", "centralized"}}};
  experiment.runs = runs;
  for (const char* algorithm : {"ccea", "centralized"}) {
    NewExperimentArm arm;
    arm.arm = {{"algorithm.name", algorithm}};
    for (int64_t r = 0; r < runs; ++r) {
      NewJob job = MakeJob(std::string(algorithm) + "-" + std::to_string(r));
      job.spec["seed"] = r + 1;
      arm.jobs.push_back(job);
    }
    experiment.arms.push_back(arm);
  }
  return experiment;
}

class StoreExperimentsTest : public testing::FreshStoreTest {};

TEST_F(StoreExperimentsTest, CreateMakesOneJobPerArmAndRun) {
  ExperimentRecord created = store_->CreateExperiment(TwoArms(3)).value();
  EXPECT_EQ(created.runs, 3);
  ASSERT_EQ(created.jobs.size(), 6u);
  for (size_t i = 0; i < created.jobs.size(); ++i) {
    const ExperimentJob& link = created.jobs[i];
    EXPECT_EQ(link.arm_index, static_cast<int64_t>(i / 3));
    EXPECT_EQ(link.run, static_cast<int64_t>(i % 3));
    JobRecord job = store_->GetJob(link.job_id).value();
    EXPECT_EQ(job.state, JobState::kQueued);
    EXPECT_EQ(job.spec["seed"], link.run + 1);
  }
  EXPECT_EQ(created.jobs[3].arm["algorithm.name"], "centralized");

  ExperimentRecord fetched = store_->GetExperiment(created.id).value();
  EXPECT_EQ(fetched.vary, created.vary);
  EXPECT_EQ(fetched.jobs.size(), 6u);
  nlohmann::json j = fetched;
  EXPECT_EQ(j["id"], FormatId(created.id));
  EXPECT_EQ(j["jobs"].size(), 6u);
}

TEST_F(StoreExperimentsTest, MalformedExperimentsCreateNothing) {
  NewExperiment short_arm = TwoArms(2);
  short_arm.arms[1].jobs.pop_back();
  Result<ExperimentRecord> refused = store_->CreateExperiment(short_arm);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().field, "arms[1].jobs");
  NewExperiment no_runs = TwoArms(1);
  no_runs.runs = 0;
  EXPECT_EQ(store_->CreateExperiment(no_runs).error().field, "runs");
  EXPECT_TRUE(store_->ListJobs({}).value().items.empty());
  EXPECT_TRUE(store_->ListExperiments().value().items.empty());
}

TEST_F(StoreExperimentsTest, ListPagesNewestFirst) {
  std::vector<int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(store_->CreateExperiment(TwoArms(1)).value().id);
  Page<ExperimentRecord> page = store_->ListExperiments(2).value();
  ASSERT_EQ(page.items.size(), 2u);
  EXPECT_EQ(page.items[0].id, ids[4]);
  std::vector<int64_t> seen = {page.items[0].id, page.items[1].id};
  while (!page.next_page_token.empty()) {
    page = store_->ListExperiments(2, page.next_page_token).value();
    for (const ExperimentRecord& e : page.items) seen.push_back(e.id);
  }
  EXPECT_EQ(seen, std::vector<int64_t>(ids.rbegin(), ids.rend()));
  EXPECT_EQ(store_->ListExperiments(2, "nope").error().code, base::ErrorCode::kInvalidId);
}

TEST_F(StoreExperimentsTest, DeleteRemovesItsJobsButNotWhileOneRuns) {
  ExperimentRecord experiment = store_->CreateExperiment(TwoArms(2)).value();
  const int64_t running = experiment.jobs[1].job_id;
  ASSERT_TRUE(store_->TransitionJob(running, Move({JobState::kQueued}, JobState::kRunning)).ok());
  Status refused = store_->DeleteExperiment(experiment.id);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, base::ErrorCode::kConflict);
  EXPECT_TRUE(store_->GetExperiment(experiment.id).ok());

  ASSERT_TRUE(store_->TransitionJob(running, Move({JobState::kRunning}, JobState::kCancelled)).ok());
  ASSERT_TRUE(store_->DeleteExperiment(experiment.id).ok());
  EXPECT_EQ(store_->GetExperiment(experiment.id).error().code, base::ErrorCode::kNotFound);
  for (const ExperimentJob& link : experiment.jobs)
    EXPECT_EQ(store_->GetJob(link.job_id).error().code, base::ErrorCode::kNotFound);
}

TEST_F(StoreExperimentsTest, DeletingAJobUnlinksIt) {
  ExperimentRecord experiment = store_->CreateExperiment(TwoArms(2)).value();
  ASSERT_TRUE(store_->DeleteJob(experiment.jobs[0].job_id).ok());
  EXPECT_EQ(store_->GetExperiment(experiment.id).value().jobs.size(), 3u);
}

}  // namespace
}  // namespace store
