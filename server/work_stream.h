// Work that a request started, for a streamed reply (POST /v1/policies/{id}/test): it runs on a thread of
// its own, the reply waits for its result between writes (so that the wire notices a client that left),
// and destroying the stream stops the work and waits for it to end.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stop_token>
#include <thread>

#include "server/problem.h"

namespace server {

// Thread safety: Wait() from one thread (the reply's); construction and destruction from that thread.
class WorkStream {
 public:
  // The work gets a stop token that the destructor raises; it must end soon after and must not throw.
  using Work = std::function<Expected<nlohmann::json>(std::stop_token stop)>;
  explicit WorkStream(Work work);
  // Stops the work and waits for it to end.
  ~WorkStream();
  WorkStream(const WorkStream&) = delete;
  WorkStream& operator=(const WorkStream&) = delete;

  // The work's result once it ended, waiting at most `wait` for it; none while it runs.
  std::optional<Expected<nlohmann::json>> Wait(std::chrono::milliseconds wait);

 private:
  std::mutex mutex_;
  std::condition_variable ended_;
  std::optional<Expected<nlohmann::json>> result_;  // guarded by mutex_
  std::stop_source stop_;
  std::thread thread_;
};

}  // namespace server
