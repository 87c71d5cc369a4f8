#include "server/service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "jobs/evaluation_job.h"
#include "jobs/job.h"
#include "jobs/spec.h"
#include "jobs/task.h"
#include "optim/evaluator.h"
#include "optim/stats.h"
#include "server/runner.h"
#include "server/service_internal.h"
#include "sim/evaluate.h"
#include "sim/policy.h"
#include "store/store.h"

namespace server {

Expected<int64_t> ParsePathId(const std::string& text, const std::string& what) {
  auto id = store::ParseId(text);
  if (!id) return NotFound("No " + what + " with id '" + text.substr(0, 40) + "'.");
  return *id;
}

namespace {

// A stored policy in today's terms: its robot, condition and episode as sim::UpgradeStoredBlocks gives
// them, so that a policy stored before a field existed re-evaluates as it was trained, and says so when
// read (and exported).
void UpgradeStoredPolicy(store::PolicyRecord& policy) {
  nlohmann::json blocks = {{"robot", std::move(policy.robot)},
                           {"condition", std::move(policy.condition)},
                           {"episode", std::move(policy.episode)}};
  sim::UpgradeStoredBlocks(blocks);
  policy.robot = std::move(blocks["robot"]);
  policy.condition = std::move(blocks["condition"]);
  policy.episode = std::move(blocks["episode"]);
}

// Comma-separated state names ("running,queued") for GET /v1/jobs?status=.
Expected<std::vector<store::JobState>> ParseStates(const std::string& text) {
  std::vector<store::JobState> states;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string name =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    auto state = store::ParseJobState(name);
    if (!state) {
      return InvalidField("status",
                          "must be queued, running, paused, interrupted, completed, failed or cancelled");
    }
    states.push_back(*state);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return states;
}

// The overall summary of an evaluation job's results, over every episode (of every level): runs,
// distance mean and sample standard deviation (0 for one run), and the same of the task's fitness (a row
// stored before tasks existed measured the distance).
nlohmann::json Summary(const std::vector<store::EvaluationResult>& results) {
  if (results.empty()) return nullptr;
  std::vector<double> distances, fitnesses;
  for (const auto& r : results) {
    distances.push_back(r.evaluation.value("distance_m", 0.0));
    fitnesses.push_back(r.evaluation.value("fitness_m", distances.back()));
  }
  const optim::SampleSummary summary = optim::Summarize(distances);
  const optim::SampleSummary fitness = optim::Summarize(fitnesses);
  // distance_m and fitness_m as each level has them; the four flat figures are their names of release
  // 0.1, deprecated (docs/http.md, "One name per quantity").
  return {{"runs", results.size()},
          {"distance_m", jobs::SummaryJson(summary)},
          {"fitness_m", jobs::SummaryJson(fitness)},
          {"distance_mean_m", summary.mean},
          {"distance_sd_m", results.size() > 1 ? summary.sd : 0.0},
          {"fitness_mean_m", fitness.mean},
          {"fitness_sd_m", results.size() > 1 ? fitness.sd : 0.0}};
}

// The stored spec of an evaluation job, or none when the row cannot be read (a damaged row throws in
// the decoder: the job then fails when it runs, and its resource must still read).
std::optional<jobs::EvaluationSpec> StoredEvaluationSpec(const nlohmann::json& stored) {
  try {
    auto spec = jobs::EvaluationSpecFromStored(stored);
    if (spec) return std::move(spec).value();
  } catch (const std::exception& e) {
    spdlog::warn("an evaluation job's stored spec cannot be read: {}", e.what());
  }
  return std::nullopt;
}

// How long DELETE waits for the thread of a job that was just paused or cancelled to end.
constexpr int kRunEndWait_ms = 1000;

}  // namespace

Service::Service(const DaemonOptions& options, store::Store& store, Runner& runner, Metrics& metrics)
    : options_(options), store_(store), runner_(runner), metrics_(metrics) {
  // Start-up: what backups killed mid-copy left in the backup folder (docs/store.md).
  auto removed = store::RemoveStaleBackupFiles(BackupFolder(options_));
  if (!removed) {
    spdlog::warn("cannot clean the backup folder: {}", removed.error().message);
  } else {
    for (const std::string& name : *removed) spdlog::info("removed {} left by an interrupted backup", name);
  }
}

store::Admission Service::JobAdmission() const {
  return {options_.max_unfinished_jobs, options_.max_store_mib << 20};
}

// ---- jobs -----------------------------------------------------------------------------------------

Expected<nlohmann::json> Service::CreateJob(const nlohmann::json& body) {
  auto spec = jobs::ParseJobSpec(body);
  if (!spec) return ProblemOf(spec.error());

  // Stored with the admission limits checked in the same transaction (STYLE §5: refuse rather than
  // grow without bound).
  store::NewJob job;
  job.kind = store::JobKind::kOptimize;
  job.name = spec->name;
  job.spec = ToJson(*spec);
  auto created = store_.CreateJob(job, JobAdmission());
  if (!created) return ProblemOf(created.error(), "job");
  spdlog::info("job {}: created -> queued ({})", created->id, spec->algorithm.name);
  runner_.Notify(created->id);
  return nlohmann::json(*created);
}

Expected<nlohmann::json> Service::EstimateJob(const nlohmann::json& body) {
  auto spec = jobs::ParseJobSpec(body);
  if (!spec) return ProblemOf(spec.error());
  auto episodes = jobs::CountJobEpisodes(*spec);
  if (!episodes) return ProblemOf(episodes.error());

  // The per-step cost of the spec's set-up: measured once, on this thread.
  const std::string key = jobs::StepCostKey(*spec);
  std::optional<jobs::StepCost> cost;
  {
    std::lock_guard lock(step_costs_mutex_);
    if (auto found = step_costs_.find(key); found != step_costs_.end()) cost = found->second;
  }
  if (!cost) {
    cost = jobs::MeasureStepCost(*spec);
    std::lock_guard lock(step_costs_mutex_);
    if (step_costs_.size() >= kMaxStepCosts) step_costs_.clear();
    step_costs_.emplace(key, *cost);
  }

  // The evaluation slots: the MPI evaluators', else --threads (0: every core, as the episode pool counts).
  const int slots = options_.remote ? options_.remote->slots() : optim::PoolSize(options_.threads);
  const int ranks = options_.remote ? options_.remote->ranks() : 1;
  const jobs::JobEstimate estimate = jobs::EstimateJob(*spec, *episodes, *cost, slots, ranks);
  return nlohmann::json{
      {"dry_run", true}, {"spec", ToJson(*spec)}, {"estimate", jobs::JobEstimateFields().Write(estimate)}};
}

Expected<nlohmann::json> Service::ListJobs(const ListQuery& query) {
  store::JobQuery q;
  if (query.status) {
    BASE_TRY(states, ParseStates(*query.status));
    q.states = *states;
  }
  q.limit = query.limit;
  q.page_token = query.page_token.value_or("");
  q.labels = {query.name, query.tags, query.attrs};
  auto page = store_.ListJobs(q);
  if (!page) return ProblemOf(page.error(), "job");
  nlohmann::json jobs = nlohmann::json::array();
  for (const auto& job : page->items) jobs.push_back(job);
  return nlohmann::json{
      {"jobs", jobs},
      {"next_page_token",
       page->next_page_token.empty() ? nlohmann::json(nullptr) : nlohmann::json(page->next_page_token)}};
}

Expected<nlohmann::json> Service::GetJob(const std::string& id_text) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto job = store_.GetJob(*id);
  if (!job) return ProblemOf(job.error(), "job");
  nlohmann::json resource = *job;
  if (job->kind == store::JobKind::kOptimize) {
    // The held-out test of its best (null until the job completed with one).
    auto best = store_.BestPolicy(*id);
    if (!best) return ProblemOf(best.error(), "job");
    resource["best_test"] =
        best->has_value() && (*best)->policy.contains("test") ? (*best)->policy.at("test") : nlohmann::json();
  }
  if (job->kind == store::JobKind::kEvaluate) {
    auto results = store_.ListEvaluationResults(*id);
    if (!results) return ProblemOf(results.error(), "job");
    const std::optional<jobs::EvaluationSpec> spec = StoredEvaluationSpec(job->spec);
    // The per-seed rows (each with its level) and the summary of each level.
    nlohmann::json evaluations = nlohmann::json::array();
    for (const auto& r : *results) {
      evaluations.push_back(r.evaluation);
      if (spec) evaluations.back()["level"] = static_cast<size_t>(r.idx) / spec->seeds.size();
    }
    resource["results"] = evaluations;
    resource["summary"] = Summary(*results);
    resource["levels"] = spec ? jobs::EvaluationLevelSummaries(*spec, *results) : nlohmann::json();
  }
  return resource;
}

