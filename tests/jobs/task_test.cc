// Evaluation tasks (jobs/task.h): the messages' wire form round-trips bit for bit and refuses bad
// input, a set-up survives its text form, and a job whose every evaluation travels as a task (a loopback
// remote evaluator that encodes, decodes and runs it on its own threads, as an MPI evaluator rank does)
// gives the history, best and evaluation records of the in-process run.
#include "jobs/task.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>

#include "jobs/job.h"
#include "optim/evaluator.h"

namespace jobs {
namespace {

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

TaskMessage SampleTask() {
  TaskMessage task;
  task.id = 0x0123456789abcdefull;
  task.key = 42;
  task.reset = true;
  task.setup = std::string("{\"robot\":{}}\0binary", 19);
  task.genome = {0.1,      -0.0,      std::numeric_limits<double>::quiet_NaN(),
                 HUGE_VAL, -HUGE_VAL, std::numeric_limits<double>::denorm_min()};
  task.seed = ~uint64_t{0};
  return task;
}

ResultMessage SampleResult() {
  ResultMessage result;
  result.id = 7;
  result.status = TaskStatus::kFailed;
  result.evaluation.distance_m = 1.0 / 3.0;
  result.evaluation.final_com_m = {-0.0, 2.5, std::numeric_limits<double>::quiet_NaN()};
  result.evaluation.face_changes = -3;
  result.evaluation.obstacles_touched = 12;
  result.evaluation.noise_rest_length_dev_rel = 1e-300;
  result.evaluation.goal_heading_rad = -std::numbers::pi;
  result.evaluation.heading_displacement_m = -1.0 / 7.0;
  result.evaluation.target_progress_m = std::numeric_limits<double>::denorm_min();
  result.evaluation.stable = false;
  result.evaluation.stopped = true;
  result.evaluation.seed = 99;
  result.seconds = 0.125;
  result.error = "boom";
  return result;
}

TEST(TaskMessageTest, EveryMessageRoundTripsBitForBit) {
  const std::string task_bytes = EncodeMessage(SampleTask());
  auto task = DecodeMessage(task_bytes);
  ASSERT_TRUE(task && std::holds_alternative<TaskMessage>(*task));
  const auto& t = std::get<TaskMessage>(*task);
  const TaskMessage expected = SampleTask();
  EXPECT_EQ(t.id, expected.id);
  EXPECT_EQ(t.key, expected.key);
  EXPECT_EQ(t.reset, expected.reset);
  EXPECT_EQ(t.setup, expected.setup);
  EXPECT_EQ(t.seed, expected.seed);
  ASSERT_EQ(t.genome.size(), expected.genome.size());
  for (size_t i = 0; i < t.genome.size(); ++i) EXPECT_EQ(Bits(t.genome[i]), Bits(expected.genome[i])) << i;
  EXPECT_EQ(EncodeMessage(*task), task_bytes);

  const std::string result_bytes = EncodeMessage(SampleResult());
  auto result = DecodeMessage(result_bytes);
  ASSERT_TRUE(result && std::holds_alternative<ResultMessage>(*result));
  const auto& r = std::get<ResultMessage>(*result);
  EXPECT_EQ(r.status, TaskStatus::kFailed);
  EXPECT_EQ(Bits(r.evaluation.distance_m), Bits(1.0 / 3.0));
  EXPECT_EQ(Bits(r.evaluation.final_com_m[0]), Bits(-0.0));
  EXPECT_TRUE(std::isnan(r.evaluation.final_com_m[2]));
  EXPECT_EQ(r.evaluation.face_changes, -3);
  EXPECT_EQ(r.evaluation.obstacles_touched, 12);
  EXPECT_EQ(Bits(r.evaluation.goal_heading_rad), Bits(-std::numbers::pi));
  EXPECT_EQ(Bits(r.evaluation.heading_displacement_m), Bits(-1.0 / 7.0));
  EXPECT_EQ(Bits(r.evaluation.target_progress_m), Bits(std::numeric_limits<double>::denorm_min()));
  EXPECT_FALSE(r.evaluation.stable);
  EXPECT_TRUE(r.evaluation.stopped);
  EXPECT_EQ(r.evaluation.seed, 99u);
  EXPECT_EQ(r.seconds, 0.125);
  EXPECT_EQ(r.error, "boom");
  EXPECT_EQ(EncodeMessage(*result), result_bytes);

  auto hello = DecodeMessage(EncodeMessage(HelloMessage{3}));
  ASSERT_TRUE(hello && std::holds_alternative<HelloMessage>(*hello));
  EXPECT_EQ(std::get<HelloMessage>(*hello).threads, 3);
  auto cancel = DecodeMessage(EncodeMessage(CancelMessage{5}));
  ASSERT_TRUE(cancel && std::holds_alternative<CancelMessage>(*cancel));
  EXPECT_EQ(std::get<CancelMessage>(*cancel).id, 5u);
  auto stop = DecodeMessage(EncodeMessage(StopMessage{}));
  EXPECT_TRUE(stop && std::holds_alternative<StopMessage>(*stop));
  // The watchdog's ping (both ways): the type byte alone.
  EXPECT_EQ(EncodeMessage(PingMessage{}), std::string(1, '\x06'));
  auto ping = DecodeMessage(EncodeMessage(PingMessage{}));
  EXPECT_TRUE(ping && std::holds_alternative<PingMessage>(*ping));
  EXPECT_FALSE(DecodeMessage(EncodeMessage(PingMessage{}) + 'x'));
}

TEST(TaskMessageTest, ASetUpNestedTooDeepIsRefusedNotParsedDeep) {
  // The set-up text is JSON read by base::ParseJson: nesting past 64 levels is an error naming the set-up.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  auto setup = DecodeSetup(deep);
  ASSERT_FALSE(setup.ok());
  EXPECT_EQ(setup.error().field, "setup");
  EXPECT_EQ(setup.error().message, "nests deeper than 64 levels of objects and arrays");
}

TEST(TaskMessageTest, BadInputIsRefused) {
  EXPECT_FALSE(DecodeMessage(""));
  EXPECT_FALSE(DecodeMessage(std::string(1, '\0')));
  EXPECT_FALSE(DecodeMessage("\x09"));  // unknown type
  // Every truncation of a valid message, and one byte too many.
  for (const std::string& bytes : {EncodeMessage(SampleTask()), EncodeMessage(SampleResult())}) {
    for (size_t n = 0; n < bytes.size(); ++n) EXPECT_FALSE(DecodeMessage(bytes.substr(0, n))) << n;
    EXPECT_FALSE(DecodeMessage(bytes + 'x'));
  }
  // A boolean other than 0 or 1 (the task's reset flag: type, id, key, then the flag).
  std::string task = EncodeMessage(SampleTask());
  task[1 + 8 + 8] = 2;
  EXPECT_FALSE(DecodeMessage(task));
  // An unknown status (the result's: type, id, then the status).
  std::string result = EncodeMessage(SampleResult());
  result[1 + 8] = 3;
  EXPECT_FALSE(DecodeMessage(result));
  // A set-up length past the limit, and a genome count past the message.
  TaskMessage empty;
  std::string huge = EncodeMessage(empty);
  const size_t setup_length = 1 + 8 + 8 + 1;
  for (int i = 0; i < 4; ++i) huge[setup_length + i] = '\xff';
  EXPECT_FALSE(DecodeMessage(huge));
  std::string genes = EncodeMessage(empty);
  genes[setup_length + 4] = '\x10';  // 16 genes announced, none there
  EXPECT_FALSE(DecodeMessage(genes));
  // A hello of no threads.
  EXPECT_FALSE(DecodeMessage(EncodeMessage(HelloMessage{0})));
}

// Short episodes: each evaluation takes milliseconds.
const nlohmann::json kTinyEpisode = {{"settle_s", 0.1}, {"duration_s", 0.5}};

JobSpec Spec(const nlohmann::json& j) {
  auto spec = ParseJobSpec(j);
  EXPECT_TRUE(spec.ok()) << j.dump();
  return *spec;
}

TEST(TaskSetupTest, ASetupSurvivesItsTextAndRunsBitForBit) {
  const JobSpec spec =
      Spec({{"algorithm", {{"name", "random"}}}, {"condition", "noise:0.05"}, {"episode", kTinyEpisode}});
  TaskSetup setup;
  setup.robot = spec.robot;
  setup.condition = spec.condition;
  setup.episode = spec.episode;
  const EncodedSetup encoded = EncodeSetup(setup);
  auto decoded = DecodeSetup(encoded.text);
  ASSERT_TRUE(decoded.ok()) << decoded.error().field << ": " << decoded.error().message;
  EXPECT_EQ(EncodeSetup(*decoded).text, encoded.text);
  EXPECT_EQ(EncodeSetup(*decoded).key, encoded.key);
  const std::vector<double> genome(sim::kGenomeSize, 0.3);
  EXPECT_EQ(TaskGenomeError(*decoded, genome), std::nullopt);
  EXPECT_NE(TaskGenomeError(*decoded, std::vector<double>(3, 0.3)), std::nullopt);
  const sim::Evaluation here = RunTask(setup, genome, 5, nullptr, {});
  const sim::Evaluation there = RunTask(*decoded, genome, 5, nullptr, {});
  EXPECT_EQ(Bits(here.distance_m), Bits(there.distance_m));
  EXPECT_EQ(Bits(here.energy_J), Bits(there.energy_J));

  EXPECT_FALSE(DecodeSetup("not json").ok());
  EXPECT_FALSE(DecodeSetup("[]").ok());
  EXPECT_FALSE(DecodeSetup(R"({"robot": {}, "condition": {}})").ok());
  nlohmann::json bad = nlohmann::json::parse(encoded.text);
  bad["reduced_genome"] = "yes";
  EXPECT_FALSE(DecodeSetup(bad.dump()).ok());
}

TEST(TaskSetupTest, ATasksGoalTravelsWithItsSetupAndIsDrawnPerSeed) {
  const JobSpec spec = Spec({{"algorithm", {{"name", "random"}}}, {"episode", kTinyEpisode}});
  TaskSetup setup;
  setup.robot = spec.robot;
  setup.episode = spec.episode;
  setup.task.kind = base::TaskKind::kTarget;
  setup.task.goal_headings = 4;
  setup.task.heading_jitter_rad = 0.1;
  setup.task.target_distance_m = 7.5;
  const EncodedSetup encoded = EncodeSetup(setup);
  auto decoded = DecodeSetup(encoded.text);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded->task, setup.task);
  // The same goal on both sides: the same figures, bit for bit; another seed draws another heading.
  const std::vector<double> genome(sim::kGenomeSize, 0.3);
  const sim::Evaluation here = RunTask(setup, genome, 5, nullptr, {});
  const sim::Evaluation there = RunTask(*decoded, genome, 5, nullptr, {});
  EXPECT_EQ(Bits(here.goal_heading_rad), Bits(sim::DrawGoal(setup.task, 5).heading_rad));
  EXPECT_EQ(Bits(here.goal_heading_rad), Bits(there.goal_heading_rad));
  EXPECT_EQ(Bits(here.target_progress_m), Bits(there.target_progress_m));
  EXPECT_EQ(Bits(here.heading_displacement_m), Bits(there.heading_displacement_m));
  EXPECT_NE(RunTask(setup, genome, 6, nullptr, {}).goal_heading_rad, here.goal_heading_rad);
  // A set-up text without a task (of an earlier version) measures the distance; a bad one is refused.
  nlohmann::json j = nlohmann::json::parse(encoded.text);
  j.erase("task");
  auto old = DecodeSetup(j.dump());
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->task, base::Task{});
  j["task"] = {{"kind", "sideways"}};
  auto bad = DecodeSetup(j.dump());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().field, "task.kind");
}

