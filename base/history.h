// The records of a run that every module shares (DESIGN.md §12): the history row of one generation and
// one evaluation of a candidate, with the history row's one declaration (HistoryRowFields), from which
// its JSON, its CSV and its OpenAPI schema are all derived. optim computes them, the store commits and
// reads them, the server and the CLI write them out.
//
// Generation numbers count from 1: generation N is the N-th generation of a run, the one after which
// the optimiser has completed N generations (optim::Optimizer::generation() == N). The 0-based index
// N - 1 appears only inside optim, in the evaluation seeds (optim::EvaluationSeed) and in
// optim::Best::generation.
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "base/fields.h"

namespace base {

// One row of a job's history. Scores are in the objective's unit (metres for the robot).
struct GenerationStats {
  // The generation this row describes (from 1), the episodes told after it (cumulative, repeats
  // included) and the episodes spent on re-evaluating new bests (cumulative; noisy problems only).
  int64_t generation = 0;
  int64_t evaluations = 0;
  int64_t reevaluations = 0;
  // This generation's best score, the reported best after it (under noise its re-evaluated mean, else
  // the best score told), and this generation's mean, median (mean of the middle two for an even count)
  // and worst score.
  double best_m = 0.0;
  double best_so_far_m = 0.0;
  double mean_m = 0.0;
  double median_m = 0.0;
  double worst_m = 0.0;
  // Wall-clock seconds the generation took (the only field that is not deterministic).
  double wall_s = 0.0;
};

// One evaluated candidate: its generation (from 1), its index among the candidates of that generation
// (from 0), the normalised genome, its score (the mean of its repeats) and the seed of its first episode.
struct EvaluationRecord {
  int64_t generation = 0;
  int64_t idx = 0;
  std::vector<double> genome;
  double score = 0.0;
  uint64_t seed = 0;
};

// The Froude number of a distance covered in a run whose Froude factor is froude_per_m2
// (sim::FroudePerSquareMetre: d^2 x 1 / (T^2 g R)). The one product behind every Froude number: the
// evaluations', the history rows'.
inline double FroudeNumber(double distance_m, double froude_per_m2) {
  return distance_m * distance_m * froude_per_m2;
}

// One row of a job's history as the API writes it (GET /v1/jobs/{id}/history, JSON and CSV): the
// generation's statistics, then two derived columns, the Froude numbers of best_m and best_so_far_m
// (FroudeNumber with the run's froude_per_m2, 1 / (T^2 g R) for a distance covered in control time T), so
// that every distance of a history has its Froude number beside it (docs/model.md, "How fast this ball
// can roll").
struct HistoryRow {
  GenerationStats stats;
  double best_froude_number = 0.0;         // [-]
  double best_so_far_froude_number = 0.0;  // [-]
};

// The history row of `stats` in a run whose Froude factor is froude_per_m2 (0 where there is no robot).
inline HistoryRow MakeHistoryRow(const GenerationStats& stats, double froude_per_m2) {
  return {stats, FroudeNumber(stats.best_m, froude_per_m2), FroudeNumber(stats.best_so_far_m, froude_per_m2)};
}

// The fields of GenerationStats as a record, in the history's column order; a figure that is not finite
// is null (NumberOrNull).
inline const Fields<GenerationStats>& GenerationStatsFields() {
  constexpr double kBig = std::numeric_limits<double>::max();
  constexpr int64_t kMaxCount = std::numeric_limits<int64_t>::max();
  static const Fields<GenerationStats> fields = [] {
    Fields<GenerationStats> f("The statistics of one generation (DESIGN.md §12).");
    f.Integer("generation", &GenerationStats::generation, 1, kMaxCount, "", "the generation, from 1")
        .Integer("evaluations", &GenerationStats::evaluations, 0, kMaxCount, "",
                 "episodes evaluated for selection so far")
        .Integer("reevaluations", &GenerationStats::reevaluations, 0, kMaxCount, "",
                 "re-evaluation episodes so far")
        .NumberOrNull("best_m", &GenerationStats::best_m, -kBig, kBig, "m",
                      "the best fitness of this generation")
        .NumberOrNull("best_so_far_m", &GenerationStats::best_so_far_m, -kBig, kBig, "m",
                      "the best fitness up to this generation")
        .NumberOrNull("mean_m", &GenerationStats::mean_m, -kBig, kBig, "m", "mean fitness of this generation")
        .NumberOrNull("median_m", &GenerationStats::median_m, -kBig, kBig, "m",
                      "median fitness of this generation")
        .NumberOrNull("worst_m", &GenerationStats::worst_m, -kBig, kBig, "m",
                      "worst fitness of this generation")
        .NumberOrNull("wall_s", &GenerationStats::wall_s, 0, kBig, "s",
                      "wall-clock seconds the generation took");
    return f;
  }();
  return fields;
}

// The history row's one declaration: GenerationStatsFields, then the two Froude numbers. It gives the
// JSON row (Write), the CSV header and rows (CsvHeader, AppendCsvRow), the column names (Names) and the
// OpenAPI schema HistoryRow (RecordSchema).
inline const Fields<HistoryRow>& HistoryRowFields() {
  constexpr double kBig = std::numeric_limits<double>::max();
  static const Fields<HistoryRow> fields = [] {
    Fields<HistoryRow> f(GenerationStatsFields().description());
    f.Embed(&HistoryRow::stats, GenerationStatsFields())
        .NumberOrNull("best_froude_number", &HistoryRow::best_froude_number, 0, kBig, "",
                      "the Froude number v^2 / (g R) of best_m's mean speed (docs/model.md)")
        .NumberOrNull("best_so_far_froude_number", &HistoryRow::best_so_far_froude_number, 0, kBig, "",
                      "the Froude number of best_so_far_m");
    return f;
  }();
  return fields;
}

// The JSON row of `stats` in a run whose Froude factor is froude_per_m2 (HistoryRowFields); a value that
// is not finite is null.
inline nlohmann::json HistoryRowJson(const GenerationStats& stats, double froude_per_m2) {
  return HistoryRowFields().Write(MakeHistoryRow(stats, froude_per_m2));
}
inline nlohmann::json HistoryJson(std::span<const GenerationStats> rows, double froude_per_m2) {
  nlohmann::json out = nlohmann::json::array();
  for (const GenerationStats& row : rows) out.push_back(HistoryRowJson(row, froude_per_m2));
  return out;
}

// The history's CSV header line: the names of HistoryRowFields, in order.
inline std::string HistoryCsvHeader() { return HistoryRowFields().CsvHeader(); }

// Appends one CSV line per row to `out` (HistoryRowFields().AppendCsvRow). Numbers are written in the
// shortest form that reads back exactly (std::to_chars), as the JSON has them; a value that is not
// finite is an empty field (null in the JSON).
inline void AppendHistoryCsvRows(std::span<const GenerationStats> rows, double froude_per_m2,
                                 std::string& out) {
  for (const GenerationStats& row : rows)
    HistoryRowFields().AppendCsvRow(MakeHistoryRow(row, froude_per_m2), out);
}

// The history as CSV: the header line, then one line per row.
inline std::string HistoryCsv(std::span<const GenerationStats> rows, double froude_per_m2) {
  std::string out = HistoryCsvHeader();
  AppendHistoryCsvRows(rows, froude_per_m2, out);
  return out;
}

}  // namespace base
