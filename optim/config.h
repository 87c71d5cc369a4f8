// The `algorithm` and `budget` blocks of a job spec (DESIGN.md §8, §12): typed configuration with
// defaults, strict parsing (unknown names and keys, wrong types and out-of-range values are errors that
// name the field) and a JSON echo with every default filled in.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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
inline constexpr int kMaxGridAxes = 8;                   // handcoded reduced-genome dimension
inline constexpr int64_t kMaxGridPoints = 100000;        // handcoded grid points in total
inline constexpr int64_t kMaxGenesInFlight = 10000000;   // population x dimension, samples x dimension
inline constexpr int64_t kMaxGenerations = 10000000;     // budget.generations
inline constexpr int64_t kMaxEvaluations = 10000000000;  // budget.evaluations

// How a CCEA member's fitness is assigned from the scores of the teams it was in (DESIGN.md §8).
enum class CceaFitness {
  kAverage,     // mean of this generation's scores
  kLeniency,    // max of this generation's scores
  kHistorical,  // mean of all scores since the member was created
};

// The algorithm names of DESIGN.md §8, in the order they are listed in error messages.
inline constexpr std::array<std::string_view, 6> kAlgorithmNames = {"random",    "centralized", "ccea",
                                                                    "handcoded", "nlopt",       "cmaes"};

// The NLopt algorithms accepted by `nlopt_algorithm` (derivative-free, bound-constrained).
inline constexpr std::array<std::string_view, 8> kNloptAlgorithmNames = {
    "GN_CRS2_LM",    "GN_ISRES",  "GN_ESCH",   "LN_SBPLX",
    "LN_NELDERMEAD", "LN_BOBYQA", "LN_COBYLA", "GN_DIRECT_L"};

// The `algorithm` block, one flat struct for all algorithms: `name` picks the algorithm and only the
// fields listed for it below are read or echoed. The member initialisers are the centralized/ccea
// defaults; AlgorithmFromJson applies the per-algorithm defaults noted below.
//
// Keys per algorithm (every algorithm also has `repeats` and `reeval`):
//   random:      samples (50)
//   centralized: population (10), survivors (5), mutation_scale (0.1), mutation_rate (1.0),
//                crossover (false), reevaluate_survivors (true)
//   ccea:        agents (24), genes_per_agent (4), population (10), survivors (5), samples (50),
//                mutation_scale (0.1), mutation_rate (1.0), fitness ("historical")
//   handcoded:   grid ([16, 8]), samples (16)
//   nlopt:       nlopt_algorithm ("GN_CRS2_LM"), samples (50), xtol_rel (1e-6), initial_step (0),
//                population (0)
//   cmaes:       population (0), sigma0 (0.3)
struct AlgorithmConfig {
  // One of kAlgorithmNames.
  std::string name = "centralized";
  // Evaluations per candidate on distinct seeds, averaged into its score: [1, kMaxRepeats].
  int repeats = 1;
  // Fresh-seed re-evaluations of the reported best, used by the caller for noisy conditions (noise or
  // start jitter); 0 disables: [0, kMaxReeval].
  int reeval = 10;
  // centralized: whole genomes, [2, kMaxPopulation]. ccea: members per agent, [2, kMaxPopulation].
  // cmaes: lambda, 0 for Hansen's default 4 + floor(3 ln d), else [2, kMaxPopulation]. nlopt: the
  // population of GN_CRS2_LM, GN_ISRES and GN_ESCH, 0 for NLopt's default, else [1, kMaxPopulation].
  int population = 10;
  // centralized and ccea: the k worst members replaced each generation by mutated copies of the k best:
  // [1, population / 2].
  int survivors = 5;
  // random: genomes per generation. ccea: teams per generation. handcoded: grid points per generation.
  // nlopt: consecutive evaluations forming one generation of history. [1, kMaxSamples].
  int samples = 50;
  // centralized and ccea: a mutated gene gets uniform noise in [-mutation_scale, mutation_scale], then
  // is clipped to [0, 1] (a periodic gene wraps around instead): [0, 1].
  double mutation_scale = 0.1;
  // centralized and ccea: the probability that a gene of a copy is mutated: [0, 1].
  double mutation_rate = 1.0;
  // centralized: pair the new copies and swap all genes after a uniform cut point in [1, d).
  bool crossover = false;
  // centralized, on a noisy problem (Problem::noisy): evaluate the survivors again each generation and
  // rank every member by the mean of all its scores. false: evaluate only the new copies; survivors keep
  // their score. On a deterministic problem survivors are never re-evaluated (their scores would repeat
  // bit for bit).
  bool reevaluate_survivors = true;
  // ccea: agents and genes per agent, each [1, kMaxAgents]; the genome has agents * genes_per_agent
  // genes, agent i owning genes [i * genes_per_agent, (i + 1) * genes_per_agent).
  int agents = 24;
  int genes_per_agent = 4;
  // ccea: the fitness assignment; the default is the paper's (Algorithm 1: the historical average).
  CceaFitness fitness = CceaFitness::kHistorical;
  // handcoded: grid resolution per reduced-genome axis, each [1, 10000], 1..kMaxGridAxes axes, at most
  // kMaxGridPoints points; the reduced genome has grid.size() genes. Grid point i of an axis with r
  // values sits at (i + 0.5) / r (cell midpoints). The default is 16 omega values x 8 wave directions.
  std::vector<int> grid = {16, 8};
  // nlopt: one of kNloptAlgorithmNames.
  std::string nlopt_algorithm = "GN_CRS2_LM";
  // nlopt: NLopt's relative x tolerance, [0, 1]; 0 disables it. A run that stops on it is restarted.
  double xtol_rel = 1e-6;
  // nlopt: NLopt's initial step (same for every gene) for the local algorithms, (0, 1]; 0 keeps NLopt's
  // default.
  double initial_step = 0.0;
  // cmaes: the initial step size sigma_0 in genome units (the box is [0, 1]): (0, 1].
  double sigma0 = 0.3;
};

