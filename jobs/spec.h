// The job spec of DESIGN.md §12: validation of the whole spec with every bad field named, and the
// spec with its defaults filled in (echoed back in the job resource).
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "base/fields.h"
#include "base/task.h"
#include "jobs/error.h"
#include "optim/config.h"
#include "sim/condition.h"
#include "sim/policy.h"
#include "sim/robot.h"

namespace jobs {

inline constexpr size_t kMaxJobNameLength = 200;
inline constexpr int kMaxEvaluationSeeds = 1000;  // seeds of one evaluation job
// Episodes of one evaluation job (levels of a sweep x seeds), at most; each sweep list has at most
// kMaxSweepLevels values.
inline constexpr int kMaxEvaluationEpisodes = 10000;
inline constexpr int kMaxSweepLevels = 100;

// Physics steps of one episode, (settle_s + duration_s) / dt_s, at most: 2e6 steps take about 22 s of
// CPU (2000 s simulated at the default dt of 1 ms). Bounds every trajectory and evaluation request.
inline constexpr double kMaxStepsPerEpisode = 2e6;
// Physics steps of one job, episodes x steps per episode, at most: 1e11 steps take about 13 CPU-days.
// An optimisation job's episodes are its budget (`evaluations`, or `generations` x the largest batch
// of its algorithm, max(samples, population) x objective.repeats, whichever is smaller); an evaluation job's
// are its seeds.
inline constexpr double kMaxStepsPerJob = 1e11;

// The physics steps of one episode: settle plus control.
double EpisodeSteps(const sim::Episode& episode);

// The invalid-field entry for an episode over kMaxStepsPerEpisode (on field `field`), if it is.
std::optional<base::FieldError> CheckEpisodeSteps(const sim::Episode& episode, const std::string& field);

// The physics steps the job step limit counts for an optimisation job whose `algorithm` and `budget`
// (with `repeats` episodes per candidate) simulate `episode`: its episodes (the bound above) times
// EpisodeSteps. A bound, not an estimate: jobs/estimate.h counts what the job runs.
double JobStepBound(const optim::AlgorithmConfig& algorithm, int repeats, const optim::Budget& budget,
                    const sim::Episode& episode, sim::PolicyKind kind);

// The invalid-field entry (on field "budget") for an optimisation job whose `algorithm` and `budget` (with
// `repeats` episodes per candidate) would simulate more than kMaxStepsPerJob steps of `episode`, if it would.
std::optional<base::FieldError> CheckJobSteps(const optim::AlgorithmConfig& algorithm, int repeats,
                                              const optim::Budget& budget, const sim::Episode& episode,
                                              sim::PolicyKind kind);

// The held-out test of a job's reported best (DESIGN.md §12, "test"): when the job completes, its best
// policy is evaluated on `seeds` fresh seeds (optim::TestSeed(job seed, i), i = 0..seeds-1) under the
// test condition, the job's condition with its start jitter set to `start_jitter_m`; 0 seeds: no test.
inline constexpr int kMaxTestSeeds = 100;
struct TestSpec {
  int seeds = 10;
  double start_jitter_m = 0.05;
};
// The block's declaration (the job spec's "test", and the body of POST /v1/policies/{id}/test).
const base::Fields<TestSpec>& TestFields();

// The `policy` block of an optimisation job: the controller family (sim/controller.h) its genomes encode.
struct PolicyBlock {
  sim::PolicyKind kind = sim::PolicyKind::kSinusoid;
};
const base::Fields<PolicyBlock>& PolicyBlockFields();

// The labels people find jobs and experiments by (GET /v1/jobs?tag=...&attr=KEY:VALUE, docs/http.md): short
// tags and user attributes, stored and echoed, never read by the run. Bounded so that a spec stays small.
inline constexpr size_t kMaxTags = 32;
inline constexpr size_t kMaxTagLength = 64;  // bytes
inline constexpr size_t kMaxUserAttrs = 32;
inline constexpr size_t kMaxUserAttrKeyLength = 64;      // bytes
inline constexpr size_t kMaxUserAttrStringLength = 256;  // bytes of a string value
struct Labels {
  std::vector<std::string> tags;  // distinct, each 1..kMaxTagLength bytes of [A-Za-z0-9_.:/+-]
  // key ([A-Za-z0-9_.-], 1..kMaxUserAttrKeyLength bytes) -> string, number or bool
  std::map<std::string, nlohmann::json> user_attrs;
};
// The two fields "tags" and "user_attrs", declared once: embedded at the top level of a job spec and
// of an experiment request. Every bad tag or attribute is named ("tags[2]", "user_attrs.owner").
const base::Fields<Labels>& LabelsFields();
// Whether `text` may be a tag / a user attribute's key (what the list filters accept too).
bool IsTag(std::string_view text);
bool IsUserAttrKey(std::string_view text);

// A validated optimisation job spec, every block typed: the algorithm as optim reads it (its genome fitting
// the robot), the budget with its default filled in. Thread safety: constant.
struct JobSpec {
  std::string name;
  Labels labels;
  optim::AlgorithmConfig algorithm;
  optim::Budget budget;
  optim::ObjectiveSpec objective;
  sim::RobotSpec robot;
  sim::Condition condition;
  sim::Episode episode;
  PolicyBlock policy;
  uint64_t seed = 1;
  TestSpec test;
};

// The spec with every field (what the job resource shows and the store keeps).
nlohmann::json ToJson(const JobSpec& spec);

// Validates a whole job spec: unknown top-level keys, "name" (string, at most kMaxJobNameLength bytes),
// "seed" (non-negative integer), and the blocks "algorithm" (required), "budget", "robot", "condition"
// (object or shorthand string), "episode", "test". Every bad field is reported (kInvalid, one entry each),
// not only the first, and each cross-field bound is judged on the values given; a spec that is not an object
// is invalid on field "spec". The budget follows the algorithm: an empty or absent one is
// optim::DefaultBudgetFor it (wave_grid: at most the generations its grid takes; handcoded: 1), and a
// limit the algorithm can never reach (a wave_grid budget beyond its grid, a handcoded one beyond its one
// candidate) is invalid on budget.generations / budget.evaluations naming the set's size.
Result<JobSpec> ParseJobSpec(const nlohmann::json& spec);

// The fields an evaluation request can sweep, in the order of their levels: each level is the base
// condition with one of them changed. The one list behind the levels, the OpenAPI enum of a level's
// `field`, the message of an empty sweep and the CLI's --sweep help (the sweep block's own declaration,
// with each field's doc and ranges, is in jobs/spec.cc beside it).
const std::vector<std::string>& SweepFieldNames();

// One level of a robustness sweep: the request's base condition with one field changed (`field` as
// named in the sweep, SweepFieldNames(); `value` its value there).
struct EvaluationLevel {
  std::string field;
  nlohmann::json value;
  sim::Condition condition;
};

// An evaluation job (POST /v1/policies/{id}/evaluate): the policy with its robot, on `seeds`, under a
// condition and episode (defaults: the policy's own, else DESIGN.md's). With a sweep, every level runs
// on the same seeds and `condition` is the base the levels derive from; without one, `levels` is empty
// and the one level is `condition` itself. Episode k (its result's idx) is level k / seeds.size() on
// seed seeds[k % seeds.size()].
struct EvaluationSpec {
  std::string policy_id;
  nlohmann::json policy;  // {"cables", "genome"}
  sim::RobotSpec robot;
  sim::Condition condition;
  sim::Episode episode;
  std::vector<uint64_t> seeds;
  std::vector<EvaluationLevel> levels;
  // What each episode's fitness measures (its goal drawn from the task and its seed): the request's, else
  // the policy's own (the task of the job that trained it), else distance.
  base::Task task;