Expected<std::string> Service::EvaluationResultsCsv(const std::string& id_text) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto job = store_.GetJob(*id);
  if (!job) return ProblemOf(job.error(), "job");
  if (job->kind != store::JobKind::kEvaluate) {
    return InvalidField("format",
                        "csv is for evaluation jobs (an optimisation job's rows: /history?format=csv)");
  }
  auto results = store_.ListEvaluationResults(*id);
  if (!results) return ProblemOf(results.error(), "job");
  const std::optional<jobs::EvaluationSpec> spec = StoredEvaluationSpec(job->spec);
  if (!spec) return Internal();
  return jobs::EvaluationCsv(*spec, *results);
}

Expected<nlohmann::json> Service::DeleteJob(const std::string& id_text) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto job = store_.GetJob(*id);
  if (!job) return ProblemOf(job.error(), "job");
  if (job->state == store::JobState::kRunning) {
    return Conflict("The job is running; pause or cancel it first.");
  }
  // A job paused or cancelled a moment ago may still have its thread ending (it leaves within
  // milliseconds of the request): wait for it rather than refuse.
  if (!runner_.WaitUntilInactive(*id, kRunEndWait_ms)) {
    return Conflict("The job is " + std::string(store::ToString(job->state)) +
                    " but its run has not ended yet; try again.");
  }
  auto deleted = store_.DeleteJob(*id);
  if (!deleted) return ProblemOf(deleted.error(), "job");
  spdlog::info("job {}: deleted", *id);
  runner_.Notify(*id);
  return nlohmann::json{{"id", store::FormatId(*id)}, {"deleted", true}};
}

