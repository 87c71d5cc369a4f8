// Tests of store/jobs.cc: the job life cycle, lists, events and evaluation-job results.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;
using testing::RawDb;

class StoreJobsTest : public testing::FreshStoreTest {};

TEST_F(StoreJobsTest, CreateThenGetReturnsTheSameJob) {
  NewJob job = MakeJob("first");
  JobRecord created = store_->CreateJob(job).value();
  EXPECT_GE(created.id, 1);
  EXPECT_EQ(created.name, "first");
  EXPECT_EQ(created.kind, JobKind::kOptimize);
  EXPECT_EQ(created.state, JobState::kQueued);
  EXPECT_EQ(created.spec, job.spec);
  EXPECT_EQ(created.progress.generation, 0);
  EXPECT_EQ(created.progress.evaluations, 0);
  EXPECT_FALSE(created.progress.best_fitness_m);
  EXPECT_FALSE(created.error);
  // UTC ISO 8601 with milliseconds: 2024-05-01T12:34:56.789Z is 24 characters.
  EXPECT_EQ(created.created_at.size(), 24u) << created.created_at;
  EXPECT_EQ(created.created_at.back(), 'Z');

  JobRecord fetched = store_->GetJob(created.id).value();
  EXPECT_EQ(fetched.id, created.id);
  EXPECT_EQ(fetched.spec, created.spec);
  EXPECT_EQ(fetched.created_at, created.created_at);

  // The API shape carries the id as a string.
  nlohmann::json resource = fetched;
  EXPECT_EQ(resource["id"], FormatId(created.id));
  EXPECT_EQ(resource["state"], "queued");
  EXPECT_EQ(resource["progress"]["generation"], 0);
  EXPECT_TRUE(resource["progress"]["best_fitness_m"].is_null());
}

TEST_F(StoreJobsTest, CountJobsByStateCountsEveryState) {
  // Every state is present, 0 when no job is in it.
  std::map<JobState, int64_t> none = store_->CountJobsByState().value();
  ASSERT_EQ(none.size(), 7u);
  for (const auto& [state, count] : none) EXPECT_EQ(count, 0) << ToString(state);
  std::vector<int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(store_->CreateJob(MakeJob("j")).value().id);
  ASSERT_TRUE(store_->TransitionJob(ids[0], Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store_->TransitionJob(ids[1], Move({JobState::kQueued}, JobState::kCancelled)).ok());
  ASSERT_TRUE(store_->TransitionJob(ids[2], Move({JobState::kQueued}, JobState::kCancelled)).ok());
  std::map<JobState, int64_t> counts = store_->CountJobsByState().value();
  EXPECT_EQ(counts[JobState::kQueued], 2);
  EXPECT_EQ(counts[JobState::kRunning], 1);
  EXPECT_EQ(counts[JobState::kCancelled], 2);
  EXPECT_EQ(counts[JobState::kCompleted], 0);
}

TEST_F(StoreJobsTest, IdsAreNeverReused) {
  const int64_t first = store_->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store_->DeleteJob(first).ok());
  const int64_t second = store_->CreateJob(MakeJob()).value().id;
  EXPECT_GT(second, first);
}

TEST_F(StoreJobsTest, UnknownJobIsNotFound) {
  Result<JobRecord> job = store_->GetJob(12345);
  ASSERT_FALSE(job.ok());
  EXPECT_EQ(job.error().code, base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->TransitionJob(12345, Move({JobState::kQueued}, JobState::kRunning)).error().code,
            base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->DeleteJob(12345).error().code, base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->Heartbeat(12345).error().code, base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->ListGenerations(12345).error().code, base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->LatestCheckpoint(12345).error().code, base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->BestPolicy(12345).error().code, base::ErrorCode::kNotFound);
  EXPECT_EQ(store_->ListEvents(12345).error().code, base::ErrorCode::kNotFound);
}

TEST_F(StoreJobsTest, SpecMustBeAnObject) {
  NewJob job = MakeJob();
  job.spec = nlohmann::json::array();
  Result<JobRecord> created = store_->CreateJob(job);
  ASSERT_FALSE(created.ok());
  EXPECT_EQ(created.error().code, base::ErrorCode::kInvalidField);
  EXPECT_EQ(created.error().field, "spec");
}

