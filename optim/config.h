// The `algorithm` and `budget` blocks of a job spec (DESIGN.md §8, §12): typed configuration with
// defaults, strict parsing (unknown names and keys, wrong types and out-of-range values are errors that
// name the field) and a JSON echo with every default filled in.
#pragma once

#include <any>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/demand.h"
#include "base/fields.h"
#include "base/task.h"
#include "optim/error.h"

namespace optim {

// Limits on configuration values, enforced by AlgorithmFromJson, BudgetFromJson and MakeOptimizer.
// They bound the memory of a saved state and of one Ask() batch.
inline constexpr int kMaxDimension = 10000;              // genes of one genome
inline constexpr int kMaxMatrixDimension = 1000;         // cmaes and nlopt keep dimension^2-sized matrices
inline constexpr int kMaxPopulation = 10000;             // members (per agent for ccea), or lambda for cmaes
inline constexpr int kMaxSamples = 100000;               // genomes per batch or per NLopt generation block
inline constexpr int kMaxAgents = 1000;                  // ccea agents, and genes per agent
inline constexpr int kMaxRepeats = 1000;                 // evaluations averaged per candidate
inline constexpr int kMaxReeval = 10000;                 // re-evaluations of the reported best
inline constexpr int kMaxGridAxes = 8;                   // wave_grid reduced-genome dimension
inline constexpr int64_t kMaxGridPoints = 100000;        // wave_grid grid points in total
inline constexpr int64_t kMaxGenesInFlight = 10000000;   // population x dimension, samples x dimension
inline constexpr int64_t kMaxGenerations = 10000000;     // budget.generations
inline constexpr int64_t kMaxEvaluations = 10000000000;  // budget.evaluations

// The NLopt algorithms accepted by the `nlopt` algorithm's `nlopt_algorithm` (derivative-free,
// bound-constrained), in the order they are listed.
inline constexpr std::array<std::string_view, 8> kNloptAlgorithmNames = {
    "GN_CRS2_LM",    "GN_ISRES",  "GN_ESCH",   "LN_SBPLX",
    "LN_NELDERMEAD", "LN_BOBYQA", "LN_COBYLA", "GN_DIRECT_L"};

// The `algorithm` block: the algorithm's `name`, the fields every algorithm shares, and the algorithm's
// own typed parameters. Each algorithm declares its parameters (fields, meaning, ranges, defaults) in its
// own file as a row of the registry (optim/registry.h); docs/algorithms.md lists them. Made by
// AlgorithmFromJson or Algorithm::Defaults(); a value.
struct AlgorithmConfig {
  // A registered algorithm's name (optim::AlgorithmNames()).
  std::string name;
  // Fresh-seed re-evaluations of the reported best, used by the caller for noisy conditions (noise, start
  // jitter, obstacles laid out per seed); 0 disables: [0, kMaxReeval].
  int reeval = 10;
  // The algorithm's own parameters, of the type its row declares (read with Params<P>()).
  std::any params;

