// The optimisers on the real simulator, through the one wiring the daemon and `tensegrity optimize`
// share (jobs/job.h), with short episodes so that each test takes seconds.
#include "jobs/job.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stop_token>
#include <vector>

#include "optim/optimizer.h"
#include "sim/policy.h"

namespace jobs {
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

// The daemon's path without the daemon: JobRun::Run, one commit a generation, until it is done.
std::vector<store::GenerationCommit> RunToTheEnd(JobRun& run) {
  std::vector<store::GenerationCommit> commits;
  auto ran = run.Run([&](store::GenerationCommit&& commit) {
    commits.push_back(std::move(commit));
    return true;
  });
  if (!ran.ok()) ADD_FAILURE() << ran.error().message;
  return commits;
}

// Runs `resumed` (rebuilt from the checkpoint of commits[from - 1]) to its end and expects each of its
// commits to be the uninterrupted run's, wall time aside.
void ExpectContinuesAs(JobRun& resumed, const std::vector<store::GenerationCommit>& commits, size_t from) {
  const std::vector<store::GenerationCommit> rest = RunToTheEnd(resumed);
  ASSERT_EQ(rest.size(), commits.size() - from);
  for (size_t g = from; g < commits.size(); ++g) {
    const store::GenerationCommit* commit = &rest[g - from];
    nlohmann::json got = base::HistoryRowJson(commit->stats, 0.0),
                   want = base::HistoryRowJson(commits[g].stats, 0.0);
    got.erase("wall_s");
    want.erase("wall_s");
    EXPECT_EQ(got, want) << "generation " << g + 1;
    EXPECT_EQ(commit->checkpoint->state, commits[g].checkpoint->state);
    ASSERT_EQ(commit->best_policy.has_value(), commits[g].best_policy.has_value());
    if (commit->best_policy) {
      EXPECT_EQ(commit->best_policy->policy, commits[g].best_policy->policy);
    }
  }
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

TEST(JobTest, WaveGridBaselineMovesTheRobotMeasurably) {
  const JobSpec spec = Spec(
      {{"algorithm", {{"name", "wave_grid"}, {"grid", {4, 4}}}}, {"episode", kShortEpisode}, {"seed", 1}});
  auto result = RunJobLocally(spec, 2, nullptr);
  ASSERT_TRUE(result.ok());
  // A robot at rest drifts under 1 cm/s (tests/sim/world_test.cc), i.e. under 4 cm in 4 s of control; the
  // best travelling wave must move it at least 25 times that.
  EXPECT_GT((*result)["history"].back()["best_so_far_m"].get<double>(), 1.0) << (*result)["history"].dump();
  EXPECT_FALSE((*result)["best"].is_null());
}

TEST(JobTest, TheHandSetControllerIsEvaluatedOnceAsGiven) {
  const JobSpec spec =
      Spec({{"algorithm", {{"name", "handcoded"}}}, {"episode", kShortEpisode}, {"seed", 1}});
  auto result = RunJobLocally(spec, 2, nullptr);
  ASSERT_TRUE(result.ok());
  // One generation of one episode, whose best is sim's hand-set policy at omega 4 rad/s, direction 0.
  ASSERT_EQ((*result)["history"].size(), 1u) << (*result)["history"].dump();
  EXPECT_EQ((*result)["history"][0]["evaluations"], 1);
  const sim::Policy hand_set = sim::HandcodedPolicy(spec.robot, 4.0, 0.0);
  EXPECT_EQ((*result)["best"]["cables"], sim::ToJson(hand_set, spec.robot).at("cables"));
  EXPECT_EQ((*result)["best"]["reduced_genome"], nlohmann::json({4.0 / sim::kOmegaMax_rad_s, 0.0}));
}

TEST(JobTest, TheHandSetOmegaIsTheLargestWholeRadPerSecondUnderTheMotorLimit) {
  // docs/algorithms.md's rule: the peak rest-length speed A omega of the hand-set amplitude A (0.2 l_g,
  // 1.22 m on the default robot) stays under the motor limit (5 m/s) at 4 rad/s and not at 5 rad/s.
  const JobSpec spec = Spec({{"algorithm", {{"name", "handcoded"}}}});
  const double omega_rad_s = optim::ToJson(spec.algorithm).at("omega_rad_s");
  EXPECT_EQ(omega_rad_s, std::floor(omega_rad_s));
  const double amplitude_m = sim::HandcodedPolicy(spec.robot, omega_rad_s, 0.0).cables[0].A_m;
  EXPECT_LT(amplitude_m * omega_rad_s, spec.condition.max_speed_m_s);
  EXPECT_GE(amplitude_m * (omega_rad_s + 1), spec.condition.max_speed_m_s);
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

TEST(JobTest, NloptCheckpointsStayConstantSizeAndResumeByReplayingTheirEvaluations) {
  // The daemon's path without the daemon: each generation is one commit. NLopt's checkpoints do not grow (its
  // evaluations travel in the commit, for the store's table), and a run rebuilt from the checkpoint of
  // generation 3 plus the evaluations of generations 1-3 continues bit for bit.
  const JobSpec spec =
      Spec({{"algorithm", {{"name", "nlopt"}, {"nlopt_algorithm", "LN_SBPLX"}, {"samples", 4}}},
            {"budget", {{"generations", 6}}},
            {"episode", {{"settle_s", 0.5}, {"duration_s", 1}}},
            {"seed", 4}});
  EpisodePool pool(2);
  auto whole = JobRun::Create(spec, pool, nullptr, std::nullopt, {}, {}, nullptr);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  const std::vector<store::GenerationCommit> commits = RunToTheEnd(**whole);
  ASSERT_EQ(commits.size(), 6u);
  std::vector<base::EvaluationRecord> first_three;
  for (size_t g = 0; g < commits.size(); ++g) {
    EXPECT_EQ(commits[g].stats.generation, static_cast<int64_t>(g) + 1);
    ASSERT_EQ(commits[g].evaluations.size(), 4u);
    EXPECT_EQ(commits[g].checkpoint->schema_version, optim::kStateSchemaVersion);
    const size_t size = nlohmann::json::to_msgpack(commits[g].checkpoint->state).size();
    const size_t first = nlohmann::json::to_msgpack(commits[0].checkpoint->state).size();
    EXPECT_LE(size, first + 16) << "generation " << g + 1;
    if (g < 3)
      first_three.insert(first_three.end(), commits[g].evaluations.begin(), commits[g].evaluations.end());
  }

  auto resumed = JobRun::Create(spec, pool, nullptr, commits[2].checkpoint->state, first_three, {}, nullptr);
  ASSERT_TRUE(resumed.ok()) << resumed.error().message;
  ExpectContinuesAs(**resumed, commits, 3);
  // Without its evaluations the checkpoint does not load.
  auto bare = JobRun::Create(spec, pool, nullptr, commits[2].checkpoint->state, {}, {}, nullptr);
  ASSERT_FALSE(bare.ok());
  EXPECT_EQ(bare.error().code, ErrorCode::kInvalidState);
}

TEST(JobTest, AGridJobStoredAsHandcodedByAnEarlierVersionResumesAsWaveGrid) {
  // An earlier version called the grid search handcoded: its stored spec and checkpoints name it so.
  // Rebuilt from them (the runner reads the spec with JobSpecFromStored), the run continues as the
  // uninterrupted wave_grid run.
  const JobSpec spec = Spec({{"algorithm", {{"name", "wave_grid"}, {"grid", {2, 3}}, {"samples", 2}}},
                             {"episode", {{"settle_s", 0.5}, {"duration_s", 1}}},
                             {"seed", 3}});
  EpisodePool pool(2);
  auto whole = JobRun::Create(spec, pool, nullptr, std::nullopt, {}, {}, nullptr);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  const std::vector<store::GenerationCommit> commits = RunToTheEnd(**whole);
  ASSERT_EQ(commits.size(), 3u);
  nlohmann::json stored = ToJson(spec), checkpoint = commits[0].checkpoint->state;
  stored["algorithm"]["name"] = "handcoded";
  checkpoint["algorithm"]["name"] = "handcoded";
  auto old = JobSpecFromStored(stored);
  ASSERT_TRUE(old.ok()) << old.error().message;
  auto resumed = JobRun::Create(*old, pool, nullptr, checkpoint, {}, {}, nullptr);
  ASSERT_TRUE(resumed.ok()) << resumed.error().message;
  ExpectContinuesAs(**resumed, commits, 1);
  EXPECT_TRUE((*resumed)->Done());
}

TEST(JobTest, AStoppedRunReportsStoppedAndAWaveGridBestIsTyped) {
  // A stop raised before a generation gives kStopped (never a failure); the hand-coded best carries its
  // reduced genome (the crash of the untyped hand-off).
  const JobSpec spec = Spec({{"algorithm", {{"name", "wave_grid"}, {"grid", {2, 2}}, {"samples", 2}}},
                             {"episode", {{"settle_s", 0.5}, {"duration_s", 1}}},
                             {"seed", 2}});
  EpisodePool pool(2);
  std::stop_source stop;
  auto run = JobRun::Create(spec, pool, nullptr, std::nullopt, {}, stop.get_token(), nullptr);
  ASSERT_TRUE(run.ok());
  // One generation (the callback stops the run after it), then a stop before the next.
  std::optional<store::GenerationCommit> commit;
  auto first = (*run)->Run([&](store::GenerationCommit&& c) {
    commit = std::move(c);
    return false;
  });
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_FALSE(*first);
  ASSERT_TRUE(commit);
  ASSERT_TRUE(commit->best_policy);
  EXPECT_TRUE(commit->best_policy->policy.contains("reduced_genome"));
  EXPECT_FALSE(commit->best_policy->policy.contains("genome"));
  EXPECT_EQ(commit->best_policy->generation, 1);
  stop.request_stop();
  auto stopped = (*run)->Run([](store::GenerationCommit&&) { return true; });
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.error().code, ErrorCode::kCancelled);
}

}  // namespace
}  // namespace jobs
