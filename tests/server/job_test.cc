// The optimisers on the real simulator, through the one wiring the daemon and `tensegrity optimize`
// share (server/job.h), with short episodes so that each test takes seconds.
#include "server/job.h"

#include <gtest/gtest.h>

namespace server {
namespace {

JobSpec Spec(const nlohmann::json& j) {
  auto spec = ParseJobSpec(j);
  EXPECT_TRUE(spec.ok());
  return *spec;
}

// 2 s of settling and 4 s of control: enough for a gait to move the robot by metres.
const nlohmann::json kShortEpisode = {{"settle_s", 2}, {"duration_s", 4}, {"dt_s", 0.001}};

nlohmann::json WithoutWallTime(nlohmann::json history) {
  for (auto& row : history) row.erase("wall_s");
  return history;
}

TEST(JobTest, ShortCceaRunImprovesOnItsGenerationZeroBest) {
  const JobSpec spec = Spec({{"algorithm", {{"name", "ccea"}, {"samples", 20}, {"fitness", "average"}}},
                             {"budget", {{"generations", 8}}},
                             {"episode", kShortEpisode},
                             {"seed", 3}});
  auto result = RunJobLocally(spec, 2, nullptr);
  ASSERT_TRUE(result.ok());
  const nlohmann::json& history = (*result)["history"];
  ASSERT_EQ(history.size(), 8u);
  const double first_best_m = history[0]["best_m"];
  const double final_best_m = history.back()["best_so_far_m"];
  EXPECT_GT(final_best_m, first_best_m) << history.dump();
  // best_so_far never decreases.
  for (size_t g = 1; g < history.size(); ++g) {
    EXPECT_GE(history[g]["best_so_far_m"].get<double>(), history[g - 1]["best_so_far_m"].get<double>());
  }
}

TEST(JobTest, HandcodedBaselineMovesTheRobotMeasurably) {
  const JobSpec spec = Spec(
      {{"algorithm", {{"name", "handcoded"}, {"grid", {4, 4}}}}, {"episode", kShortEpisode}, {"seed", 1}});
  auto result = RunJobLocally(spec, 2, nullptr);
  ASSERT_TRUE(result.ok());
  // A robot at rest drifts under 1 cm/s (tests/sim/world_test.cc), i.e. under 4 cm in 4 s of control; the
  // best travelling wave must move it at least 25 times that.
  EXPECT_GT((*result)["history"].back()["best_so_far_m"].get<double>(), 1.0) << (*result)["history"].dump();
  EXPECT_FALSE((*result)["best"].is_null());
}

TEST(JobTest, OneAndTwoThreadsGiveBitIdenticalRunsOnTheSimulator) {
  const JobSpec spec = Spec({{"algorithm", {{"name", "centralized"}}},
                             {"budget", {{"generations", 3}}},
                             {"condition", "noise:0.05"},
                             {"episode", kShortEpisode},
                             {"seed", 9}});
  auto one = RunJobLocally(spec, 1, nullptr);
  auto two = RunJobLocally(spec, 2, nullptr);
  ASSERT_TRUE(one.ok());
  ASSERT_TRUE(two.ok());
  EXPECT_EQ(WithoutWallTime((*one)["history"]), WithoutWallTime((*two)["history"]));
  EXPECT_EQ((*one)["best"]["genome"], (*two)["best"]["genome"]);
  EXPECT_EQ((*one)["best"]["fitness_m"], (*two)["best"]["fitness_m"]);
}

}  // namespace
}  // namespace server