  // The parameters as the row's type P. Precondition: they are of that type (the row's own code).
  template <class P>
  const P& Params() const {
    const P* p = std::any_cast<P>(&params);
    BASE_DEMAND(p != nullptr);
    return *p;
  }
};

// Parses an `algorithm` block whose dotted path is `prefix` (optim::ReadAlgorithm, keeping the first
// problem). Fills the defaults of the chosen algorithm and rejects a missing or unregistered `name`, keys
// that do not belong to that algorithm, wrong JSON types (integers must be JSON integers) and values
// outside the declared ranges, with Error.field naming the value ("algorithm.samples",
// "algorithm.grid[1]").
Result<AlgorithmConfig> AlgorithmFromJson(const nlohmann::json& j, const std::string& prefix = "algorithm");

// An `algorithm` block as an earlier version stored it, upgraded in place to today's terms, with the
// object that holds its `objective` block (a job spec holds both blocks; a saved state holds the
// algorithm in its envelope and the objective in its "problem"). The one place that knows the old forms:
// - a block whose name then meant another algorithm (Algorithm::former_meaning) and that has one of that
//   meaning's keys gets the name that algorithm has now (`handcoded` with `grid` or `samples` is
//   `wave_grid`);
// - a "repeats" in the block (where it was before the objective block) moves to
//   objective_holder["objective"], made an object if there is none (a "repeats" already there is kept;
//   when the holder or its objective is not an object, it is dropped, and reading the holder fails).
// Anything else, well-formed or not, is left as it is. AlgorithmFromJson does not apply it: a request
// in an old form is refused, naming the new one.
void UpgradeStoredAlgorithm(nlohmann::json& algorithm, nlohmann::json& objective_holder);

// The JSON of a configuration: `name`, `reeval` and every field of that algorithm, defaults
// included. AlgorithmFromJson(ToJson(c)) gives c back.
nlohmann::json ToJson(const AlgorithmConfig& config);

// The `objective` block of a job spec (DESIGN.md §8): what a candidate's score is. It is the mean of
// `repeats` episodes, each perturbed as the job's condition declares (its stochastic fields: start jitter,
// actuation noise, obstacles laid out per seed; sim/field_effect.h), so that the perturbation is declared
// once, in the condition. Without common random numbers, repeat r of candidate j of a generation is
// seeded EvaluationSeed(job seed, generation, j x repeats + r): every candidate draws its own
// perturbations. With them, every candidate of a generation sees the same `repeats` seeds
// EvaluationSeed(job seed, generation, r), so candidates are compared on equal draws (less variance in
// their ranking); the seeds still change from generation to generation. A value; saved with the
// optimiser's state (Problem).
// `task` says what an episode's score measures (base/task.h: the distance rolled by default, or the
// progress along a goal heading or toward a target, the goal possibly drawn per episode from its seed).
struct ObjectiveSpec {
  int repeats = 1;  // [1, kMaxRepeats]
  bool common_random_numbers = false;
  base::Task task{};
};

// The declaration of the `objective` block's fields: its parser, echo, schema and doc rows.
const base::Fields<ObjectiveSpec>& ObjectiveFields();

// The seed of repeat `repeat` of candidate `index` of generation `generation` under `objective` (see
// ObjectiveSpec): the one definition, used by EvaluateBatch and by whoever names a best's episode seed.
// Pure.
uint64_t CandidateEpisodeSeed(const ObjectiveSpec& objective, uint64_t job_seed, uint64_t generation,
                              uint64_t index, uint64_t repeat);

// The `budget` block: a run stops after `generations` generations or `evaluations` evaluations
// (simulated episodes, every repeat counted; re-evaluations of the best are counted apart and not
// charged), whichever comes first. An evaluations budget is never overshot: the last generation's batch
// is cut to the candidates that fit (its first (E - evaluations) / repeats, in Ask() order), and the run
// ends when not one more candidate fits. At least one is set.
struct Budget {
  std::optional<int64_t> generations;  // [1, kMaxGenerations]
  std::optional<int64_t> evaluations;  // [1, kMaxEvaluations]
  friend bool operator==(const Budget&, const Budget&) = default;
};

// Reads a `budget` block whose dotted path is `prefix` into `errors`, collecting every problem. An empty
// object (or null) means the default {"generations": 100}. Rejects unknown keys, non-integers and
// out-of-range values naming the field. Returns the budget when no problem was added.
std::optional<Budget> ReadBudget(const nlohmann::json& j, const std::string& prefix,
                                 base::FieldErrors& errors);
// The same, keeping the first problem; base::Limits::kStored decodes a stored block (the ranges of its time
// were applied when it was accepted).
Result<Budget> BudgetFromJson(const nlohmann::json& j, const std::string& prefix = "budget",
                              base::Limits limits = base::Limits::kApply);

// The declaration of the `budget` block's fields, for its schema and doc rows (their defaults are those
// of Budget{}, both unset: an empty block means {"generations": 100}).
const base::Fields<Budget>& BudgetFields();

// The JSON of a budget: the keys that are set.
nlohmann::json ToJson(const Budget& budget);

// Whether `budget` is spent by a run that has done `generations` generations and `evaluations`
// evaluations of candidates evaluated `repeats` times each: generations >= budget.generations, or not one
// more candidate fits the evaluations budget ((budget.evaluations - evaluations) / repeats == 0). The one
// definition of Optimizer::Done's budget part, also used where only a job's progress is known.
bool BudgetSpent(const Budget& budget, int64_t generations, int64_t evaluations, int repeats);

// How many candidates the evaluations budget still admits after `evaluations` evaluations of candidates
// evaluated `repeats` times each (INT64_MAX without an evaluations budget).
int64_t CandidatesLeft(const Budget& budget, int64_t evaluations, int repeats);

}  // namespace optim