// An evaluator rank in this process: each task goes through its wire form (task message, set-up text
// decoded once per key, result message) and runs on its own pool, the way server/mpi.cc runs it.
class LoopbackEvaluator final : public RemoteEvaluator {
 public:
  int ranks() const override { return 2; }
  int slots() const override { return 2; }
  TaskOutcome Run(const EncodedSetup& setup, std::span<const double> genome, uint64_t seed,
                  std::stop_token stop) override {
    TaskMessage task;
    task.key = setup.key;
    task.setup = setup.text;
    task.genome.assign(genome.begin(), genome.end());
    task.seed = seed;
    const auto received = DecodeMessage(EncodeMessage(task));
    const auto& t = std::get<TaskMessage>(*received);
    std::shared_ptr<const TaskSetup> held;
    {
      std::lock_guard lock(mutex_);
      auto& slot = setups_[t.key];
      if (!slot) {
        auto decoded = DecodeSetup(t.setup);
        if (!decoded.ok()) return TaskOutcome{TaskStatus::kFailed, {}, 0, 1, decoded.error().message};
        slot = std::make_shared<const TaskSetup>(*decoded);
      }
      held = slot;
      ++tasks_;
    }
    ResultMessage result;
    result.evaluation = RunTask(*held, t.genome, t.seed, &cache_, stop);
    result.status = result.evaluation.stopped ? TaskStatus::kStopped : TaskStatus::kOk;
    const auto back = DecodeMessage(EncodeMessage(result));
    const auto& r = std::get<ResultMessage>(*back);
    return TaskOutcome{r.status, r.evaluation, r.seconds, 1, r.error};
  }
  int tasks() {
    std::lock_guard lock(mutex_);
    return tasks_;
  }
  size_t setups() {
    std::lock_guard lock(mutex_);
    return setups_.size();
  }

