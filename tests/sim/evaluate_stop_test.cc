// The stop token of Evaluate and RecordTrajectory: a raised token ends the episode early, marked
// stopped, and leaves nothing in the settled-state cache; an unraised one changes nothing.
#include <gtest/gtest.h>

#include <chrono>
#include <stop_token>
#include <thread>

#include "sim/evaluate.h"
#include "sim_test_util.h"

namespace sim {
namespace {

using testing::SameBits;

Episode Short() { return Episode{2.0, 4.0, 0.001}; }

Policy Wave(const RobotSpec& robot) { return HandcodedPolicy(robot, 4.0, 0.0); }

TEST(EvaluateStopTest, UnraisedTokenGivesTheSameResultBitForBit) {
  const RobotSpec robot;
  std::stop_source source;
  const Evaluation plain = Evaluate(robot, {}, Short(), Wave(robot), 1);
  const Evaluation with_token = Evaluate(robot, {}, Short(), Wave(robot), 1, nullptr, source.get_token());
  EXPECT_FALSE(with_token.stopped);
  EXPECT_TRUE(SameBits(plain, with_token));
}

TEST(EvaluateStopTest, RaisedTokenStopsTheSettleAndCachesNothing) {
  const RobotSpec robot;
  SettledCache cache;
  std::stop_source source;
  source.request_stop();
  const Evaluation stopped = Evaluate(robot, {}, Short(), Wave(robot), 1, &cache, source.get_token());
  EXPECT_TRUE(stopped.stopped);
  EXPECT_EQ(cache.size(), 0u);
  // The next, unstopped, evaluation settles for real and equals one without a cache.
  const Evaluation again = Evaluate(robot, {}, Short(), Wave(robot), 1, &cache);
  EXPECT_FALSE(again.stopped);
  EXPECT_EQ(cache.size(), 1u);
  EXPECT_TRUE(SameBits(again, Evaluate(robot, {}, Short(), Wave(robot), 1)));
}

TEST(EvaluateStopTest, RaisedTokenStopsTheControlPhase) {
  const RobotSpec robot;
  SettledCache cache;
  Evaluate(robot, {}, Short(), Wave(robot), 1, &cache);  // settled state cached: only control remains
  std::stop_source source;
  source.request_stop();
  const Evaluation stopped = Evaluate(robot, {}, Short(), Wave(robot), 1, &cache, source.get_token());
  EXPECT_TRUE(stopped.stopped);
  EXPECT_EQ(stopped.distance_m, 0.0);
}

TEST(EvaluateStopTest, TokenRaisedMidEpisodeEndsATrajectoryEarly) {
  const RobotSpec robot;
  // A 600 s episode takes several seconds of CPU; the stop comes 50 ms after the start.
  const Episode long_episode{1.0, 600.0, 0.001};
  std::stop_source source;
  std::jthread stopper([&source] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    source.request_stop();
  });
  const Trajectory t = RecordTrajectory(robot, {}, long_episode, Wave(robot), 1, 10, source.get_token());
  EXPECT_TRUE(t.evaluation.stopped);
  // Fewer frames than the full 601 s at 10 fps would give.
  EXPECT_LT(t.frames.size(), 6000u);
}

}  // namespace
}  // namespace sim
