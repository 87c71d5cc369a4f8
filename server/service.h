// The operations behind the REST API (DESIGN.md §11), one function per handler. Handlers parse and
// serialise; the Service validates against the store and the runner and never sees HTTP.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "base/history.h"
#include "jobs/estimate.h"
#include "jobs/test_fitness.h"
#include "server/events.h"
#include "server/metrics.h"
#include "server/openapi.h"
#include "server/options.h"
#include "server/problem.h"
#include "server/trajectory_stream.h"
#include "sim/evaluate.h"

namespace store {
class Store;
struct Admission;
}  // namespace store

namespace server {

class Runner;

// Query of GET /v1/jobs and GET /v1/policies.
struct ListQuery {
  std::optional<std::string> status;  // jobs: a state name
  std::optional<std::string> job_id;  // policies: of one job
  std::string sort = "-fitness";      // policies: -fitness | -created_at
  int64_t limit = 50;
  std::optional<std::string> page_token;
  // jobs and experiments: only those with this name, every one of these tags and these user attributes
  // (key, value as given: store::LabelFilter)
  std::optional<std::string> name;
  std::vector<std::string> tags;
  std::vector<std::pair<std::string, std::string>> attrs;
};

// The most frames of one trajectory (fps x (settle_s + duration_s)): about 34 MB of JSON.
inline constexpr int64_t kMaxTrajectoryFrames = 20000;

// One trajectory request.
struct TrajectoryQuery {
  double fps = 30.0;
  std::optional<nlohmann::json> condition;
  std::optional<nlohmann::json> episode;
  std::optional<uint64_t> seed;  // default: the policy's evaluation_seed, else 0
};

// One held-out test request (POST /v1/policies/{id}/test): the policy, the plan, and the reply when the
// policy's stored test is that one.
struct PolicyTestRequest {
  int64_t policy_id = 0;
  jobs::PolicyTestPlan plan;
  std::optional<nlohmann::json> stored;
};

// Thread safety: basic (every method may be called from any HTTP thread at once).
class Service {
 public:
  Service(const DaemonOptions& options, store::Store& store, Runner& runner, Metrics& metrics);

  // What the API document says about this daemon (whether a token is required, the version).
  OpenApiOptions ApiOptions() const;

  // Jobs. Each returns the job resource of DESIGN.md §12 unless said otherwise.
  Expected<nlohmann::json> CreateJob(const nlohmann::json& spec);
  // What CreateJob of `spec` would run and cost, creating nothing (POST /v1/jobs?dry_run=true): the spec
  // validated as CreateJob validates it (the same 422s), then {"dry_run": true, "spec": the spec with
  // every default filled in, "estimate": jobs::JobEstimate} on this daemon's evaluation slots. The
  // per-step cost of a set-up is measured once (jobs::MeasureStepCost) and kept (kMaxStepCosts set-ups).
  Expected<nlohmann::json> EstimateJob(const nlohmann::json& spec);
  Expected<nlohmann::json> ListJobs(const ListQuery& query);  // {"jobs": [...], "next_page_token"}
  Expected<nlohmann::json> GetJob(const std::string& id);
  // An evaluation job's results as CSV (jobs/evaluation_job.h); 422 on "format" for another job.
  Expected<std::string> EvaluationResultsCsv(const std::string& id);
  Expected<nlohmann::json> DeleteJob(const std::string& id);
  // The history rows of job `id` with generation > after, at most `limit` (the routes write them as JSON
  // or CSV).
  Expected<std::vector<base::GenerationStats>> History(const std::string& id, int64_t after, int64_t limit);
  // The first rows of job `id`'s history (as History) with the Froude factor of its distances,
  // sim::FroudePerSquareMetre of its robot and episode (0 for an evaluation job, which has no history):
  // the history's Froude columns. One read of the job for both.
  struct HistoryStart {
    std::vector<base::GenerationStats> rows;
    double froude_per_m2 = 0.0;  // [1/m^2]
  };
  Expected<HistoryStart> StartHistory(const std::string& id, int64_t after, int64_t limit);
  // Job `id`'s event log after event id `after`, at most `limit` events, oldest first; `next_after` is
  // the last id when the page is full (more may follow), else null.
  Expected<nlohmann::json> Events(const std::string& id, int64_t after, int64_t limit);
  // The members at positions after+1 .. after+limit of job `id`'s current population(s) (members counted
  // in order, first population first), with "members_total" and "next_after" (after+limit while more
  // follow, else null).
  Expected<nlohmann::json> Population(const std::string& id, int64_t after, int64_t limit);
  Expected<nlohmann::json> Best(const std::string& id);
  Expected<nlohmann::json> Pause(const std::string& id);
  Expected<nlohmann::json> Resume(const std::string& id);
  Expected<nlohmann::json> Cancel(const std::string& id);
  Expected<nlohmann::json> Extend(const std::string& id, const nlohmann::json& body);