 private:
  std::mutex mutex_;
  std::map<uint64_t, std::shared_ptr<const TaskSetup>> setups_;
  sim::SettledCache cache_;
  int tasks_ = 0;
};

// The generations of a job as the daemon steps them, without wall times.
nlohmann::json History(const JobSpec& spec, EpisodePool& pool, nlohmann::json* best) {
  sim::SettledCache cache;
  auto run = JobRun::Create(spec, pool, &cache, std::nullopt, {}, {}, nullptr);
  EXPECT_TRUE(run.ok());
  nlohmann::json history = nlohmann::json::array();
  if (!run.ok()) return history;
  auto ran = (*run)->Run([&](store::GenerationCommit&& generation) {
    nlohmann::json row = base::HistoryRowJson(generation.stats, 0.0);
    row.erase("wall_s");
    history.push_back(row);
    if (generation.best_policy) *best = generation.best_policy->policy;
    return true;
  });
  EXPECT_TRUE(ran.ok());
  return history;
}

TEST(RemoteEvaluationTest, AJobOfTasksGivesTheInProcessHistoryAndBest) {
  for (const char* algorithm : {"ccea", "centralized", "wave_grid"}) {
    nlohmann::json algo = {{"name", algorithm}};
    if (std::string(algorithm) == "ccea") algo["samples"] = 4;
    // A 2 x 2 grid, 2 points a generation: walked in the 2 generations of the budget.
    if (std::string(algorithm) == "wave_grid") {
      algo["grid"] = {2, 2};
      algo["samples"] = 2;
    }
    const JobSpec spec = Spec({{"algorithm", algo},
                               {"budget", {{"generations", 2}}},
                               {"condition", "noise:0.05"},
                               {"episode", kTinyEpisode},
                               {"seed", 4}});
    EpisodePool local(2);
    auto remote = std::make_shared<LoopbackEvaluator>();
    EpisodePool distributed(1, remote);
    EXPECT_EQ(distributed.size(), 2);
    nlohmann::json local_best, remote_best;
    const nlohmann::json local_history = History(spec, local, &local_best);
    const nlohmann::json remote_history = History(spec, distributed, &remote_best);
    EXPECT_EQ(remote_history, local_history) << algorithm;
    EXPECT_EQ(remote_best, local_best) << algorithm;
    EXPECT_GT(remote->tasks(), 0) << algorithm;
    EXPECT_EQ(remote->setups(), 1u) << algorithm;  // one set-up for the whole run
  }
}

