#include "store/records.h"

#include <algorithm>
#include <array>
#include <utility>

#include "base/demand.h"
#include "store/store.h"

namespace store {
namespace {

constexpr std::array<std::pair<JobState, std::string_view>, 7> kStateNames = {{
    {JobState::kQueued, "queued"},
    {JobState::kRunning, "running"},
    {JobState::kPaused, "paused"},
    {JobState::kInterrupted, "interrupted"},
    {JobState::kCompleted, "completed"},
    {JobState::kFailed, "failed"},
    {JobState::kCancelled, "cancelled"},
}};

constexpr std::array<std::pair<JobKind, std::string_view>, 2> kKindNames = {{
    {JobKind::kOptimize, "optimize"},
    {JobKind::kEvaluate, "evaluate"},
}};

// An optional value as JSON: the value, or null.
template <class T>
nlohmann::json OrNull(const std::optional<T>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

}  // namespace

std::string FormatId(int64_t id) { return std::to_string(id); }

std::vector<std::string> JobStateNames() {
  std::vector<std::string> names;
  for (const auto& [_, name] : kStateNames) names.emplace_back(name);
  return names;
}

const std::vector<JobEventRule>& JobEventRules() {
  using S = JobState;
  using E = JobEvent;
  static const auto* rules = new std::vector<JobEventRule>{
      {E::kStart, "start", "a job thread takes a queued job", {S::kQueued}, S::kRunning},
      {E::kResumeRun,
       "resume from its checkpoint",
       "a job thread takes an interrupted job, from its last committed generation",
       {S::kInterrupted},
       S::kRunning},
      {E::kCommit,
       "commit",
       "a generation (or a chunk of an evaluation job) is committed",
       {S::kRunning},
       S::kRunning,
       true},
      {E::kComplete,
       "complete",
       "the budget is spent or the algorithm has nothing more to ask (the held-out test stored with it), "
       "or every episode of an evaluation job is done",
       {S::kRunning},
       S::kCompleted},
      {E::kFail,
       "fail",
       "an error the job cannot resume from (the reason in `error`)",
       {S::kRunning, S::kQueued, S::kInterrupted},
       S::kFailed},
      {E::kInterrupt,
       "interrupt",
       "found running at start-up, a store write failed, or an MPI rank holding its work went silent",
       {S::kRunning},
       S::kInterrupted},
      {E::kPause,
       "pause",
       "`POST /v1/jobs/{id}/pause`",
       {S::kQueued, S::kRunning, S::kInterrupted},
       S::kPaused},
      {E::kResume,
       "resume",
       "`POST /v1/jobs/{id}/resume`: back to the queue",
       {S::kPaused, S::kInterrupted},
       S::kQueued},
      {E::kCancel,
       "cancel",
       "`POST /v1/jobs/{id}/cancel`",
       {S::kQueued, S::kRunning, S::kPaused, S::kInterrupted},
       S::kCancelled},
      {E::kExtend,
       "extend",
       "`POST /v1/jobs/{id}/extend`: a larger budget",
       {S::kQueued, S::kRunning, S::kPaused, S::kInterrupted},
       S::kQueued,
       true},
      {E::kExtendCompleted,
       "extend",
       "`POST /v1/jobs/{id}/extend` of a completed job: it runs again",
       {S::kCompleted},
       S::kQueued},
  };
  return *rules;
}

const JobEventRule& RuleOf(JobEvent event) {
  const auto& rules = JobEventRules();
  const size_t i = static_cast<size_t>(event);
  BASE_DEMAND(i < rules.size() && rules[i].event == event);
  return rules[i];
}

bool Allows(JobEvent event, JobState state) {
  return std::ranges::find(RuleOf(event).from, state) != RuleOf(event).from.end();
}

std::string_view ToString(JobState state) {
  for (const auto& [value, name] : kStateNames) {
    if (value == state) return name;
  }
  BASE_DEMAND(false);
  return {};
}

std::string_view ToString(JobKind kind) {
  for (const auto& [value, name] : kKindNames) {
    if (value == kind) return name;
  }
  BASE_DEMAND(false);
  return {};
}

Result<JobState> ParseJobState(std::string_view name) {
  for (const auto& [value, known] : kStateNames) {
    if (known == name) return value;
  }
  return InvalidField("state", "unknown job state \"" + std::string(name) +
                                   "\" (queued, running, paused, interrupted, completed, failed, cancelled)");
}

Result<JobKind> ParseJobKind(std::string_view name) {
  for (const auto& [value, known] : kKindNames) {
    if (known == name) return value;
  }
  return InvalidField("kind", "unknown job kind \"" + std::string(name) + "\" (optimize, evaluate)");
}

void to_json(nlohmann::json& j, const JobProgress& progress) {
  j = nlohmann::json{{"generation", progress.generation},
                     {"evaluations", progress.evaluations},
                     {"reevaluations", progress.reevaluations},
                     {"test_evaluations", progress.test_evaluations},
                     {"best_fitness_m", OrNull(progress.best_fitness_m)},
                     {"eta_s", OrNull(progress.eta_s)}};
}

double BudgetFraction(int64_t generation, int64_t evaluations, std::optional<double> generations,
                      std::optional<double> evaluations_limit) {
  double fraction = 0.0;
  if (generations && *generations > 0)
    fraction = std::max(fraction, static_cast<double>(generation) / *generations);
  if (evaluations_limit && *evaluations_limit > 0) {
    fraction = std::max(fraction, static_cast<double>(evaluations) / *evaluations_limit);
  }
  return std::clamp(fraction, 0.0, 1.0);
}

double ProgressFraction(const JobRecord& job) {
  if (job.state == JobState::kCompleted) return 1.0;
  const auto limit = [&](const char* key) -> std::optional<double> {
    const auto budget = job.spec.find("budget");
    if (budget == job.spec.end() || !budget->is_object()) return std::nullopt;
    const auto value = budget->find(key);
    if (value == budget->end() || !value->is_number()) return std::nullopt;
    return value->get<double>();
  };
  return BudgetFraction(job.progress.generation, job.progress.evaluations, limit("generations"),
                        limit("evaluations"));
}

void to_json(nlohmann::json& j, const JobRecord& job) {
  j = nlohmann::json{{"id", FormatId(job.id)},
                     {"name", job.name},
                     {"kind", ToString(job.kind)},
                     {"state", ToString(job.state)},
                     {"spec", job.spec},
                     {"progress", job.progress},
                     {"created_at", job.created_at},
                     {"updated_at", job.updated_at},
                     {"heartbeat_at", OrNull(job.heartbeat_at)},
                     {"error", OrNull(job.error)}};
  // An ETA means something only while the job runs; a finished, paused or queued job shows none.
  if (job.state != JobState::kRunning) j["progress"]["eta_s"] = nullptr;
  j["progress"]["fraction"] = ProgressFraction(job);
}

void to_json(nlohmann::json& j, const PolicyRecord& policy) {
  // The policy body ("cables", "genome", ...) with the record's fields beside it.
  j = policy.policy.is_object() ? policy.policy : nlohmann::json::object();
  j["id"] = FormatId(policy.id);
  j["fitness_m"] = OrNull(policy.fitness_m);
  j["job_id"] = policy.job_id ? nlohmann::json(FormatId(*policy.job_id)) : nlohmann::json(nullptr);
  j["generation"] = OrNull(policy.generation);
  j["condition"] = policy.condition;
  j["robot"] = policy.robot;
  j["episode"] = policy.episode;
  j["created_at"] = policy.created_at;
  j["updated_at"] = policy.updated_at;
}

void to_json(nlohmann::json& j, const EventRecord& event) {
  j = nlohmann::json{{"id", FormatId(event.id)},
                     {"job_id", FormatId(event.job_id)},
                     {"at", event.at},
                     {"kind", event.kind},
                     {"message", event.message}};
}

void to_json(nlohmann::json& j, const ExperimentRecord& experiment) {
  nlohmann::json jobs = nlohmann::json::array();
  for (const ExperimentJob& job : experiment.jobs) {
    jobs.push_back(
        {{"arm_index", job.arm_index}, {"arm", job.arm}, {"run", job.run}, {"job_id", FormatId(job.job_id)}});
  }
  j = nlohmann::json{{"id", FormatId(experiment.id)},
                     {"name", experiment.name},
                     {"base", experiment.base},
                     {"vary", experiment.vary},
                     {"runs", experiment.runs},
                     {"jobs", std::move(jobs)},
                     {"created_at", experiment.created_at},
                     {"updated_at", experiment.updated_at}};
}

}  // namespace store
