// Smoke test of the overhead benchmark: it runs for every algorithm and reports the documented fields.
// Timings are the benchmark's business and are not asserted (STYLE.md §7, DESIGN.md §15).
#include "bench/optim_overhead.h"

#include <gtest/gtest.h>

#include <cmath>

#include "optim/config.h"

namespace {

TEST(OptimOverheadTest, ReportsEveryAlgorithmWithTheDocumentedFields) {
  const nlohmann::json report = tensegrity::bench::MeasureOptimizerOverhead(1.0, 2);
  EXPECT_EQ(report["seconds_per_evaluation"], 1.0);
  ASSERT_TRUE(report["algorithms"].is_array());
  // random, 2 centralized, 5 ccea, wave_grid, cmaes and each NLopt algorithm.
  EXPECT_EQ(report["algorithms"].size(), 10u + optim::kNloptAlgorithmNames.size());
  for (const auto& row : report["algorithms"]) {
    for (const char* key : {"label", "algorithm", "dimension", "evaluations_per_generation", "ask_s",
                            "tell_s", "save_s", "overhead_s", "evaluation_s", "ratio", "negligible"}) {
      EXPECT_TRUE(row.contains(key)) << row["label"] << " " << key;
    }
    EXPECT_GT(row["evaluations_per_generation"].get<double>(), 0.0);
    // evaluation_s = evaluations per generation x 1 s.
    EXPECT_EQ(row["evaluation_s"].get<double>(), row["evaluations_per_generation"].get<double>());
    EXPECT_TRUE(std::isfinite(row["ratio"].get<double>()));
  }
}

}  // namespace