Expected<std::vector<base::GenerationStats>> Service::History(const std::string& id_text, int64_t after,
                                                              int64_t limit) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto rows = store_.ListGenerations(*id, std::max<int64_t>(after, 0), limit);
  if (!rows) return ProblemOf(rows.error(), "job");
  return std::move(rows).value();
}

Expected<Service::HistoryStart> Service::StartHistory(const std::string& id_text, int64_t after,
                                                      int64_t limit) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto job = store_.GetJob(*id);
  if (!job) return ProblemOf(job.error(), "job");
  HistoryStart start;
  if (job->kind == store::JobKind::kOptimize) {
    auto spec = jobs::JobSpecFromStored(job->spec);
    if (!spec) return Internal();
    start.froude_per_m2 = sim::FroudePerSquareMetre(spec->robot, spec->episode);
  }
  auto rows = store_.ListGenerations(*id, std::max<int64_t>(after, 0), limit);
  if (!rows) return ProblemOf(rows.error(), "job");
  start.rows = std::move(rows).value();
  return start;
}

Expected<nlohmann::json> Service::Events(const std::string& id_text, int64_t after, int64_t limit) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto events = store_.ListEvents(*id, after, limit);
  if (!events) return ProblemOf(events.error(), "job");
  nlohmann::json next_after = nullptr;
  if (std::cmp_equal(events->size(), limit)) next_after = store::FormatId(events->back().id);
  return nlohmann::json{{"job_id", store::FormatId(*id)}, {"events", *events}, {"next_after", next_after}};
}

