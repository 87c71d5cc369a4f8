// Experiments (docs/experiments.md): a base job spec varied over arms, several seeded runs per arm.
// The request's parsing and expansion into validated job specs, and the statistics of the summary and
// its CSV tables (DESIGN.md §12). Pure: the store and the runner are the service's (server/service.h).
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/fields.h"
#include "base/history.h"
#include "jobs/error.h"
#include "optim/stats.h"

namespace jobs {

// The limits of one experiment request.
inline constexpr int64_t kMaxExperimentRuns = 100;   // runs (seeds) per arm
inline constexpr size_t kMaxExperimentArms = 100;    // arms, given or expanded from vary
inline constexpr int64_t kMaxExperimentJobs = 1000;  // arms x runs
inline constexpr size_t kMaxExperimentNameLength = 200;
inline constexpr size_t kMaxVaryValues = 100;  // values of one varied field

// One arm: its name and the dotted spec fields it sets over the base ({"algorithm.name": "ccea"}).
struct ExperimentArm {
  std::string name;
  nlohmann::json set = nlohmann::json::object();
  std::vector<nlohmann::json> specs;  // one validated job spec per run (defaults filled in), run order
};

// A validated, expanded experiment request.
struct ExperimentPlan {
  std::string name;
  nlohmann::json base = nlohmann::json::object();  // the base spec as given
  nlohmann::json vary;                             // the request's "vary", or null with "arms"
  nlohmann::json arms_given;                       // the request's "arms", or null with "vary"
  int64_t runs = 1;
  std::vector<ExperimentArm> arms;
};

// Validates and expands POST /v1/experiments' body {"name", "base", "vary" | "arms", "runs"}: "vary"
// is the cartesian product of its fields' values (keys in sorted order, the last varying fastest; arm
// names "key=value, key=value"); "arms" a list of named arms. Run r of an arm uses its spec's seed + r.
// Each expanded spec goes through ParseJobSpec; its errors name the request field that caused them
// ("vary.algorithm.name[1]", "arms[2].set.condition.noise", else "base.<field>"), all of them (kInvalid).
Result<ExperimentPlan> ParseExperimentRequest(const nlohmann::json& body);

// The JSON Schema of the request body (for the OpenAPI document).
nlohmann::json ExperimentRequestSchema();

// One job of an experiment as the summary needs it.
struct ExperimentRun {
  int64_t arm_index = 0;
  std::string arm;  // its arm's name
  int64_t run = 0;
  std::string job_id;
  std::string state;  // the job's state name
  uint64_t seed = 0;
  // The job spec's algorithm and objective blocks ({"algorithm", "objective"}, defaults filled in): with
  // the seed, what the job's random streams derive from (each algorithm draws from its own DerivedSeed
  // domain of the seed, and the episode seeds derive from the seed and the objective), so it decides which
  // runs of two arms are real pairs.
  nlohmann::json algorithm;
  std::optional<double> best_fitness_m;  // the job's own best (progress.best_fitness_m): training fitness
  // The held-out test mean of its best (the best policy's test.mean_m), when it completed with one.
  std::optional<double> test_mean_m;
  std::optional<double> test_froude_number;  // its test's mean Froude number (absent in older tests)
  int64_t generation = 0;                    // the job's progress: generations committed
  int64_t evaluations = 0;                   // and episodes evaluated
  std::vector<base::GenerationStats> history;
};

// What a column of summary.comparisons[] (and of the CSV table "comparisons") holds: text, a count, a
// figure (a number, or null when it does not exist), a count or null, how a p-value was computed
// ("exact", "asymptotic", or null without a p), or why a test is absent (one of `reasons`; null when the
// test is there).
enum class ComparisonValue { kText, kCount, kFigure, kCountOrNull, kMethod, kReason };
struct ComparisonColumn {
  const char* name;
  ComparisonValue value;
  const char* description;
  std::span<const char* const> reasons = {};  // kReason: its values besides null, in order of precedence
};

// Why a comparison's test is absent (docs/experiments.md, "Which tests are run"), checked in this order.
inline constexpr const char* kTooFewRuns = "too_few_runs";             // Welch: < 2 completed runs in an arm;
                                                                       // Mann-Whitney: none
inline constexpr const char* kIdenticalRuns = "identical_runs";        // an arm's completed runs all equal
inline constexpr const char* kAlgorithmDiffers = "algorithm_differs";  // no shared random streams
inline constexpr const char* kSeedDiffers = "seed_differs";            // run r's seeds differ
inline constexpr const char* kNoPairs = "no_pairs";                    // no run index completed in both arms
inline constexpr const char* kNoDifference = "no_difference";          // every paired difference is zero
inline constexpr const char* kNoEffect = "no_effect";                  // the means are equal (d = 0)
inline constexpr const char* kBeyondCap = "beyond_cap";                // more than optim::kMaxRunsForPower
inline constexpr const char* kWelchAbsent[] = {kTooFewRuns, kIdenticalRuns};
inline constexpr const char* kMannWhitneyAbsent[] = {kTooFewRuns, kIdenticalRuns};
inline constexpr const char* kWilcoxonAbsent[] = {kAlgorithmDiffers, kSeedDiffers, kNoPairs, kIdenticalRuns,
                                                  kNoDifference};
inline constexpr const char* kPowerAbsent[] = {kTooFewRuns, kIdenticalRuns, kNoEffect, kBeyondCap};

// The test level and the target power of runs_for_80_power.
inline constexpr double kPowerAlpha = 0.05;
inline constexpr double kTargetPower = 0.8;

// The columns of a comparison of arm a with arm b, in order: the JSON objects have exactly these keys,
// the CSV table these columns, and the OpenAPI schema is made from them.
inline constexpr std::array<ComparisonColumn, 25> kComparisonColumns = {{
    {"a", ComparisonValue::kText, "arm a (the earlier)"},
    {"b", ComparisonValue::kText, "arm b (the later)"},
    {"n_a", ComparisonValue::kCount, "completed runs of a"},
    {"n_b", ComparisonValue::kCount, "completed runs of b"},
    {"mean_difference_m", ComparisonValue::kFigure, "mean of a minus mean of b [m]"},
    {"effect_size", ComparisonValue::kFigure, "Cohen's d (pooled standard deviation)"},
    {"t", ComparisonValue::kFigure, "Welch's t"},
    {"df", ComparisonValue::kFigure, "Welch-Satterthwaite degrees of freedom"},
    {"p_value", ComparisonValue::kFigure, "Welch's two-sided p; null when welch_absent says why"},
    {"p_value_holm", ComparisonValue::kFigure,
     "Welch's p, Holm-adjusted over the experiment's Welch p-values that exist"},
    {"welch_absent", ComparisonValue::kReason, "why Welch's p is null (null when it exists)", kWelchAbsent},
    {"mann_whitney_u", ComparisonValue::kFigure, "Mann-Whitney U of a"},
    {"a12", ComparisonValue::kFigure, "Vargha-Delaney A12 = U / (n_a n_b)"},
    {"mann_whitney_p", ComparisonValue::kFigure,
     "Mann-Whitney two-sided p; null when mann_whitney_absent says why"},
    {"mann_whitney_p_holm", ComparisonValue::kFigure,
     "the Mann-Whitney p, Holm-adjusted over the experiment's Mann-Whitney p-values that exist"},
    {"mann_whitney_method", ComparisonValue::kMethod, "how its p was computed"},
    {"mann_whitney_absent", ComparisonValue::kReason, "why the Mann-Whitney p is null (null when it exists)",
     kMannWhitneyAbsent},
    {"pairs", ComparisonValue::kCount,
     "real pairs: run indices completed in both arms whose jobs have the same algorithm and objective blocks "
     "and seed "
     "(the same random streams)"},
    {"wilcoxon_w", ComparisonValue::kFigure,
     "Wilcoxon signed-rank statistic min(W+, W-) of the pairs' differences a - b"},
    {"wilcoxon_p", ComparisonValue::kFigure,
     "Wilcoxon signed-rank two-sided p; null when wilcoxon_absent says why"},
    {"wilcoxon_p_holm", ComparisonValue::kFigure,
     "the signed-rank p, Holm-adjusted over the experiment's signed-rank p-values that exist"},
    {"wilcoxon_method", ComparisonValue::kMethod, "how the signed-rank p was computed"},
    {"wilcoxon_absent", ComparisonValue::kReason, "why there is no signed-rank test (null when there is)",
     kWilcoxonAbsent},
    {"runs_for_80_power", ComparisonValue::kCountOrNull,
     "runs per arm that give the two-sided two-sample t-test at alpha 0.05 80 % power at the observed "
     "effect size (exact, noncentral t), 2 to 1000; null when runs_for_80_power_absent says why"},
    {"runs_for_80_power_absent", ComparisonValue::kReason,
     "why runs_for_80_power is null (null when it exists)", kPowerAbsent},
}};

// The summary of DESIGN.md §12 over the completed runs: {"completed_runs", "total_runs", "arms": [{"arm",
// "arm_index", "set", "runs", "completed", "n_eff" (1 when the completed runs are all identical, else
// completed), "ci95_m" (the interval as a pair), "final_<figure>_m" for every figure of
// optim::kSummaryFigures ("final_mean_m", "final_sd_m", ...), "curve": {"evaluations": [...],
// "generations": [...]}}], "comparisons": [{column: value} for kComparisonColumns] (every pair of arms, a
// before b), "holm_family_sizes": {"welch", "mann_whitney", "wilcoxon"} (the p-values that exist, which
// Holm's adjustment runs over), "test": {"tested_runs", "arms", "comparisons", "holm_family_sizes"}}: the
// top-level figures are on the runs' training fitness (best_fitness_m), "test" has the same statistics
// (without curves) on their held-out test means (test_mean_m; a run counts there when it completed with
// a test). `arms` gives each arm's name and settings, by arm index. Figures that do not exist are null.
nlohmann::json ExperimentSummary(const std::vector<ExperimentArm>& arms,
                                 const std::vector<ExperimentRun>& runs);
// One job of an experiment as its resource lists it (the API's ExperimentJob), declared once
// (base/fields.h): the JSON of a run (Write; its algorithm and history are left out) and its OpenAPI schema
// (RecordSchema).
const base::Fields<ExperimentRun>& ExperimentRunFields();
// The keys of summary.holm_family_sizes: the families of p-values, one per test.
inline constexpr std::array<const char*, 3> kHolmFamilies = {"welch", "mann_whitney", "wilcoxon"};
// The key of a summary figure of the final fitness in an arm's row: "final_" + name + "_m".
std::string FinalFigureName(const optim::SummaryFigure& figure);

// The tables of GET /v1/experiments/{id}?format=csv&table=..., the default first.
inline constexpr std::array<std::string_view, 4> kExperimentCsvTables = {"curves", "runs", "comparisons",
                                                                         "test_comparisons"};

// The tidy CSV tables: "runs" (one row per arm and run) and "curves" (one row per arm, run and history
// row). Columns in docs/experiments.md.
std::string ExperimentRunsCsv(const std::vector<ExperimentArm>& arms, const std::vector<ExperimentRun>& runs);
std::string ExperimentCurvesCsv(const std::vector<ExperimentArm>& arms,
                                const std::vector<ExperimentRun>& runs);
// The CSV table "comparisons": one row per entry of summary.comparisons (an ExperimentSummary), its
// columns those of kComparisonColumns.
std::string ExperimentComparisonsCsv(const nlohmann::json& summary);

}  // namespace jobs