TEST_F(StoreJobsTest, InvalidUtf8IsRefusedNotThrown) {
  NewJob job = MakeJob();
  job.spec["name"] = std::string("\xff\xfe");
  Result<JobRecord> created = store_->CreateJob(job);
  ASSERT_FALSE(created.ok());
  EXPECT_EQ(created.error().code, base::ErrorCode::kInvalidField);
}

TEST_F(StoreJobsTest, PaginationVisitsEveryJobOnceNewestFirst) {
  // 23 jobs in pages of 5: 5 + 5 + 5 + 5 + 3, with no duplicates and no gaps.
  constexpr int kJobs = 23;
  std::vector<int64_t> created;
  for (int i = 0; i < kJobs; ++i)
    created.push_back(store_->CreateJob(MakeJob(std::string("j").append(std::to_string(i)))).value().id);

  std::vector<int64_t> seen;
  JobQuery query;
  query.limit = 5;
  int pages = 0;
  for (;;) {
    Page<JobRecord> page = store_->ListJobs(query).value();
    ++pages;
    for (const JobRecord& job : page.items) seen.push_back(job.id);
    if (page.next_page_token.empty()) break;
    query.page_token = page.next_page_token;
    ASSERT_LE(pages, kJobs) << "pagination does not end";
  }
  EXPECT_EQ(pages, 5);
  std::vector<int64_t> expected(created.rbegin(), created.rend());
  EXPECT_EQ(seen, expected);
}

TEST_F(StoreJobsTest, PaginationIsStableWhileJobsAreCreated) {
  std::vector<int64_t> created;
  for (int i = 0; i < 6; ++i) created.push_back(store_->CreateJob(MakeJob()).value().id);
  JobQuery query;
  query.limit = 4;
  Page<JobRecord> first = store_->ListJobs(query).value();
  ASSERT_EQ(first.items.size(), 4u);
  // Jobs created between pages have higher ids and so belong to no later page.
  for (int i = 0; i < 3; ++i) store_->CreateJob(MakeJob()).value();
  query.page_token = first.next_page_token;
  Page<JobRecord> second = store_->ListJobs(query).value();
  ASSERT_EQ(second.items.size(), 2u);
  EXPECT_TRUE(second.next_page_token.empty());
  std::set<int64_t> seen;
  for (const auto* page : {&first, &second}) {
    for (const JobRecord& job : page->items) EXPECT_TRUE(seen.insert(job.id).second);
  }
  EXPECT_EQ(seen, std::set<int64_t>(created.begin(), created.end()));
}

TEST_F(StoreJobsTest, ListFiltersByStateAndKind) {
  const int64_t a = store_->CreateJob(MakeJob("a")).value().id;
  const int64_t b = store_->CreateJob(MakeJob("b")).value().id;
  NewJob evaluation = MakeJob("c");
  evaluation.kind = JobKind::kEvaluate;
  const int64_t c = store_->CreateJob(evaluation).value().id;
  ASSERT_TRUE(store_->TransitionJob(b, Move({JobState::kQueued}, JobState::kRunning)).ok());

  JobQuery running;
  running.states = {JobState::kRunning};
  Page<JobRecord> page = store_->ListJobs(running).value();
  ASSERT_EQ(page.items.size(), 1u);
  EXPECT_EQ(page.items[0].id, b);

  JobQuery queued_optimize;
  queued_optimize.states = {JobState::kQueued};
  queued_optimize.kind = JobKind::kOptimize;
  page = store_->ListJobs(queued_optimize).value();
  ASSERT_EQ(page.items.size(), 1u);
  EXPECT_EQ(page.items[0].id, a);

  JobQuery evaluate;
  evaluate.kind = JobKind::kEvaluate;
  page = store_->ListJobs(evaluate).value();
  ASSERT_EQ(page.items.size(), 1u);
  EXPECT_EQ(page.items[0].id, c);

  std::vector<JobState> recover = {JobState::kRunning, JobState::kQueued};
  std::vector<JobRecord> jobs = store_->ListJobsInStates(recover).value();
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[0].id, a);  // oldest first
}

