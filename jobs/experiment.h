// Experiments (docs/experiments.md): a base job spec varied over arms, several seeded runs per arm.
// The request's parsing and expansion into validated job specs, and the statistics of the summary and
// its CSV tables (DESIGN.md §12). Pure: the store and the runner are the service's (server/service.h).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/fields.h"
#include "base/history.h"
#include "jobs/error.h"
#include "jobs/spec.h"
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
  Labels labels;  // the request's tags and user_attrs (its jobs' own are the base's)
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

// One point of an arm's mean learning curve: over the n runs that reached x evaluations (or x
// generations), the mean best-so-far fitness and its standard error (NaN when undefined, null in JSON).
struct ExperimentCurvePoint {
  int64_t x = 0;
  int64_t n = 0;
  double mean_m = std::numeric_limits<double>::quiet_NaN();
  double se_m = std::numeric_limits<double>::quiet_NaN();
};

// An arm's mean learning curve against evaluations (equal cost) and against generations.
struct ExperimentCurve {
  std::vector<ExperimentCurvePoint> evaluations;
  std::vector<ExperimentCurvePoint> generations;
};

// One arm's statistics over its completed runs (the API's ExperimentArmSummary).
struct ExperimentArmSummary {
  std::string arm;
  int64_t arm_index = 0;
  nlohmann::json set = nlohmann::json::object();
  int64_t runs = 0;                      // its runs
  int64_t completed = 0;                 // its completed runs (with a value of the measure)
  int64_t n_eff = 0;                     // 1 when its completed runs are all identical, else completed
  optim::SampleSummary summary;          // of the completed runs' final values ("final_<figure>_m", "ci95_m")
  std::optional<ExperimentCurve> curve;  // on the training fitness only; absent in summary.test
};

// Arm a (the earlier) against arm b over their completed runs' final values (the API's
// ExperimentComparison, one row of the CSV table "comparisons"). Figures that do not exist are NaN (null
// in JSON); a reason or a method that does not apply is nullptr (null).
struct ExperimentComparison {
  std::string a;
  std::string b;
  int64_t n_a = 0;
  int64_t n_b = 0;
  double mean_difference_m = std::numeric_limits<double>::quiet_NaN();
  double effect_size = std::numeric_limits<double>::quiet_NaN();
  double t = std::numeric_limits<double>::quiet_NaN();
  double df = std::numeric_limits<double>::quiet_NaN();
  double p_value = std::numeric_limits<double>::quiet_NaN();
  double p_value_holm = std::numeric_limits<double>::quiet_NaN();
  const char* welch_absent = nullptr;  // one of kWelchAbsent
  double mann_whitney_u = std::numeric_limits<double>::quiet_NaN();
  double a12 = std::numeric_limits<double>::quiet_NaN();
  double mann_whitney_p = std::numeric_limits<double>::quiet_NaN();
  double mann_whitney_p_holm = std::numeric_limits<double>::quiet_NaN();
  const char* mann_whitney_method = nullptr;  // one of kPMethods
  const char* mann_whitney_absent = nullptr;  // one of kMannWhitneyAbsent
  int64_t pairs = 0;
  double wilcoxon_w = std::numeric_limits<double>::quiet_NaN();
  double wilcoxon_p = std::numeric_limits<double>::quiet_NaN();
  double wilcoxon_p_holm = std::numeric_limits<double>::quiet_NaN();
  const char* wilcoxon_method = nullptr;  // one of kPMethods
  const char* wilcoxon_absent = nullptr;  // one of kWilcoxonAbsent
  std::optional<int64_t> runs_for_80_power;
  const char* runs_for_80_power_absent = nullptr;  // one of kPowerAbsent
};

// How a test's p-value was computed (null without a p): from the exact null distribution or the normal
// approximation.
inline constexpr const char* kPMethods[] = {"exact", "asymptotic"};

// Per test, the comparisons whose p-value exists: the family m of Holm's adjustment.
struct ExperimentHolmFamilySizes {
  int64_t welch = 0;
  int64_t mann_whitney = 0;
  int64_t wilcoxon = 0;
};

// The statistics on one measure (the runs' training fitness, or their held-out test means).
struct ExperimentMeasureSummary {
  int64_t runs = 0;  // the runs with a value of the measure ("completed_runs", "tested_runs")
  std::vector<ExperimentArmSummary> arms;
  std::vector<ExperimentComparison> comparisons;
  ExperimentHolmFamilySizes holm_family_sizes;
};

// The summary of an experiment (the API's ExperimentSummary): the training statistics at the top level,
// with the total of runs, and the same on the held-out test means in "test".
struct ExperimentSummaryRecord {
  ExperimentMeasureSummary training;
  int64_t total_runs = 0;
  ExperimentMeasureSummary test;
};

// The summary of DESIGN.md §12 over the completed runs: {"completed_runs", "total_runs", "arms": [{"arm",
// "arm_index", "set", "runs", "completed", "n_eff" (1 when the completed runs are all identical, else
// completed), "ci95_m" (the interval as a pair), "final_<figure>_m" for every figure of
// optim::kSummaryFigures ("final_mean_m", "final_sd_m", ...), "curve": {"evaluations": [...],
// "generations": [...]}}], "comparisons": [ExperimentComparison] (every pair of arms, a before b),
// "holm_family_sizes": {"welch", "mann_whitney", "wilcoxon"} (the p-values that exist, which Holm's
// adjustment runs over), "test": {"tested_runs", "arms", "comparisons", "holm_family_sizes"}}: the
// top-level figures are on the runs' training fitness (best_fitness_m), "test" has the same statistics
// (without curves) on their held-out test means (test_mean_m; a run counts there when it completed with
// a test). `arms` gives each arm's name and settings, by arm index. Figures that do not exist are null.
ExperimentSummaryRecord SummarizeExperiment(const std::vector<ExperimentArm>& arms,
                                            const std::vector<ExperimentRun>& runs);
// The JSON of SummarizeExperiment: ExperimentSummaryFields().Write of it.
nlohmann::json ExperimentSummary(const std::vector<ExperimentArm>& arms,
                                 const std::vector<ExperimentRun>& runs);

// The summary's records, each declared once (base/fields.h): their JSON (Write) and their OpenAPI schemas
// (RecordSchema). An arm's curve is an OmittableObject: absent in summary.test's arms.
const base::Fields<ExperimentArmSummary>& ExperimentArmSummaryFields();
// The columns of a comparison, in order: the JSON objects have exactly these keys, the CSV table these
// columns.
const base::Fields<ExperimentComparison>& ExperimentComparisonFields();
// The whole summary: the training statistics inline with total_runs, and "test" (whose arms have no
// curve).
const base::Fields<ExperimentSummaryRecord>& ExperimentSummaryFields();
// One job of an experiment as its resource lists it (the API's ExperimentJob), declared once
// (base/fields.h): the JSON of a run (Write; its algorithm and history are left out) and its OpenAPI schema
// (RecordSchema).
const base::Fields<ExperimentRun>& ExperimentRunFields();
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
// columns those of ExperimentComparisonFields().
std::string ExperimentComparisonsCsv(const nlohmann::json& summary);

}  // namespace jobs