Expected<nlohmann::json> Service::Population(const std::string& id_text, int64_t after, int64_t limit) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto job = store_.GetJob(*id);
  if (!job) return ProblemOf(job.error(), "job");
  if (job->kind != store::JobKind::kOptimize) return NotFound("An evaluation job has no population.");
  auto checkpoint = store_.LatestCheckpoint(*id);
  if (!checkpoint) return ProblemOf(checkpoint.error(), "job");
  if (!checkpoint->has_value()) {
    return nlohmann::json{{"job_id", store::FormatId(*id)},
                          {"generation", 0},
                          {"populations", nlohmann::json::array()},
                          {"members_total", 0},
                          {"next_after", nullptr}};
  }
  auto evaluations = store_.ListEvaluations(*id, 0, (*checkpoint)->generation);
  if (!evaluations) return ProblemOf(evaluations.error(), "job");
  nlohmann::json population =
      jobs::PopulationFromCheckpoint((*checkpoint)->state, *evaluations, {after, limit});
  population["job_id"] = store::FormatId(*id);
  population["generation"] = (*checkpoint)->generation;
  const int64_t total = population.value("members_total", int64_t{0});
  population["next_after"] = after + limit < total ? nlohmann::json(after + limit) : nlohmann::json(nullptr);
  return population;
}

Expected<nlohmann::json> Service::Best(const std::string& id_text) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto best = store_.BestPolicy(*id);
  if (!best) return ProblemOf(best.error(), "job");
  if (!best->has_value()) return NotFound("The job has no best policy yet.");
  return nlohmann::json(**best);
}

namespace {

// One API state change through the store's compare-and-set, logged.
Expected<nlohmann::json> Transition(store::Store& store, Runner& runner, const std::string& id_text,
                                    store::JobEvent event) {
  BASE_TRY(id, ParsePathId(id_text, "job"));
  auto before = store.GetJob(*id);
  if (!before) return ProblemOf(before.error(), "job");
  const std::string verb(store::RuleOf(event).name);
  const auto transition = store::JobTransition::Of(event, verb + " requested");
  const store::JobState to = transition.to;
  auto after = store.TransitionJob(*id, transition);
  if (!after) {
    if (after.error().code == base::ErrorCode::kConflict) {
      // The compare-and-set lost: name the state the job is in now (another request may have changed
      // it since `before` was read).
      auto now = store.GetJob(*id);
      if (!now) return ProblemOf(now.error(), "job");
      return Conflict("Cannot " + verb + " a job that is " + std::string(store::ToString(now->state)) + ".");
    }
    return ProblemOf(after.error(), "job");
  }
  spdlog::info("job {}: {} -> {} ({})", *id, store::ToString(before->state), store::ToString(to), verb);
  runner.Notify(*id);
  return nlohmann::json(*after);
}

}  // namespace

Expected<nlohmann::json> Service::Pause(const std::string& id) {
  return Transition(store_, runner_, id, store::JobEvent::kPause);
}

Expected<nlohmann::json> Service::Resume(const std::string& id) {
  // Paused by request, or interrupted (by a store fault, or found running at start-up).
  return Transition(store_, runner_, id, store::JobEvent::kResume);
}

Expected<nlohmann::json> Service::Cancel(const std::string& id) {
  return Transition(store_, runner_, id, store::JobEvent::kCancel);
}