TEST_F(StoreJobsTest, BadLimitsAndTokensAreRefused) {
  JobQuery query;
  for (int64_t limit : {int64_t{0}, int64_t{-1}, kMaxListLimit + 1}) {
    query.limit = limit;
    Result<Page<JobRecord>> page = store_->ListJobs(query);
    ASSERT_FALSE(page.ok());
    EXPECT_EQ(page.error().code, base::ErrorCode::kInvalidField);
  }
  query.limit = 10;
  for (const char* token : {"x", "-1", "0", "1 OR 1=1", "../2", "1:2"}) {
    query.page_token = token;
    Result<Page<JobRecord>> page = store_->ListJobs(query);
    ASSERT_FALSE(page.ok()) << token;
    EXPECT_EQ(page.error().code, base::ErrorCode::kInvalidId);
    EXPECT_EQ(page.error().field, "page_token");
  }
}

TEST_F(StoreJobsTest, TransitionIsACompareAndSet) {
  const int64_t id = store_->CreateJob(MakeJob()).value().id;

  // Allowed: queued -> running sets the heartbeat.
  JobRecord running =
      store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning, "started")).value();
  EXPECT_EQ(running.state, JobState::kRunning);
  EXPECT_TRUE(running.heartbeat_at);

  // Not allowed: the job is no longer queued; nothing changes.
  Result<JobRecord> again = store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning));
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().code, base::ErrorCode::kConflict);
  EXPECT_NE(again.error().message.find("running"), std::string::npos) << again.error().message;
  EXPECT_EQ(store_->GetJob(id).value().state, JobState::kRunning);

  // Failing with an error records it; the event log tells the story.
  JobTransition fail = Move({JobState::kRunning, JobState::kPaused}, JobState::kFailed, "disk full");
  fail.error = "disk full";
  JobRecord failed = store_->TransitionJob(id, fail).value();
  EXPECT_EQ(failed.state, JobState::kFailed);
  EXPECT_EQ(failed.error, "disk full");

  std::vector<EventRecord> events = store_->ListEvents(id).value();
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].message, "created as queued");
  EXPECT_EQ(events[1].message, "queued -> running: started");
  EXPECT_EQ(events[2].message, "running -> failed: disk full");
  EXPECT_EQ(events[2].kind, "state");

  // An empty error clears it.
  JobTransition retry = Move({JobState::kFailed}, JobState::kQueued);
  retry.error = "";
  EXPECT_FALSE(store_->TransitionJob(id, retry).value().error);
}

TEST_F(StoreJobsTest, ConcurrentTransitionsLetExactlyOneWin) {
  // Two threads race to start the same queued job; the compare-and-set lets one of them win.
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  std::atomic<int> wins{0};
  std::atomic<int> conflicts{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      Result<JobRecord> result = store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning));
      if (result.ok()) {
        ++wins;
      } else if (result.error().code == base::ErrorCode::kConflict) {
        ++conflicts;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(wins.load(), 1);
  EXPECT_EQ(conflicts.load(), 3);
}

TEST_F(StoreJobsTest, DeleteWhileRunningIsAConflict) {
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning)).ok());
  Status deleted = store_->DeleteJob(id);
  ASSERT_FALSE(deleted.ok());
  EXPECT_EQ(deleted.error().code, base::ErrorCode::kConflict);
  EXPECT_TRUE(store_->GetJob(id).ok());
}

