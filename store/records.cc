#include "store/records.h"

#include <array>
#include <utility>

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

std::string_view ToString(JobState state) {
  for (const auto& [value, name] : kStateNames) {
    if (value == state) return name;
  }
  STORE_DEMAND(false);
  return {};
}

std::string_view ToString(JobKind kind) {
  for (const auto& [value, name] : kKindNames) {
    if (value == kind) return name;
  }
  STORE_DEMAND(false);
  return {};
}

Result<JobState> ParseJobState(std::string_view name) {
  for (const auto& [value, known] : kStateNames) {
    if (known == name) return value;
  }
  return InvalidArgument("state",
                         "unknown job state \"" + std::string(name) +
                             "\" (queued, running, paused, interrupted, completed, failed, cancelled)");
}

Result<JobKind> ParseJobKind(std::string_view name) {
  for (const auto& [value, known] : kKindNames) {
    if (known == name) return value;
  }
  return InvalidArgument("kind", "unknown job kind \"" + std::string(name) + "\" (optimize, evaluate)");
}

void to_json(nlohmann::json& j, const JobProgress& progress) {
  j = nlohmann::json{{"generation", progress.generation},
                     {"evaluations", progress.evaluations},
                     {"reevaluations", progress.reevaluations},
                     {"test_evaluations", progress.test_evaluations},
                     {"best_fitness_m", OrNull(progress.best_fitness_m)},
                     {"eta_s", OrNull(progress.eta_s)}};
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