Expected<nlohmann::json> Service::Extend(const std::string& id_text, const nlohmann::json& body) {
  using S = store::JobState;
  BASE_TRY(id, ParsePathId(id_text, "job"));

  auto request = jobs::ParseExtendRequest(body);
  if (!request) return ProblemOf(request.error());

  // The new budget is computed from the job as read inside the write transaction (one read-modify-write:
  // concurrent extends each add their amount). Refusals are store errors that ProblemOf turns into
  // the same 409s and 422s.
  const std::string field = body.contains("generations") ? "generations" : "evaluations";
  const std::string message = "extend " + body.dump();
  S extended_from = S::kQueued;
  std::optional<base::Error> refusal;  // a refusal found inside the transaction (it rolls back)
  auto change = [&](const store::JobRecord& job) -> base::Result<store::SpecUpdate> {
    if (job.kind != store::JobKind::kOptimize) {
      return store::Conflict("kind", "An evaluation job cannot be extended.");
    }
    const S state = job.state;
    const store::JobEvent event =
        state == S::kCompleted ? store::JobEvent::kExtendCompleted : store::JobEvent::kExtend;
    if (!store::Allows(event, state)) {
      return store::Conflict("state",
                             "Cannot extend a job that is " + std::string(store::ToString(state)) + ".");
    }

    // Add to each given budget key (a key without a limit yet counts from the job's progress).
    nlohmann::json spec = jobs::UpgradeStoredSpec(job.spec);
    nlohmann::json budget = spec.value("budget", nlohmann::json::object());
    const auto add = [&](const char* key, std::optional<int64_t> amount, int64_t done) {
      if (!amount) return;
      const int64_t current =
          budget.contains(key) && budget.at(key).is_number_integer() ? budget.at(key).get<int64_t>() : done;
      budget[key] = std::max(current, done) + *amount;
    };
    add("generations", request->generations, job.progress.generation);
    add("evaluations", request->evaluations, job.progress.evaluations);
    auto extended = optim::BudgetFromJson(budget);
    if (!extended) return store::InvalidField(extended.error().field, extended.error().message);
    // The extended job stays within the physics steps of a job.
    auto stored = jobs::JobSpecFromStored(job.spec);
    if (!stored)
      return base::Error{base::ErrorCode::kInternal, "", "job " + id_text + ": stored spec invalid"};
    if (auto error = jobs::CheckJobSteps(stored->algorithm, stored->objective.repeats, *extended,
                                         stored->episode, stored->policy.kind)) {
      return store::InvalidField(field, error->message);
    }
    // A budget the job can use: not one its algorithm never reaches, nor one of a job that ended by itself.
    refusal = jobs::CheckExtension(stored->algorithm, stored->objective.repeats, stored->budget, *extended,
                                   job.progress.generation, job.progress.evaluations, state == S::kCompleted);
    if (refusal) return store::Conflict("budget", refusal->message);
    spec["budget"] = optim::ToJson(*extended);

    store::SpecUpdate update;
    update.spec = std::move(spec);
    if (!store::RuleOf(event).keeps_state) update.to = store::RuleOf(event).to;
    update.message = message;
    extended_from = state;
    return update;
  };
  auto updated = store_.UpdateJobSpec(*id, change);
  if (refusal) return ProblemOf(*refusal);
  if (!updated) return ProblemOf(updated.error(), "job");
  spdlog::info("job {}: extended by {}{}", *id, body.dump(),
               extended_from == S::kCompleted ? "; completed -> queued" : "");
  runner_.Notify(*id);
  return nlohmann::json(*updated);
}

// ---- policies -------------------------------------------------------------------------------------

Expected<nlohmann::json> Service::ListPolicies(const ListQuery& query) {
  store::PolicyQuery q;
  if (query.job_id) {
    auto id = store::ParseId(*query.job_id);
    if (!id) return InvalidField("job_id", "must be a job id");
    q.job_id = *id;
  }
  q.sort = query.sort == "-created_at" || query.sort == "created_at" ? store::PolicySort::kCreatedDesc
                                                                     : store::PolicySort::kFitnessDesc;
  q.limit = query.limit;
  q.page_token = query.page_token.value_or("");
  auto page = store_.ListPolicies(q);
  if (!page) return ProblemOf(page.error(), "policy");
  nlohmann::json policies = nlohmann::json::array();
  for (const auto& policy : page->items) policies.push_back(policy);
  return nlohmann::json{
      {"policies", policies},
      {"next_page_token",
       page->next_page_token.empty() ? nlohmann::json(nullptr) : nlohmann::json(page->next_page_token)}};
}

