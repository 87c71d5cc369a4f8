#include "store/records.h"

#include <algorithm>
#include <array>
#include <limits>
#include <utility>

#include "base/demand.h"
#include "store/store.h"

namespace store {
namespace {

// Largest id ParseId accepts: 18 digits keep every id below 2^63 (about 9.2e18).
constexpr size_t kMaxIdDigits = 18;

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

// Any length of a record's text.
constexpr size_t kAnyLength = base::Fields<EventRecord>::kUnbounded;

// Declares the id `member` of a record as the API shows it: a decimal string (FormatId; read with
// ParseId).
template <class S>
void AddId(base::Fields<S>& fields, const char* name, int64_t S::*member, const char* doc) {
  fields.Custom(
      name, "string", "a positive decimal integer", {{"type", "string"}, {"pattern", "^[1-9][0-9]*$"}},
      [member](const nlohmann::json& v, const std::string& path, S& out, base::FieldErrors& e) {
        if (!v.is_string()) return e.Add(path, "must be a string of decimal digits");
        auto id = ParseId(v.get<std::string>());
        if (!id) return e.Add(path, id.error().message);
        out.*member = *id;
      },
      [member](const S& s) { return nlohmann::json(FormatId(s.*member)); }, "", doc);
}

// Declares the timestamp `member` of a record: UTC ISO 8601 with milliseconds ("2024-05-01T12:34:56.789Z").
template <class S>
void AddTimestamp(base::Fields<S>& fields, const char* name, std::string S::*member, const char* doc) {
  fields.Custom(
      name, "string", "UTC ISO 8601", {{"type", "string"}, {"format", "date-time"}},
      [member](const nlohmann::json& v, const std::string& path, S& out, base::FieldErrors& e) {
        if (!v.is_string()) return e.Add(path, "must be a string");
        out.*member = v.get<std::string>();
      },
      [member](const S& s) { return nlohmann::json(s.*member); }, "", doc);
}

// The (value, name) pairs of a name table as Fields::Enum takes them.
template <class E, size_t N>
std::vector<std::pair<std::string, E>> EnumValues(
    const std::array<std::pair<E, std::string_view>, N>& names) {
  std::vector<std::pair<std::string, E>> values;
  for (const auto& [value, name] : names) values.emplace_back(std::string(name), value);
  return values;
}

}  // namespace

std::string FormatId(int64_t id) { return std::to_string(id); }

Result<int64_t> ParseId(std::string_view text) {
  if (text.empty() || text.size() > kMaxIdDigits) {
    return InvalidId("id", "an id is 1 to 18 decimal digits");
  }
  int64_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return InvalidId("id", "an id is 1 to 18 decimal digits");
    value = value * 10 + (c - '0');
  }
  if (text[0] == '0') return InvalidId("id", "an id has no leading zero and is at least 1");
  return value;
}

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

const base::Fields<JobProgress>& JobProgressFields() {
  constexpr double kBig = std::numeric_limits<double>::max();
  constexpr int64_t kMaxCount = std::numeric_limits<int64_t>::max();
  static const base::Fields<JobProgress> fields = [] {
    base::Fields<JobProgress> f("How far a job is.");
    f.Integer("generation", &JobProgress::generation, 0, kMaxCount, "", "generations committed")
        .Integer("evaluations", &JobProgress::evaluations, 0, kMaxCount, "",
                 "episodes evaluated for selection")
        .Integer("reevaluations", &JobProgress::reevaluations, 0, kMaxCount, "",
                 "episodes spent re-evaluating survivors and the best")
        .Integer("test_evaluations", &JobProgress::test_evaluations, 0, kMaxCount, "",
                 "episodes spent on the held-out test of the best (not charged to the budget)")
        .OptionalNumber("best_fitness_m", &JobProgress::best_fitness_m, -kBig, kBig, "m",
                        "the best fitness so far, null before the first generation")
        .OptionalNumber("eta_s", &JobProgress::eta_s, 0, kBig, "s",
                        "estimated seconds to the end of the budget; null unless running");
    return f;
  }();
  return fields;
}