TEST_F(StoreJobsTest, DeleteCascadesToEveryChild) {
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  const int64_t other = store_->CreateJob(MakeJob("other")).value().id;
  for (int64_t job : {id, other}) {
    ASSERT_TRUE(store_->TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
    for (int64_t g = 1; g <= 3; ++g) ASSERT_TRUE(store_->CommitGeneration(job, MakeCommit(g)).ok());
    ASSERT_TRUE(store_->TransitionJob(job, Move({JobState::kRunning}, JobState::kCompleted)).ok());
  }
  EvaluationResult result{0, 7, {{"distance_m", 1.5}}};
  ASSERT_TRUE(store_->AddEvaluationResults(id, std::span(&result, 1)).ok());

  ASSERT_TRUE(store_->DeleteJob(id).ok());
  EXPECT_EQ(store_->GetJob(id).error().code, base::ErrorCode::kNotFound);

  // Nothing of the deleted job is left; the other job is whole.
  RawDb raw(path_);
  const std::string job = FormatId(id);
  for (const char* table :
       {"generations", "checkpoints", "policies", "evaluations", "events", "evaluation_results"}) {
    EXPECT_EQ(raw.Int(std::string("SELECT COUNT(*) FROM ") + table + " WHERE job_id = " + job), 0) << table;
  }
  EXPECT_EQ(store_->ListGenerations(other).value().size(), 3u);
  EXPECT_TRUE(store_->BestPolicy(other).value());
  EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
}

// A SpecChange that adds `amount` generations to the budget of a job in one of `allowed` states, and
// queues a completed job again; refused with "conflict" in any other state.
SpecChange AddGenerations(int64_t amount, std::vector<JobState> allowed) {
  return [amount, allowed](const JobRecord& job) -> Result<SpecUpdate> {
    if (std::ranges::find(allowed, job.state) == allowed.end()) {
      return Conflict("state", "job is " + std::string(ToString(job.state)));
    }
    SpecUpdate update;
    update.spec = job.spec;
    update.spec["budget"]["generations"] = job.spec["budget"].value("generations", int64_t{0}) + amount;
    if (job.state == JobState::kCompleted) update.to = JobState::kQueued;
    update.message = "+" + std::to_string(amount) + " generations";
    return update;
  };
}

TEST_F(StoreJobsTest, UpdateSpecExtendsTheBudget) {
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kRunning}, JobState::kCompleted)).ok());
  const int64_t before = store_->GetJob(id).value().spec["budget"]["generations"];

  // The change sees the job as stored (completed) and queues it again.
  JobRecord extended =
      store_->UpdateJobSpec(id, AddGenerations(100, {JobState::kCompleted, JobState::kPaused})).value();
  EXPECT_EQ(extended.spec["budget"]["generations"], before + 100);
  EXPECT_EQ(extended.state, JobState::kQueued);
  EXPECT_EQ(store_->ListEvents(id).value().back().kind, "extend");
  EXPECT_NE(store_->ListEvents(id).value().back().message.find("completed -> queued"), std::string::npos);

  // The change's error is returned as it is, and nothing is written.
  const size_t events = store_->ListEvents(id).value().size();
  Result<JobRecord> refused = store_->UpdateJobSpec(id, AddGenerations(899, {JobState::kCompleted}));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, base::ErrorCode::kConflict);
  EXPECT_EQ(refused.error().message, "job is queued");
  EXPECT_EQ(store_->GetJob(id).value().spec["budget"]["generations"], before + 100);
  EXPECT_EQ(store_->ListEvents(id).value().size(), events);

  // A change that makes the spec something other than an object is refused.
  Result<JobRecord> malformed = store_->UpdateJobSpec(id, [](const JobRecord&) -> Result<SpecUpdate> {
    return SpecUpdate{nlohmann::json::array(), std::nullopt, ""};
  });
  ASSERT_FALSE(malformed.ok());
  EXPECT_EQ(malformed.error().code, base::ErrorCode::kInvalidField);
  EXPECT_EQ(store_->UpdateJobSpec(999, AddGenerations(1, {JobState::kQueued})).error().code,
            base::ErrorCode::kNotFound);
}

TEST_F(StoreJobsTest, ConcurrentSpecChangesEachApplyToTheStoredSpec) {
  // 8 threads x 25 extends of one generation each, with state changes between: every acknowledged
  // change is in the final budget (a read outside the write transaction would lose some).
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  const int64_t before = store_->GetJob(id).value().spec["budget"]["generations"];
  constexpr int kThreads = 8, kEach = 25;
  std::atomic<int64_t> acknowledged{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kEach; ++i) {
        if (store_->UpdateJobSpec(id, AddGenerations(1, {JobState::kQueued, JobState::kPaused})).ok()) {
          ++acknowledged;
        }
        if (t == 0) {
          // Pause and resume between the extends: both states allow them, so none is refused.
          (void)store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kPaused));
          (void)store_->TransitionJob(id, Move({JobState::kPaused}, JobState::kQueued));
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(acknowledged.load(), kThreads * kEach);
  EXPECT_EQ(store_->GetJob(id).value().spec["budget"]["generations"], before + acknowledged.load());
}