Expected<nlohmann::json> Service::GetPolicy(const std::string& id_text) {
  BASE_TRY(id, ParsePathId(id_text, "policy"));
  auto policy = store_.GetPolicy(*id);
  if (!policy) return ProblemOf(policy.error(), "policy");
  UpgradeStoredPolicy(*policy);
  return nlohmann::json(*policy);
}

Expected<nlohmann::json> Service::ImportPolicy(const nlohmann::json& body) {
  auto parsed = jobs::ParsePolicyImport(body);
  if (!parsed) return ProblemOf(parsed.error());
  store::NewPolicy policy;
  policy.policy = std::move(parsed->policy);
  policy.fitness_m = parsed->fitness_m;
  policy.robot = std::move(parsed->robot);
  policy.condition = std::move(parsed->condition);
  policy.episode = std::move(parsed->episode);

  auto stored = store_.ImportPolicy(policy);
  if (!stored) return ProblemOf(stored.error(), "policy");
  spdlog::info("policy {}: imported", stored->id);
  return nlohmann::json(*stored);
}

Expected<nlohmann::json> Service::EvaluatePolicy(const std::string& id_text, const nlohmann::json& body) {
  BASE_TRY(id, ParsePathId(id_text, "policy"));
  auto policy = store_.GetPolicy(*id);
  if (!policy) return ProblemOf(policy.error(), "policy");
  UpgradeStoredPolicy(*policy);
  nlohmann::json stored = policy->policy;
  stored["robot"] = policy->robot;
  stored["condition"] = policy->condition;
  stored["episode"] = policy->episode;
  auto spec = jobs::ParseEvaluationRequest(store::FormatId(*id), stored, body);
  if (!spec) return ProblemOf(spec.error());

  store::NewJob job;
  job.kind = store::JobKind::kEvaluate;
  job.name = "evaluate policy " + store::FormatId(*id);
  job.spec = ToJson(*spec);
  auto created = store_.CreateJob(job, JobAdmission());
  if (!created) return ProblemOf(created.error(), "job");
  spdlog::info("job {}: created -> queued (evaluate policy {} on {} seeds)", created->id, *id,
               spec->seeds.size());
  runner_.Notify(created->id);
  return nlohmann::json(*created);
}

Expected<TrajectoryPlan> Service::PlanTrajectory(const std::string& id_text, const TrajectoryQuery& query) {
  BASE_TRY(id, ParsePathId(id_text, "policy"));
  auto policy = store_.GetPolicy(*id);
  if (!policy) return ProblemOf(policy.error(), "policy");
  UpgradeStoredPolicy(*policy);

  // The policy's own robot, condition and episode unless the query overrides them.
  std::vector<FieldError> errors;
  TrajectoryPlan plan;
  plan.fps = query.fps;
  if (policy->robot.is_object()) {
    auto parsed = sim::RobotFromJson(policy->robot, "robot", base::Limits::kStored);
    if (!parsed) return Internal();
    plan.robot = *parsed;
  }
  const nlohmann::json condition_json =
      query.condition ? *query.condition
                      : (policy->condition.is_null() ? nlohmann::json::object() : policy->condition);
  auto condition = sim::ConditionFromJson(condition_json, "condition");
  if (!condition) errors.push_back({condition.error().field, condition.error().message});
  const nlohmann::json episode_json =
      query.episode ? *query.episode
                    : (policy->episode.is_null() ? nlohmann::json::object() : policy->episode);
  auto episode = sim::EpisodeFromJson(episode_json, "episode");
  if (!episode) errors.push_back({episode.error().field, episode.error().message});
  if (episode) {
    if (auto error = jobs::CheckEpisodeSteps(*episode, "episode")) errors.push_back(*error);
  }
  if (!errors.empty()) return Unprocessable(std::move(errors));
  plan.condition = *condition;
  plan.episode = *episode;

  // Bound the reply: at most kMaxTrajectoryFrames frames.
  const double frames = query.fps * (episode->settle_s + episode->duration_s);
  if (frames > static_cast<double>(kMaxTrajectoryFrames)) {
    return InvalidField("fps", "fps x (settle_s + duration_s) must be at most " +
                                   std::to_string(kMaxTrajectoryFrames) + " frames, got " +
                                   std::to_string(static_cast<int64_t>(frames)));
  }
  auto typed = sim::PolicyFromJson(policy->policy, plan.robot);
  if (!typed) return Internal();
  plan.policy = *typed;
  // The task it was trained for (none stored: distance), whose goal the episode has.
  if (const auto task = policy->policy.find("task"); task != policy->policy.end()) {
    base::FieldErrors task_errors(1, base::Limits::kStored);
    plan.task = base::TaskFields().Read(*task, "task", task_errors);
    if (!task_errors.empty()) return Internal();
  }
  // A trajectory is work on the episode pool as a job is: it counts against the same admission limits
  // (besides the heavy-request limit of the HTTP layer).
  if (auto admitted = store_.CheckAdmission(JobAdmission(), 1); !admitted) {
    return ProblemOf(admitted.error(), "job");
  }
  // The seed: the query's, else the one that scored the policy (a job's nominal best), else 0.
  if (query.seed) {
    plan.seed = *query.seed;
  } else if (policy->policy.contains("evaluation_seed") &&
             policy->policy.at("evaluation_seed").is_number_unsigned()) {
    plan.seed = policy->policy.at("evaluation_seed").get<uint64_t>();
  }
  return plan;
}

