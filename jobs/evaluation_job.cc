#include "jobs/evaluation_job.h"

#include <cmath>
#include <vector>

#include "base/wire.h"
#include "optim/stats.h"

namespace jobs {

namespace {

constexpr auto& Figure = base::FiniteOrNull;  // a figure that is not defined (NaN) is null

// The values of `key` over `rows` (a missing or non-numeric value counts as NaN).
std::vector<double> Column(const std::vector<const nlohmann::json*>& rows, const char* key) {
  std::vector<double> values;
  values.reserve(rows.size());
  for (const nlohmann::json* row : rows) {
    const auto it = row->find(key);
    values.push_back(it != row->end() && it->is_number() ? it->get<double>() : NAN);
  }
  return values;
}

using base::CsvCell;

}  // namespace

nlohmann::json SummaryJson(const optim::SampleSummary& s) {
  nlohmann::json j = {{"n", s.n}};
  for (const optim::SummaryFigure& figure : optim::kSummaryFigures) j[figure.name] = Figure(s.*figure.member);
  return j;
}

nlohmann::json EvaluationLevelSummaries(const EvaluationSpec& spec,
                                        std::span<const store::EvaluationResult> results) {
  nlohmann::json levels = EvaluationLevelsJson(spec);
  const size_t seeds = spec.seeds.size();
  for (size_t k = 0; k < levels.size(); ++k) {
    std::vector<const nlohmann::json*> rows;
    for (const store::EvaluationResult& r : results) {
      if (r.idx >= 0 && static_cast<size_t>(r.idx) / seeds == k) rows.push_back(&r.evaluation);
    }
    nlohmann::json& level = levels[k];
    level["seeds"] = seeds;
    level["runs"] = rows.size();
    const std::vector<double> distance = Column(rows, "distance_m");
    level["distance_m"] = SummaryJson(optim::Summarize(distance));
    std::vector<double> fitness = Column(rows, "fitness_m");
    for (size_t i = 0; i < fitness.size(); ++i) {
      if (!rows[i]->contains("fitness_m")) fitness[i] = distance[i];
    }
    level["fitness_m"] = SummaryJson(optim::Summarize(fitness));
    for (const LevelFigure& figure : kLevelFigures) {
      std::vector<double> column = Column(rows, figure.key);
      std::erase_if(column, [](double x) { return std::isnan(x); });
      const optim::SampleSummary summary = optim::Summarize(column);
      const bool mean = std::string_view(figure.statistic) == "mean";
      level[std::string(figure.key) + "_" + figure.statistic] = Figure(mean ? summary.mean : summary.max);
    }
    double stable = 0;
    for (const nlohmann::json* row : rows) stable += row->value("stable", false) ? 1.0 : 0.0;
    level["stable_fraction"] = rows.empty() ? nlohmann::json() : nlohmann::json(stable / double(rows.size()));
  }
  return levels;
}

std::string EvaluationCsv(const EvaluationSpec& spec, std::span<const store::EvaluationResult> results) {
  std::string out;
  for (const char* column : kEvaluationCsvColumns) {
    if (column != kEvaluationCsvColumns[0]) out += ',';
    out += column;
  }
  out += '\n';
  const size_t seeds = spec.seeds.size();
  for (const store::EvaluationResult& r : results) {
    const size_t k = static_cast<size_t>(r.idx) / seeds;
    const bool plain = spec.levels.empty() || k >= spec.levels.size();
    out += std::to_string(k);
    out += ',';
    out += plain ? "" : spec.levels[k].field;
    out += ',';
    out += plain ? "" : CsvCell(spec.levels[k].value);
    out += ',';
    out += std::to_string(r.seed);
    for (size_t c = 4; c < std::size(kEvaluationCsvColumns); ++c) {
      out += ',';
      const auto it = r.evaluation.find(kEvaluationCsvColumns[c]);
      if (it != r.evaluation.end()) out += CsvCell(*it);
    }
    out += '\n';
  }
  return out;
}

}  // namespace jobs