TEST_F(StoreJobsTest, AdmissionCountsEveryUnfinishedJob) {
  // Queued, running, paused and interrupted jobs count, of both kinds; finished ones do not.
  const Admission admission{.max_unfinished_jobs = 4};
  std::vector<int64_t> ids;
  for (int i = 0; i < 4; ++i) ids.push_back(store_->CreateJob(MakeJob(), admission).value().id);
  ASSERT_TRUE(store_->TransitionJob(ids[0], Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store_->TransitionJob(ids[1], Move({JobState::kQueued}, JobState::kPaused)).ok());
  ASSERT_TRUE(store_->TransitionJob(ids[2], Move({JobState::kQueued}, JobState::kInterrupted)).ok());
  NewJob evaluation = MakeJob();
  evaluation.kind = JobKind::kEvaluate;
  Result<JobRecord> fifth = store_->CreateJob(evaluation, admission);
  ASSERT_FALSE(fifth.ok());
  EXPECT_EQ(fifth.error().code, ErrorCode::kLimitReached);
  EXPECT_NE(fifth.error().message.find("4 jobs are unfinished"), std::string::npos) << fifth.error().message;
  EXPECT_EQ(store_->CountJobsByState().value().at(JobState::kQueued), 1);  // nothing was created

  // An experiment's jobs count all at once.
  NewExperiment experiment;
  experiment.base = MakeJob().spec;
  experiment.runs = 2;
  experiment.arms.push_back(NewExperimentArm{{{"name", "a"}}, {MakeJob(), MakeJob()}});
  ASSERT_TRUE(store_->TransitionJob(ids[3], Move({JobState::kQueued}, JobState::kCancelled)).ok());
  EXPECT_EQ(store_->CreateExperiment(experiment, admission).error().code, ErrorCode::kLimitReached);
  ASSERT_TRUE(store_->TransitionJob(ids[0], Move({JobState::kRunning}, JobState::kCompleted)).ok());
  EXPECT_TRUE(store_->CreateExperiment(experiment, admission).ok());  // 2 + 2 = 4
  EXPECT_EQ(store_->CreateJob(MakeJob(), admission).error().code, ErrorCode::kLimitReached);
  EXPECT_TRUE(store_->CreateJob(MakeJob()).ok());  // no limit without an Admission
}

TEST_F(StoreJobsTest, ConcurrentCreatesNeverPassTheLimit) {
  // 8 threads race to create 10 jobs each under a limit of 20: exactly 20 are created.
  const Admission admission{.max_unfinished_jobs = 20};
  std::atomic<int> created{0}, refused{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10; ++i) {
        Result<JobRecord> job = store_->CreateJob(MakeJob(), admission);
        if (job.ok()) ++created;
        if (!job.ok() && job.error().code == ErrorCode::kLimitReached) ++refused;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(created.load(), 20);
  EXPECT_EQ(refused.load(), 60);
  EXPECT_EQ(store_->CountJobsByState().value().at(JobState::kQueued), 20);
}

TEST_F(StoreJobsTest, StoreSizeLimitRefusesNewJobsOnly) {
  // Past max_store_bytes a creation is "insufficient_space"; a running job still commits.
  const int64_t running = store_->CreateJob(MakeJob()).value().id;
  ASSERT_TRUE(store_->TransitionJob(running, Move({JobState::kQueued}, JobState::kRunning)).ok());
  const int64_t used = store_->Size().value().used_bytes;
  const Admission admission{.max_store_bytes = used};
  EXPECT_TRUE(store_->CreateJob(MakeJob(), admission).ok());  // at the limit: still taken
  ASSERT_TRUE(store_->CommitGeneration(running, MakeCommit(1, 3, true, 100000)).ok());
  ASSERT_GT(store_->Size().value().used_bytes, used);
  Result<JobRecord> refused = store_->CreateJob(MakeJob(), admission);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, ErrorCode::kInsufficientSpace);
  EXPECT_TRUE(store_->CommitGeneration(running, MakeCommit(2)).ok());
  EXPECT_EQ(store_->GetJob(running).value().state, JobState::kRunning);
}

TEST_F(StoreJobsTest, TheHeartbeatOfARunningJobAdvancesAndNoOtherJobHasOne) {
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  Status queued = store_->Heartbeat(id);
  ASSERT_FALSE(queued.ok());
  EXPECT_EQ(queued.error().code, ErrorCode::kConflict);
  EXPECT_FALSE(store_->GetJob(id).value().heartbeat_at);
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning)).ok());
  const std::string started = store_->GetJob(id).value().heartbeat_at.value();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the clock has millisecond steps
  ASSERT_TRUE(store_->Heartbeat(id).ok());
  const std::string beat = store_->GetJob(id).value().heartbeat_at.value();
  EXPECT_GT(beat, started);  // ISO 8601 UTC strings order as times
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kRunning}, JobState::kPaused)).ok());
  EXPECT_EQ(store_->Heartbeat(id).error().code, ErrorCode::kConflict);
  EXPECT_EQ(store_->GetJob(id).value().heartbeat_at, beat);
}

