// The daemon's runner (server/runner.cc) on a real store: what it records between commits.
#include "server/runner.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "jobs/spec.h"
#include "server/metrics.h"
#include "store/store.h"

namespace server {
namespace {

TEST(RunnerTest, ARunningJobsHeartbeatAdvancesWhileItsFirstGenerationRuns) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("tensegrity-runner-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto store = store::Store::Open((dir / "t.db").string());
  ASSERT_TRUE(store.ok()) << store.error().message;
  // One generation of 20 episodes of 30 s on one thread: seconds, against a heartbeat every 50 ms.
  auto spec = jobs::ParseJobSpec(nlohmann::json::parse(
      R"({"algorithm": {"name": "random", "samples": 20}, "episode": {"duration_s": 30},
          "budget": {"generations": 1}})"));
  ASSERT_TRUE(spec.ok()) << base::Describe(spec.error());
  store::NewJob job;
  job.name = "heartbeat";
  job.spec = jobs::ToJson(*spec);
  const int64_t id = (*store)->CreateJob(job).value().id;

  Metrics metrics;
  RunnerOptions options;
  options.threads = 1;
  options.heartbeat_interval = std::chrono::milliseconds(50);
  Runner runner(options, **store, metrics);
  runner.Start();
  std::optional<std::string> first;
  std::optional<std::string> later;
  for (int i = 0; i < 1000 && !later; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const store::JobRecord now = (*store)->GetJob(id).value();
    if (now.state != store::JobState::kRunning || !now.heartbeat_at) continue;
    ASSERT_EQ(now.progress.generation, 0) << "the generation ended before the test saw a heartbeat";
    if (!first) first = now.heartbeat_at;
    if (*now.heartbeat_at > *first) later = now.heartbeat_at;
  }
  EXPECT_TRUE(first) << "the job never ran";
  EXPECT_TRUE(later) << "the heartbeat stayed at " << first.value_or("none");
  EXPECT_TRUE(runner.Stop(5000));
  store->reset();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace server