std::unique_ptr<FrameStream> Service::StartTrajectory(TrajectoryPlan plan) {
  return std::make_unique<FrameStream>(runner_, std::move(plan));
}

namespace {

// The reply of a held-out test.
nlohmann::json TestReply(int64_t policy_id, nlohmann::json test, bool stored) {
  return {{"policy_id", store::FormatId(policy_id)}, {"test", std::move(test)}, {"stored", stored}};
}

}  // namespace

Expected<PolicyTestRequest> Service::PlanTest(const std::string& id_text, const nlohmann::json& body) {
  BASE_TRY(id, ParsePathId(id_text, "policy"));
  if (!body.is_object()) return InvalidField("body", "must be an object");
  auto policy = store_.GetPolicy(*id);
  if (!policy) return ProblemOf(policy.error(), "policy");
  UpgradeStoredPolicy(*policy);

  // The defaults and the seeds' base: the policy's job's (its test block and seed), else TestSpec's and 0.
  jobs::TestSpec defaults;
  uint64_t base_seed = 0;
  if (policy->job_id) {
    auto job = store_.GetJob(*policy->job_id);
    if (!job) return ProblemOf(job.error(), "policy");
    auto spec = jobs::JobSpecFromStored(job->spec);
    if (!spec) return Internal();
    defaults = spec->test;
    base_seed = spec->seed;
  }
  base::FieldErrors errors;
  const jobs::TestSpec test = jobs::TestFields().Read(body, "", errors, defaults);
  if (!errors.empty()) return Unprocessable(errors.list());
  auto plan = jobs::PlanPolicyTest(*policy, base_seed, test);
  if (!plan) return ProblemOf(plan.error());

  PolicyTestRequest request;
  request.policy_id = *id;
  request.plan = std::move(plan).value();
  if (auto stored = jobs::StoredTest(*policy, request.plan)) {
    request.stored = TestReply(*id, *stored, true);
    return request;
  }
  // Work on the episode pool counts against the job limits, as a trajectory does.
  if (auto admitted = store_.CheckAdmission(JobAdmission(), 1); !admitted) {
    return ProblemOf(admitted.error(), "job");
  }
  return request;
}

