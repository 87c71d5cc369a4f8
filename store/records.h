// Plain records read from and written to the store. JSON columns are carried as nlohmann::json; ids are
// SQLite integers (1 and up) that the API shows as decimal strings (FormatId, ParseId below).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/fields.h"
#include "base/history.h"
#include "store/error.h"

namespace store {

// Parses an id as the API shows it: 1 to 18 ASCII decimal digits, no leading zero (so "0" and "007"
// are refused and every id has one spelling). Anything else (signs, spaces, dots, slashes, "..",
// percent escapes, NUL, 19 digits) is "invalid_id" with field "id". The server validates every id from
// a path or query through this before it reaches SQL, and the CLI every id it is given before it asks.
Result<int64_t> ParseId(std::string_view text);

// The API spelling of an id: its decimal digits.
std::string FormatId(int64_t id);

// The life cycle of a job (DESIGN.md §10): queued -> running -> completed | failed | cancelled, plus
// paused (by request) and interrupted (stopped while running: found running at start-up, a store fault,
// a lost MPI rank). Its edges are the JobEvents below, each declared once in JobEventRules().
enum class JobState { kQueued, kRunning, kPaused, kInterrupted, kCompleted, kFailed, kCancelled };

// Why a job changes state. The service (requests), the runner (its work) and the store (whose
// Store::TransitionJob is a compare-and-set on a rule's `from`, and whose generation commits and spec
// updates accept only their rule's states) all take the states from the one table, JobEventRules(), which
// also says what each event is (docs/jobs.md prints it: `tensegrity spec --markdown life_cycle`).
enum class JobEvent {
  kStart,
  kResumeRun,
  kCommit,
  kComplete,
  kFail,
  kInterrupt,
  kPause,
  kResume,
  kCancel,
  kExtend,
  kExtendCompleted
};

// One edge set of the life cycle: `event` moves a job in any state of `from` to `to`, or leaves it where
// it is (`keeps_state`; `to` is then unused).
struct JobEventRule {
  JobEvent event;
  std::string_view name;  // for messages: "start", "pause", ...
  std::string_view what;  // one line for the docs
  std::vector<JobState> from;
  JobState to;
  bool keeps_state = false;
};

// The whole table, one row per JobEvent in declaration order.
const std::vector<JobEventRule>& JobEventRules();
// The row of `event`.
const JobEventRule& RuleOf(JobEvent event);
// Whether `event` may happen to a job in `state`.
bool Allows(JobEvent event, JobState state);

// What a job does: an optimisation run, or the evaluation of a stored policy on a set of seeds.
enum class JobKind { kOptimize, kEvaluate };

// The wire and column names of states and kinds: "queued", "running", ..., "optimize", "evaluate".
std::string_view ToString(JobState state);
std::string_view ToString(JobKind kind);

// Every state's wire name, in declaration order (the enum of the API's `state` and `?status=`).
std::vector<std::string> JobStateNames();

// Parses a wire name; "invalid_field" (field "state" or "kind") for anything else.
Result<JobState> ParseJobState(std::string_view name);
Result<JobKind> ParseJobKind(std::string_view name);

// A job's progress as GET /v1/jobs/{id} shows it. `generation` is the number of the last committed
// generation (0 before the first: generations are numbered from 1); `evaluations` counts evaluations
// committed so far (simulated episodes, repeats included, as the budget counts them); `reevaluations`
// counts the episodes spent re-evaluating candidates for the best under noise (not charged to the
// budget); `test_evaluations` counts the episodes spent on the held-out test of its reported best (not
// charged to the budget either); `best_fitness_m` is the best fitness so far (absent before the first
// generation);
// `eta_s` is the runner's estimate of the remaining wall time (absent when unknown).
struct JobProgress {
  int64_t generation = 0;
  int64_t evaluations = 0;
  int64_t reevaluations = 0;
  int64_t test_evaluations = 0;
  std::optional<double> best_fitness_m;
  std::optional<double> eta_s;
};

// The input of Store::CreateJob. `spec` is the job spec with defaults filled in (a JSON object).
struct NewJob {
  JobKind kind = JobKind::kOptimize;
  std::string name;
  nlohmann::json spec = nlohmann::json::object();
  JobState state = JobState::kQueued;
};

// One row of `jobs`. Timestamps are UTC ISO 8601 with milliseconds ("2024-05-01T12:34:56.789Z").
struct JobRecord {
  int64_t id = 0;
  JobKind kind = JobKind::kOptimize;
  std::string name;
  nlohmann::json spec;
  JobState state = JobState::kQueued;
  JobProgress progress;
  std::optional<std::string> heartbeat_at;  // the last commit or Store::Heartbeat while running
  std::optional<std::string> error;         // why the job failed, when it did
  std::string created_at;
  std::string updated_at;
};

// The fraction of its work job `job` has done, in [0, 1], as its resource's progress.fraction: 1 once
// completed; for an optimisation job the larger of generation / budget.generations and evaluations /
// budget.evaluations (the run ends at whichever limit it reaches first); 0 for an evaluation job until it
// completes (its episodes are counted in its results, not here).
double ProgressFraction(const JobRecord& job);
// The budget part of it, for a run at `generation` and `evaluations` under the given limits (each unset
// or not positive: no limit): the larger ratio, clamped to [0, 1].
double BudgetFraction(int64_t generation, int64_t evaluations, std::optional<double> generations,
                      std::optional<double> evaluations_limit);

// One line of a job's event log: its creation and state changes ("state", "queued -> running: started")
// and budget extensions ("extend").
struct EventRecord {
  int64_t id = 0;
  int64_t job_id = 0;
  std::string at;
  std::string kind;
  std::string message;
};

// A job's progress as its resource shows it (the API's Progress): the stored progress, its eta_s only
// while the job runs (an ETA means nothing for a finished, paused or queued job), and the fraction of
// its work done (ProgressFraction).
struct ShownProgress {
  JobProgress progress;
  double fraction = 0.0;  // [-]
};
// The progress that job `job` shows.
ShownProgress ShowProgress(const JobRecord& job);

// The records of the API declared once (base/fields.h), each giving its record's JSON (Write) and its
// OpenAPI schema (RecordSchema): the stored progress (JobProgress), the progress a job shows (the
// schema Progress: JobProgressFields and fraction), one event of a job's log (the schema Event) and the
// members of the job resource that the store knows (the schema Job, to which the service adds an
// evaluation job's results and an optimisation job's best_test). Ids are decimal strings (FormatId).
const base::Fields<JobProgress>& JobProgressFields();
const base::Fields<ShownProgress>& ProgressFields();
const base::Fields<EventRecord>& EventFields();
const base::Fields<JobRecord>& JobFields();

// The statistics of one generation: the history row of DESIGN.md §12 (base/history.h, with its JSON and
// CSV writers). `generation` counts from 1. A NaN fitness is stored as NULL and read back as NaN.
using base::GenerationStats;

// A checkpoint: the complete optimiser state (RNG included) after `generation`, as the optimiser's
// save() produced it, plus the version of that state's format. Stored compactly as MessagePack, which
// keeps every double bit for bit, infinities and NaN included, and carries binary values.
struct Checkpoint {
  int64_t schema_version = 1;
  nlohmann::json state;
};

// A stored checkpoint.
struct CheckpointRecord {
  int64_t job_id = 0;
  int64_t generation = 0;
  int64_t schema_version = 1;
  nlohmann::json state;
  std::string created_at;
};

// The input of a policy: `policy` is its body (a JSON object with "cables" and/or "genome", DESIGN.md
// §12); the rest describes where it came from. `generation` and `fitness_m` are absent for an import
// that does not state them; condition, robot and episode are JSON (null when not given).
struct NewPolicy {
  nlohmann::json policy = nlohmann::json::object();
  std::optional<double> fitness_m;
  std::optional<int64_t> generation;
  nlohmann::json condition;
  nlohmann::json robot;
  nlohmann::json episode;
};

// A held-out test result to store in a policy's body as its "test" (DESIGN.md §12): `test` is the block,
// `tested` the policy body it was computed for (without "test"; the write is a "conflict" when the
// stored body differs: the policy changed meanwhile), `episodes` the test episodes it took (added to
// its job's progress.test_evaluations when it is stored by the job's completion).
struct PolicyTestUpdate {
  nlohmann::json test;
  nlohmann::json tested;
  int64_t episodes = 0;
};

// One row of `policies`: the best policy of a job (job_id set, one row per job, updated in place so its
// id is stable) or an imported policy (job_id absent).
struct PolicyRecord {
  int64_t id = 0;
  std::optional<int64_t> job_id;
  std::optional<int64_t> generation;
  std::optional<double> fitness_m;
  nlohmann::json policy;
  nlohmann::json condition;
  nlohmann::json robot;
  nlohmann::json episode;
  std::string created_at;
  std::string updated_at;
};

// One evaluation of one generation (base/history.h), kept so that an NLopt job can replay its recorded
// prefix (DESIGN.md §9). `idx` is the evaluation's index within its generation (0 and up); `genome` is
// the normalised genome, stored as raw IEEE-754 doubles, so it reads back bit for bit; `score` is its
// fitness (m).
using base::EvaluationRecord;

// Everything one generation produces: the typed result the job runner builds (server::JobRun::Run) and
// Store::CommitGeneration writes as it is, in one transaction. `checkpoint` is normally present every
// generation (the runner resumes from the latest one); `best_policy` is present when the best policy
// improved in this generation; `evaluations` holds this generation's evaluations, each of generation
// stats.generation (needed for NLopt, which replays them, optional for the others). The job's progress
// becomes {stats.generation, stats.evaluations, stats.reevaluations, best_fitness_m (stats.best_so_far_m
// when absent), eta_s}.
struct GenerationCommit {
  GenerationStats stats;
  std::optional<Checkpoint> checkpoint;
  std::optional<NewPolicy> best_policy;
  std::vector<EvaluationRecord> evaluations;
  std::optional<double> best_fitness_m;
  std::optional<double> eta_s;
  // The states in which the job may take the commit; anything else is a "conflict" (a job cancelled or
  // paused while its generation ran does not take it).
  std::vector<JobState> allowed_states = RuleOf(JobEvent::kCommit).from;
};

// What Store::CommitGeneration did. `replayed` is true when the generation was already committed with
// the same statistics, so nothing was written; `best_policy_id` is the id of the job's best policy after
// the commit (absent when the job has none yet).
struct CommitOutcome {
  bool replayed = false;
  std::optional<int64_t> best_policy_id;
};

// One evaluation result of an evaluation job: `evaluation` is the §12 evaluation object of seed `seed`;
// `idx` orders the results (0 and up).
struct EvaluationResult {
  int64_t idx = 0;
  uint64_t seed = 0;
  nlohmann::json evaluation;
};

// One arm of a new experiment: `arm` describes it (e.g. {"algorithm.name": "ccea"}), `jobs` holds one
// job per run, in run order.
struct NewExperimentArm {
  nlohmann::json arm;
  std::vector<NewJob> jobs;
};

// The input of Store::CreateExperiment (POST /v1/experiments): the base job spec, the varied fields, the
// number of runs per arm, and the arms with their jobs (each arm has exactly `runs` jobs).
struct NewExperiment {
  std::string name;
  nlohmann::json labels = nlohmann::json::object();  // {"tags": [...], "user_attrs": {...}}
  nlohmann::json base = nlohmann::json::object();
  nlohmann::json vary = nlohmann::json::object();
  int64_t runs = 1;
  std::vector<NewExperimentArm> arms;
};

// One job of an experiment: its arm (index and description), its run index (0 and up) and its job id.
struct ExperimentJob {
  int64_t arm_index = 0;
  nlohmann::json arm;
  int64_t run = 0;
  int64_t job_id = 0;
};

// One row of `experiments` with its jobs ordered by (arm_index, run).
struct ExperimentRecord {
  int64_t id = 0;
  std::string name;
  nlohmann::json labels = nlohmann::json::object();  // {"tags": [...], "user_attrs": {...}}
  nlohmann::json base;
  nlohmann::json vary;
  int64_t runs = 0;
  std::vector<ExperimentJob> jobs;
  std::string created_at;
  std::string updated_at;
};

// One page of a list: the items and the opaque token of the next page (empty on the last page).
template <class T>
struct Page {
  std::vector<T> items;
  std::string next_page_token;
};

// The API shapes of DESIGN.md §12, ids as decimal strings: the stored progress (JobProgressFields), the
// job resource {"id", "name", "kind", "state", "spec", "progress", "created_at", "updated_at",
// "heartbeat_at", "error"} (JobFields; the history row's declaration is base::HistoryRowFields); the
// policy {"id", policy body..., "fitness_m", "job_id", "generation", "condition", "robot", "episode",
// "created_at", "updated_at"}; the event (EventFields); the experiment with its jobs.
void to_json(nlohmann::json& j, const JobProgress& progress);
void to_json(nlohmann::json& j, const JobRecord& job);
void to_json(nlohmann::json& j, const PolicyRecord& policy);
void to_json(nlohmann::json& j, const EventRecord& event);
void to_json(nlohmann::json& j, const ExperimentRecord& experiment);

}  // namespace store