  // Levels (at least 1) and episodes (levels x seeds); the condition and seed of episode `k`.
  size_t LevelCount() const { return levels.empty() ? 1 : levels.size(); }
  size_t EpisodeCount() const { return LevelCount() * seeds.size(); }
  const sim::Condition& ConditionOf(size_t k) const {
    return levels.empty() ? condition : levels[k / seeds.size()].condition;
  }
  uint64_t SeedOf(size_t k) const { return seeds[k % seeds.size()]; }
};

nlohmann::json ToJson(const EvaluationSpec& spec);
// The levels of an evaluation job, [{"level", "field", "value", "condition"}] (one level with field and
// value null for a plain evaluation).
nlohmann::json EvaluationLevelsJson(const EvaluationSpec& spec);

// Validates the body {condition, episode, task, seeds | count [+ seed], sweep} of an evaluation request
// against the stored policy (its JSON from the store: "cables"/"genome", "robot", "condition",
// "episode", "task"). Every bad field is named. "seeds" defaults to [0]; at most kMaxEvaluationSeeds
// non-negative integers; "count": N stands for the seeds seed, seed + 1, ..., seed + N - 1 ("seed"
// defaults to 0). A "sweep" gives the levels (in the order of SweepFieldNames(); each value a list,
// broken_cable also "each" for all 24 cables); at most
// kMaxEvaluationEpisodes episodes and kMaxStepsPerJob physics steps in all.
Result<EvaluationSpec> ParseEvaluationRequest(const std::string& policy_id, const nlohmann::json& policy,
                                              const nlohmann::json& body);

// A policy given to POST /v1/policies (an exported one, or one written by hand): its signals on its
// robot, and what the store keeps of it (a `task` other than distance in its body). The record fields of an
// exported policy ("id", "job_id", "generation", "name", "created_at", "updated_at") are accepted and
// ignored; how a job's best came about ("evaluation_seed", "reevaluation", "reduced_genome") is kept as given
// when well-formed.
struct PolicyImport {
  nlohmann::json policy;  // {"cables", "genome"} plus the informational keys given
  std::optional<double> fitness_m;
  nlohmann::json robot;      // null when not given
  nlohmann::json condition;  // null when not given
  nlohmann::json episode;    // null when not given
};

// Validates the body of POST /v1/policies, every bad field named (kInvalid).
Result<PolicyImport> ParsePolicyImport(const nlohmann::json& body);

// The body of POST /v1/jobs/{id}/extend: what to ADD to the job's budget, at least one of the two.
struct ExtendRequest {
  std::optional<int64_t> generations;
  std::optional<int64_t> evaluations;
};
Result<ExtendRequest> ParseExtendRequest(const nlohmann::json& body);

// Why an optimisation job with `algorithm` and `budget` (its stored spec's), which ended at `generation`
// generations and `evaluations` evaluations, ended before its budget was spent: "its algorithm has
// nothing more to ask (the grid [1, 1] has 1 point, all asked)" (wave_grid), or "... (its run ended by
// itself, and a restart would repeat it)" (an NLopt run that ends, Optimizer::exhausted()). None when the
// budget was spent.
std::optional<std::string> EndedByItself(const optim::AlgorithmConfig& algorithm, int repeats,
                                         const optim::Budget& budget, int64_t generation,
                                         int64_t evaluations);

// Why POST /v1/jobs/{id}/extend must be refused for an optimisation job whose stored spec has
// `algorithm` and `budget`, now at `generation` generations and `evaluations` evaluations (`completed`:
// it has ended), when its budget would become `extended`, if it must:
//   - kConflict when the job completed before its budget was spent: its algorithm ended by itself (the
//     wave_grid grid is walked, the handcoded point evaluated; an NLopt run ended that a restart would
//     repeat), and a larger budget would run nothing;
//   - kInvalid on "generations" / "evaluations" for a limit the algorithm can never reach
//     (optim::CheckBudgetReachable), or when the extended budget is still spent (the other limit binds,
//     or too few evaluations are added for one more candidate of `repeats` evaluations).
std::optional<Error> CheckExtension(const optim::AlgorithmConfig& algorithm, int repeats,
                                    const optim::Budget& budget, const optim::Budget& extended,
                                    int64_t generation, int64_t evaluations, bool completed);

// The body of POST /v1/backup: where to write the copy.
struct BackupRequest {
  std::string path;
};
Result<BackupRequest> ParseBackupRequest(const nlohmann::json& body);

// The JSON Schemas of the request bodies, derived from the same declarations as the parsers (for the
// OpenAPI document): the job spec (POST /v1/jobs), an evaluation request (POST
// /v1/policies/{id}/evaluate), a policy import (POST /v1/policies), an extension (POST
// /v1/jobs/{id}/extend) and a backup request (POST /v1/backup).
nlohmann::json JobSpecSchema();
nlohmann::json EvaluationRequestSchema();
nlohmann::json PolicyImportSchema();
nlohmann::json ExtendRequestSchema();
nlohmann::json BackupRequestSchema();

// The reference of one block of the spec files: its name ("condition"), a sentence, and one row per
// field with its dotted path ("condition.noise"). JobSpecBlocks() lists "job" (the top level),
// "condition", "obstacles", "episode", "robot", "algorithm" (the fields every algorithm shares),
// "budget", "objective", "test" (the held-out test block), "evaluate" (an evaluation request) and
// "policy" (a policy file); `tensegrity spec` prints them and docs/jobs.md holds their markdown tables.
struct SpecBlock {
  std::string name;
  std::string description;
  std::vector<base::FieldDoc> rows;
};
std::vector<SpecBlock> JobSpecBlocks();

// A stored job spec in today's terms: its `algorithm` and `objective` blocks as
// optim::UpgradeStoredAlgorithm upgrades them (a `handcoded` block with a `grid` was the grid search now
// called `wave_grid`; a `repeats` in the algorithm block moves to the objective block), its robot,
// condition and episode as sim::UpgradeStoredBlocks does; the rest as it is.
nlohmann::json UpgradeStoredSpec(nlohmann::json stored);
// A policy file (a POST /v1/policies body, `tensegrity eval --policy`) in today's terms: an export of a
// stored policy (it has "created_at", as every policy the daemon returns does) was written by this or an
// earlier version, and its blocks read as stored ones (sim::UpgradeStoredBlocks: a field added since gets
// the value the export meant); any other file is a submission, whose missing fields take today's defaults.
nlohmann::json PolicyFileInTodaysTerms(nlohmann::json file);
// Decode a stored spec (written by ToJson above, by this or an earlier version: UpgradeStoredSpec). The
// store holds only specs accepted under the limits and rules of their time, so no request limit is
// applied again (base::Limits::kStored: no declared range, length or size range, no step limit, no budget
// rule), and a limit tightened since never stops a job from resuming. Types, unknown keys and shapes are
// still checked: a spec that is not what ToJson wrote is kCorrupt, never an exception.
Result<JobSpec> JobSpecFromStored(const nlohmann::json& stored);
Result<EvaluationSpec> EvaluationSpecFromStored(const nlohmann::json& stored);

}  // namespace jobs
