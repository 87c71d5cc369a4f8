// One policy's episode simulated on the episode pool for a streamed reply (GET
// /v1/policies/{id}/trajectory): the simulation hands each frame to a bounded queue, the reply takes them
// out and writes them, so that memory stays flat however long the episode, and a client that leaves
// ends the simulation (docs/http.md, "Trajectories").
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <stop_token>
#include <thread>
#include <vector>

#include "base/task.h"
#include "sim/evaluate.h"
#include "sim/policy.h"
#include "sim/robot.h"

namespace server {

class Runner;

// What one trajectory request simulates, validated.
struct TrajectoryPlan {
  sim::RobotSpec robot;
  sim::Condition condition;
  sim::Episode episode;
  sim::Policy policy;
  uint64_t seed = 0;
  double fps = 30.0;
  base::Task task;  // the policy's: the episode's goal is sim::DrawGoal(task, seed)
};

// Frames waiting between the simulation and the reply, past which the simulation waits for the reader.
inline constexpr size_t kFrameQueueCapacity = 256;

// Thread safety: Next() from one thread (the reply's); construction and destruction from that thread.
class FrameStream {
 public:
  // Starts simulating `plan` on `runner`'s episode pool (from a thread of its own, which waits for
  // the pool as an HTTP thread would).
  FrameStream(Runner& runner, TrajectoryPlan plan);
  // Stops the simulation (at its next stop check) and waits for it to end.
  ~FrameStream();
  FrameStream(const FrameStream&) = delete;
  FrameStream& operator=(const FrameStream&) = delete;

  // Frames recorded since the last call, oldest first, after waiting at most `wait` for one; `ended`
  // once the episode is over and every frame was taken, `stopped` when it ended early (the daemon is
  // stopping: the frames are incomplete).
  struct Batch {
    std::vector<sim::Frame> frames;
    bool ended = false;
    bool stopped = false;
  };
  Batch Next(std::chrono::milliseconds wait);

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<sim::Frame> queue_;  // guarded by mutex_
  bool ended_ = false;            // guarded by mutex_
  bool stopped_ = false;          // guarded by mutex_
  std::stop_source stop_;
  std::thread thread_;
};

}  // namespace server