// Parses an `algorithm` block whose dotted path is `prefix`. Fills the defaults of the chosen algorithm
// and rejects a missing or unknown `name`, keys that do not belong to that algorithm, wrong JSON types
// (integers must be JSON integers) and values outside the documented ranges, with Error.field naming the
// value ("algorithm.samples", "algorithm.grid[1]").
Result<AlgorithmConfig> AlgorithmFromJson(const nlohmann::json& j, const std::string& prefix = "algorithm");

// The JSON of a configuration: `name`, `repeats`, `reeval` and every key of that algorithm, defaults
// included. AlgorithmFromJson(ToJson(c)) gives c back.
nlohmann::json ToJson(const AlgorithmConfig& config);

// The name of a CCEA fitness assignment ("average", "leniency", "historical").
std::string ToString(CceaFitness fitness);

// The genome dimension an algorithm requires, or nullopt when it accepts any: ccea needs
// agents * genes_per_agent, handcoded needs grid.size() (its reduced genome).
std::optional<int> RequiredDimension(const AlgorithmConfig& config);

// The `budget` block: a run stops after `generations` generations or `evaluations` evaluations
// (simulated episodes, every repeat counted; re-evaluations of the best are counted apart and not
// charged), whichever comes first. An evaluations budget is never overshot: the last generation's batch
// is cut to the candidates that fit (its first (E - evaluations) / repeats, in Ask() order), and the run
// ends when not one more candidate fits. At least one is set.
struct Budget {
  std::optional<int64_t> generations;  // [1, kMaxGenerations]
  std::optional<int64_t> evaluations;  // [1, kMaxEvaluations]
};

// Parses a `budget` block whose dotted path is `prefix`. An empty object (or null) means the default
// {"generations": 100}. Rejects unknown keys, non-integers and out-of-range values naming the field.
Result<Budget> BudgetFromJson(const nlohmann::json& j, const std::string& prefix = "budget");

// The JSON of a budget: the keys that are set.
nlohmann::json ToJson(const Budget& budget);

}  // namespace optim