  // Policies.
  Expected<nlohmann::json> ListPolicies(const ListQuery& query);  // {"policies": [...], "next_page_token"}
  Expected<nlohmann::json> GetPolicy(const std::string& id);
  Expected<nlohmann::json> ImportPolicy(const nlohmann::json& body);
  Expected<nlohmann::json> EvaluatePolicy(const std::string& id, const nlohmann::json& body);  // a job
  // What a trajectory of policy `id` under `query` simulates; a bad query field is a 422 naming it, an
  // episode of more than kMaxTrajectoryFrames frames a 422 on "fps".
  Expected<TrajectoryPlan> PlanTrajectory(const std::string& id, const TrajectoryQuery& query);
  // Starts simulating `plan` on the episode pool; its frames come out of the stream, and destroying
  // the stream ends the simulation.
  std::unique_ptr<FrameStream> StartTrajectory(TrajectoryPlan plan);
  // The held-out test of policy `id` with the body's {"seeds", "start_jitter_m"} over its job's test
  // block (the defaults for an imported policy), on the seeds optim::TestSeed(its job's seed, or 0, i):
  // `stored` is the reply {"policy_id", "test", "stored": true} when the policy's stored test is that
  // one. A bad field is a 422 naming it; the limits of a job apply (503, 507), as for a trajectory.
  Expected<PolicyTestRequest> PlanTest(const std::string& id, const nlohmann::json& body);
  // Computes the test of `request` from the calling thread (its episodes on the episode pool) and
  // stores it with the policy when the policy has none yet: the reply {"policy_id", "test", "stored"}.
  // A 503 when `stop` or the daemon's stop ended it.
  Expected<nlohmann::json> RunTest(const PolicyTestRequest& request, std::stop_token stop);

  // Experiments (service_experiments.cc; docs/experiments.md). The resource is {"id", "name", "base",
  // "vary", "arms", "runs", "state", "progress", "jobs", "summary", "created_at", "updated_at"}.
  Expected<nlohmann::json> CreateExperiment(const nlohmann::json& body);
  Expected<nlohmann::json> ListExperiments(const ListQuery& query);  // {"experiments": [...], ...}
  Expected<nlohmann::json> GetExperiment(const std::string& id);
  // The tidy CSV of table "runs" or "curves".
  Expected<std::string> ExperimentCsv(const std::string& id, const std::string& table);
  Expected<nlohmann::json> DeleteExperiment(const std::string& id);
  // Pauses, resumes or cancels (`verb`) every job of the experiment that can be; returns the resource.
  Expected<nlohmann::json> ExperimentAction(const std::string& id, const std::string& verb);

  // Operations.
  // Writes a consistent copy of the database to body.path (absolute, new, ending in .db, in the backup
  // folder --backup-dir or below it; see store::Store::Backup) and returns {"path", "size_bytes"}; a bad
  // path is a 422 naming "path", too little free space a 507 naming "path".
  Expected<nlohmann::json> Backup(const nlohmann::json& body);
  Expected<nlohmann::json> Health();
  std::string MetricsText();
  Metrics& metrics() { return metrics_; }

  // Live events (service_events.cc; GET /v1/events). A new reader of job and generation events for
  // `client` (its address), or a 503 when kMaxEventStreams already read, or kMaxEventStreamsPerClient
  // of that client.
  Expected<std::shared_ptr<EventSubscription>> SubscribeEvents(const std::string& client);
  // Publishes job `id` as it is now in the store (kind "job" or "generation"); "deleted" when it is
  // gone. Does nothing while no one reads. Called from the runner's threads.
  void PublishJobEvent(int64_t id, const char* kind);
  // Ends every stream (the daemon is stopping).
  void CloseEvents();

 private:
  // The limits of a request that creates jobs (--max-unfinished-jobs, --max-store-mib).
  store::Admission JobAdmission() const;

  // The per-step costs measured so far, by jobs::StepCostKey (forgotten all at once past kMaxStepCosts).
  static constexpr size_t kMaxStepCosts = 256;
  std::mutex step_costs_mutex_;
  std::map<std::string, jobs::StepCost> step_costs_;

  const DaemonOptions& options_;
  store::Store& store_;
  Runner& runner_;
  Metrics& metrics_;
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();  // uptime_s
  std::shared_ptr<EventBus> events_ =
      EventBus::Create(kMaxEventStreams, kMaxEventStreamsPerClient, kEventQueueCapacity);
};

}  // namespace server
