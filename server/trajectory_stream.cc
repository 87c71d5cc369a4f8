#include "server/trajectory_stream.h"

#include "server/runner.h"

namespace server {

FrameStream::FrameStream(Runner& runner, TrajectoryPlan plan) {
  thread_ = std::thread([this, &runner, plan = std::move(plan)] {
    runner.RunOnPool([&](std::stop_token shutdown) {
      // Either the daemon stopping or this stream's end stops the simulation.
      const std::stop_callback on_shutdown(shutdown, [this] {
        stop_.request_stop();
        std::lock_guard lock(mutex_);
        changed_.notify_all();
      });
      const std::stop_token stop = stop_.get_token();
      const sim::Evaluation evaluation = sim::StreamTrajectory(
          plan.robot, plan.condition, plan.episode, plan.policy, plan.seed, plan.fps,
          [&](const sim::Frame& frame) {
            std::unique_lock lock(mutex_);
            // A slow reader slows the simulation down rather than letting frames pile up.
            changed_.wait(lock, [&] { return queue_.size() < kFrameQueueCapacity || stop.stop_requested(); });
            if (stop.stop_requested()) return;
            queue_.push_back(frame);
            changed_.notify_all();
          },
          stop, sim::DrawGoal(plan.task, plan.seed));
      std::lock_guard lock(mutex_);
      stopped_ = evaluation.stopped;
    });
    std::lock_guard lock(mutex_);
    ended_ = true;
    changed_.notify_all();
  });
}

FrameStream::~FrameStream() {
  stop_.request_stop();
  {
    std::lock_guard lock(mutex_);
    changed_.notify_all();
  }
  thread_.join();
}

FrameStream::Batch FrameStream::Next(std::chrono::milliseconds wait) {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, wait, [this] { return !queue_.empty() || ended_; });
  Batch batch;
  batch.frames.assign(queue_.begin(), queue_.end());
  queue_.clear();
  batch.ended = ended_;
  batch.stopped = stopped_;
  changed_.notify_all();
  return batch;
}

}  // namespace server
