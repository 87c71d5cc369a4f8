// Experiments (docs/experiments.md): a base job spec varied over arms, several seeded runs per arm.
// The request's parsing and expansion into validated job specs, and the statistics of the summary and
// its CSV tables (DESIGN.md §12). Pure: the store and the runner are the service's (server/service.h).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "base/history.h"
#include "optim/stats.h"
#include "server/problem.h"

namespace server {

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
// ("vary.algorithm.name[1]", "arms[2].set.condition.noise", else "base.<field>"). 422 otherwise.
Expected<ExperimentPlan> ParseExperimentRequest(const nlohmann::json& body);

// The JSON Schema of the request body (for the OpenAPI document).
nlohmann::json ExperimentRequestSchema();

// One job of an experiment as the summary needs it.
struct ExperimentRun {
  int64_t arm_index = 0;
  int64_t run = 0;
  std::string job_id;
  std::string state;  // the job's state name
  uint64_t seed = 0;
  std::optional<double> best_fitness_m;  // the job's own best (progress.best_fitness_m)
  int64_t generation = 0;                // the job's progress: generations committed
  int64_t evaluations = 0;               // and episodes evaluated
  std::vector<base::GenerationStats> history;
};

// The summary of DESIGN.md §12 over the completed runs: {"completed_runs", "total_runs", "arms": [{"arm",
// "arm_index", "set", "runs", "completed", "ci95_m" (the interval as a pair), "final_<figure>_m" for every
// figure of optim::kSummaryFigures ("final_mean_m", "final_sd_m", ...), "curve": {"evaluations":
// [...], "generations": [...]}}], "comparisons": [{"a", "b", ...}]} (every pair of arms, a before b).
// `arms` gives each arm's name and settings, by arm index. Figures that do not exist are null.
nlohmann::json ExperimentSummary(const std::vector<ExperimentArm>& arms,
                                 const std::vector<ExperimentRun>& runs);
// The key of a summary figure of the final fitness in an arm's row: "final_" + name + "_m".
std::string FinalFigureName(const optim::SummaryFigure& figure);

// The tidy CSV tables: "runs" (one row per arm and run) and "curves" (one row per arm, run and history
// row). Columns in docs/experiments.md.
std::string ExperimentRunsCsv(const std::vector<ExperimentArm>& arms, const std::vector<ExperimentRun>& runs);
std::string ExperimentCurvesCsv(const std::vector<ExperimentArm>& arms,
                                const std::vector<ExperimentRun>& runs);

}  // namespace server