TEST(RemoteEvaluationTest, AnEvaluationSweepOfTasksGivesTheInProcessRecords) {
  const JobSpec job = Spec({{"algorithm", {{"name", "random"}}}, {"episode", kTinyEpisode}});
  EvaluationSpec spec;
  spec.policy = {{"genome", std::vector<double>(sim::kGenomeSize, 0.4)}};
  spec.robot = job.robot;
  spec.condition = job.condition;
  spec.episode = job.episode;
  spec.seeds = {1, 2};
  for (double noise : {0.0, 0.1}) {
    EvaluationLevel level;
    level.field = "noise";
    level.value = noise;
    level.condition = job.condition;
    level.condition.noise = noise;
    spec.levels.push_back(level);
  }
  const std::vector<int64_t> indices = {0, 1, 2, 3};
  EpisodePool local(2);
  auto remote = std::make_shared<LoopbackEvaluator>();
  EpisodePool distributed(1, remote);
  auto here = EvaluateSeeds(spec, indices, local, nullptr, {}, nullptr);
  auto there = EvaluateSeeds(spec, indices, distributed, nullptr, {}, nullptr);
  ASSERT_TRUE(here.ok());
  ASSERT_TRUE(there.ok());
  EXPECT_EQ(nlohmann::json(*there), nlohmann::json(*here));
  EXPECT_EQ(remote->tasks(), 4);
  EXPECT_EQ(remote->setups(), 2u);  // one per level
}

}  // namespace
}  // namespace jobs