TEST_F(StoreJobsTest, EventsPageByAfterId) {
  const int64_t id = store_->CreateJob(MakeJob()).value().id;
  // Creation, then queued -> running -> paused -> queued (resume) -> running -> paused: 6 events.
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kRunning}, JobState::kPaused)).ok());
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kPaused}, JobState::kQueued)).ok());
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kQueued}, JobState::kRunning)).ok());
  ASSERT_TRUE(store_->TransitionJob(id, Move({JobState::kRunning}, JobState::kPaused, "last")).ok());
  std::vector<EventRecord> first = store_->ListEvents(id, 0, 3).value();
  ASSERT_EQ(first.size(), 3u);
  std::vector<EventRecord> rest = store_->ListEvents(id, first.back().id).value();
  ASSERT_EQ(rest.size(), 3u);
  EXPECT_GT(rest.front().id, first.back().id);
  EXPECT_NE(rest.back().message.find("last"), std::string::npos);
}

TEST_F(StoreJobsTest, EvaluationResultsRoundTripAndReplace) {
  NewJob job = MakeJob("eval");
  job.kind = JobKind::kEvaluate;
  const int64_t id = store_->CreateJob(job).value().id;
  // Seeds are unsigned 64-bit: the largest must survive the signed column.
  std::vector<EvaluationResult> results = {{1, UINT64_MAX, {{"distance_m", 2.0}}},
                                           {0, 3, {{"distance_m", 1.0}}}};
  ASSERT_TRUE(store_->AddEvaluationResults(id, results).ok());
  std::vector<EvaluationResult> stored = store_->ListEvaluationResults(id).value();
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[0].idx, 0);
  EXPECT_EQ(stored[1].seed, UINT64_MAX);
  EXPECT_EQ(stored[1].evaluation["distance_m"], 2.0);

  // The same idx again replaces the result.
  EvaluationResult again{0, 3, {{"distance_m", 1.25}}};
  ASSERT_TRUE(store_->AddEvaluationResults(id, std::span(&again, 1)).ok());
  stored = store_->ListEvaluationResults(id).value();
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[0].evaluation["distance_m"], 1.25);

  // A bad result refuses the whole batch.
  std::vector<EvaluationResult> bad = {{5, 1, {{"distance_m", 1.0}}}, {-1, 1, nlohmann::json::object()}};
  Status refused = store_->AddEvaluationResults(id, bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().field, "results[1].idx");
  EXPECT_EQ(store_->ListEvaluationResults(id).value().size(), 2u);
}

// ---- the life cycle's table (store/records.h, JobEventRules) -----------------------------------------

constexpr JobState kAllStates[] = {JobState::kQueued,      JobState::kRunning,   JobState::kPaused,
                                   JobState::kInterrupted, JobState::kCompleted, JobState::kFailed,
                                   JobState::kCancelled};

// The events that take a job from queued to `target` (breadth first over the table's state changes),
// or nullopt when the table cannot reach it.
std::optional<std::vector<JobEvent>> PathTo(JobState target) {
  std::map<JobState, std::vector<JobEvent>> paths = {{JobState::kQueued, {}}};
  std::vector<JobState> frontier = {JobState::kQueued};
  while (!frontier.empty()) {
    std::vector<JobState> next;
    for (JobState from : frontier) {
      for (const JobEventRule& rule : JobEventRules()) {
        if (rule.keeps_state || !Allows(rule.event, from) || paths.contains(rule.to)) continue;
        paths[rule.to] = paths[from];
        paths[rule.to].push_back(rule.event);
        next.push_back(rule.to);
      }
    }
    frontier = std::move(next);
  }
  const auto it = paths.find(target);
  if (it == paths.end()) return std::nullopt;
  return it->second;
}