Expected<nlohmann::json> Service::RunTest(const PolicyTestRequest& request, std::stop_token stop) {
  auto test = runner_.TestPolicy(request.plan, std::move(stop));
  if (!test) {
    if (test.error().code == base::ErrorCode::kCancelled) return Unavailable("The test was stopped.");
    spdlog::error("policy {}: the held-out test failed: {}", request.policy_id, test.error().message);
    return Internal();
  }
  // Stored only when the policy has no test yet and is still the one tested; else the reply is the
  // computation alone (the stored test stays).
  auto stored = store_.SetPolicyTest(request.policy_id, jobs::TestUpdate(request.plan, *test));
  if (!stored && stored.error().code != base::ErrorCode::kConflict) {
    spdlog::warn("policy {}: its held-out test could not be stored: {}", request.policy_id,
                 stored.error().message);
  }
  if (stored)
    spdlog::info("policy {}: held-out test on {} seeds stored", request.policy_id, request.plan.test.seeds);
  return TestReply(request.policy_id, std::move(test).value(), stored.ok());
}

// ---- operations -----------------------------------------------------------------------------------

Expected<nlohmann::json> Service::Backup(const nlohmann::json& body) {
  auto request = jobs::ParseBackupRequest(body);
  if (!request) return ProblemOf(request.error());

  auto backup = store_.Backup(request->path, {BackupFolder(options_), options_.backup_reserve_mib << 20});
  if (!backup) return ProblemOf(backup.error(), "backup");
  spdlog::info("backup written to {} ({} bytes)", backup->path, backup->size_bytes);
  return nlohmann::json{{"path", backup->path}, {"size_bytes", backup->size_bytes}};
}

OpenApiOptions Service::ApiOptions() const { return {!options_.token.empty(), TENSEGRITY_VERSION}; }

Expected<nlohmann::json> Service::Health() {
  // Degraded while job writes fail (disk full, I/O error, busy): reads still work, and the jobs hit
  // are interrupted, to be resumed once the disk recovers (docs/jobs.md).
  const double uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  nlohmann::json health = {{"status", "ok"},
                           {"version", TENSEGRITY_VERSION},
                           {"uptime_s", std::round(uptime_s * 1000) / 1000},
                           {"active_jobs", runner_.active()},
                           {"mpi_ranks", options_.remote ? options_.remote->ranks() : 1}};
  if (auto fault = runner_.StoreFault()) {
    health["status"] = "degraded";
    health["store"] = *fault;
  }
  // Degraded while the MPI watchdog finds an evaluator rank silent (docs/mpi.md): it gets no tasks, and
  // the jobs that waited on it are interrupted.
  if (options_.remote) {
    const std::vector<jobs::SilentRank> silent = options_.remote->SilentRanks();
    if (!silent.empty()) {
      health["status"] = "degraded";
      nlohmann::json ranks = nlohmann::json::array();
      std::string text;
      for (const jobs::SilentRank& rank : silent) {
        const double silent_s = std::round(rank.silent_s * 10) / 10;
        ranks.push_back({{"rank", rank.rank}, {"silent_s", silent_s}});
        text += (text.empty() ? "" : "; ") + std::string("rank ") + std::to_string(rank.rank) +
                " has answered nothing for " + base::ShortestNumber(silent_s) + " s";
      }
      health["mpi_silent_ranks"] = std::move(ranks);
      health["mpi"] =
          text + " (--mpi-watchdog-s " + base::ShortestNumber(options_.remote->watchdog_s()) +
          (silent.size() == 1 ? "): it gets no tasks, and the jobs that waited on it are interrupted"
                              : "): they get no tasks, and the jobs that waited on them are interrupted");
    }
  }
  return health;
}

std::string Service::MetricsText() {
  std::map<std::string, int64_t> by_state;
  auto counts = store_.CountJobsByState();
  if (counts) {
    for (const auto& [state, count] : *counts) by_state[std::string(store::ToString(state))] = count;
  } else {
    // The metrics stay available without the job counts (the store's fault shows in /healthz).
    spdlog::warn("metrics: cannot count the jobs: {}", counts.error().message);
  }
  return metrics_.Render(by_state, events_->subscribers(), {TENSEGRITY_VERSION, TENSEGRITY_COMMIT},
                         ReadProcessStats());
}

}  // namespace server