const base::Fields<ShownProgress>& ProgressFields() {
  static const base::Fields<ShownProgress> fields = [] {
    base::Fields<ShownProgress> f(JobProgressFields().description());
    f.Embed(&ShownProgress::progress, JobProgressFields())
        .Number("fraction", &ShownProgress::fraction, 0, 1, "",
                "the fraction of its budget done, in [0, 1] (store::ProgressFraction): 1 once completed; the "
                "larger of generation / budget.generations and evaluations / budget.evaluations; 0 for an "
                "evaluation job until it completes");
    return f;
  }();
  return fields;
}

const base::Fields<EventRecord>& EventFields() {
  static const base::Fields<EventRecord> fields = [] {
    base::Fields<EventRecord> f("One line of a job's event log.");
    AddId(f, "id", &EventRecord::id, "the event (ids grow over the whole database)");
    AddId(f, "job_id", &EventRecord::job_id, "its job");
    f.String("at", &EventRecord::at, kAnyLength, "when (UTC, ISO 8601)")
        .String("kind", &EventRecord::kind, kAnyLength,
                "state (the creation and every state change, with its reason) or extend (a budget extension)")
        .String("message", &EventRecord::message, kAnyLength,
                "what happened, e.g. \"queued -> running: started\"");
    return f;
  }();
  return fields;
}

void to_json(nlohmann::json& j, const JobProgress& progress) { j = JobProgressFields().Write(progress); }

ShownProgress ShowProgress(const JobRecord& job) {
  ShownProgress shown{job.progress, ProgressFraction(job)};
  if (job.state != JobState::kRunning) shown.progress.eta_s.reset();
  return shown;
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

const base::Fields<JobRecord>& JobFields() {
  static const base::Fields<JobRecord> fields = [] {
    base::Fields<JobRecord> f("A job: its spec with every default filled in, its state and progress.");
    AddId(f, "id", &JobRecord::id, "the job id");
    f.String("name", &JobRecord::name, kAnyLength, "the spec's name")
        .Enum("kind", &JobRecord::kind, EnumValues(kKindNames), "optimisation or evaluation job")
        .Enum("state", &JobRecord::state, EnumValues(kStateNames), "the job's state")
        .Custom(
            "spec", "object", "", {{"type", "object"}},
            [](const nlohmann::json& v, const std::string& path, JobRecord& out, base::FieldErrors& e) {
              if (!v.is_object()) return e.Add(path, "must be an object");
              out.spec = v;
            },
            [](const JobRecord& job) { return job.spec; }, "", "the spec with every default filled in")
        .Custom(
            "progress", "object", "", ProgressFields().RecordSchema(),
            [](const nlohmann::json& v, const std::string& path, JobRecord& out, base::FieldErrors& e) {
              out.progress = ProgressFields().Read(v, path, e).progress;
            },
            [](const JobRecord& job) { return ProgressFields().Write(ShowProgress(job)); }, "",
            "how far it is (ShowProgress)");
    AddTimestamp(f, "created_at", &JobRecord::created_at, "when the job was submitted (UTC)");
    AddTimestamp(f, "updated_at", &JobRecord::updated_at, "its last state or progress change (UTC)");
    f.OptionalString("heartbeat_at", &JobRecord::heartbeat_at, kAnyLength,
                     "when the job last showed it is alive: set when it starts running, at every commit and "
                     "every 15 s between commits while it runs")
        .OptionalString("error", &JobRecord::error, kAnyLength, "why a failed or interrupted job stopped");
    return f;
  }();
  return fields;
}

void to_json(nlohmann::json& j, const JobRecord& job) { j = JobFields().Write(job); }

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

void to_json(nlohmann::json& j, const EventRecord& event) { j = EventFields().Write(event); }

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