TEST(JobEventRulesTest, TheTableIsOneRowPerEventAndItsGraphIsTheDesignsLifeCycle) {
  // One row per event, in declaration order (RuleOf finds each), each with a name and a from state.
  for (size_t i = 0; i < JobEventRules().size(); ++i) {
    const JobEventRule& rule = JobEventRules()[i];
    EXPECT_EQ(static_cast<size_t>(rule.event), i);
    EXPECT_EQ(&RuleOf(rule.event), &rule);
    EXPECT_FALSE(rule.name.empty());
    EXPECT_FALSE(rule.from.empty());
  }
  EXPECT_EQ(JobEventRules().size(), static_cast<size_t>(JobEvent::kExtendCompleted) + 1);
  // Every state is reachable from queued.
  for (JobState state : kAllStates) EXPECT_TRUE(PathTo(state)) << ToString(state);
  // Failed and cancelled are final; completed is left only by an extension, back to the queue; a job
  // runs only when the scheduler starts it (from queued) or resumes it (from interrupted); a commit needs
  // a running job.
  for (const JobEventRule& rule : JobEventRules()) {
    for (JobState state : rule.from) {
      EXPECT_NE(state, JobState::kFailed) << rule.name;
      EXPECT_NE(state, JobState::kCancelled) << rule.name;
      if (state == JobState::kCompleted) {
        EXPECT_EQ(rule.event, JobEvent::kExtendCompleted);
      }
    }
    if (rule.to == JobState::kRunning && !rule.keeps_state) {
      EXPECT_TRUE(rule.event == JobEvent::kStart || rule.event == JobEvent::kResumeRun) << rule.name;
    }
  }
  EXPECT_EQ(GenerationCommit{}.allowed_states, RuleOf(JobEvent::kCommit).from);
}

// The store takes each state change the table allows, and refuses (409, the job left as it was) every
// other: each event tried on a job in each of the seven states, each job brought there by the table.
TEST_F(StoreJobsTest, EveryEventMovesExactlyTheStatesItsRuleNames) {
  int tried = 0, taken = 0;
  for (const JobEventRule& rule : JobEventRules()) {
    if (rule.keeps_state) continue;
    for (JobState state : kAllStates) {
      const int64_t id = store_->CreateJob(MakeJob(std::string(rule.name))).value().id;
      const std::optional<std::vector<JobEvent>> path = PathTo(state);
      ASSERT_TRUE(path);
      for (JobEvent step : *path) {
        ASSERT_TRUE(store_->TransitionJob(id, JobTransition::Of(step, "on the way")).ok());
      }
      ASSERT_EQ(store_->GetJob(id).value().state, state);
      auto moved = store_->TransitionJob(id, JobTransition::Of(rule.event, "tried"));
      ++tried;
      if (Allows(rule.event, state)) {
        ASSERT_TRUE(moved.ok()) << rule.name << " from " << ToString(state);
        EXPECT_EQ(moved->state, rule.to);
        ++taken;
      } else {
        ASSERT_FALSE(moved.ok()) << rule.name << " from " << ToString(state);
        EXPECT_EQ(moved.error().code, ErrorCode::kConflict);
        EXPECT_EQ(store_->GetJob(id).value().state, state);
      }
    }
  }
  EXPECT_EQ(tried, 9 * 7);
  EXPECT_EQ(taken, 17);  // the sizes of the nine rules' from lists
}

// progress.fraction (ProgressFraction): the larger ratio of the budget's limits, 1 once completed, 0 when
// the spec has no (well-formed) budget; every job resource carries it.
TEST(JobProgressTest, TheFractionIsTheBudgetsLargerRatio) {
  JobRecord job;
  job.state = JobState::kRunning;
  job.spec = {{"budget", {{"generations", 4}}}};
  job.progress.generation = 1;
  job.progress.evaluations = 5;
  EXPECT_EQ(ProgressFraction(job), 0.25);
  job.spec["budget"]["evaluations"] = 10;
  EXPECT_EQ(ProgressFraction(job), 0.5);
  job.progress.evaluations = 50;  // past a limit (an evaluations budget cut the last generation)
  EXPECT_EQ(ProgressFraction(job), 1.0);
  job.state = JobState::kCompleted;
  job.progress = {};
  EXPECT_EQ(ProgressFraction(job), 1.0);
  job.state = JobState::kQueued;
  for (const nlohmann::json& spec : {nlohmann::json::object(), nlohmann::json({{"budget", "x"}}),
                                     nlohmann::json({{"budget", {{"generations", "4"}}}}),
                                     nlohmann::json({{"budget", {{"generations", 0}}}})}) {
    job.spec = spec;
    EXPECT_EQ(ProgressFraction(job), 0.0) << spec.dump();
  }
  job.spec = {{"budget", {{"generations", 8}}}};
  job.progress.generation = 2;
  EXPECT_EQ(nlohmann::json(job)["progress"]["fraction"], 0.25);
}

}  // namespace
}  // namespace store
