#include "server/work_stream.h"

#include <spdlog/spdlog.h>

namespace server {

WorkStream::WorkStream(Work work) {
  thread_ = std::thread([this, work = std::move(work)] {
    Expected<nlohmann::json> result = Internal();
    // No exception leaves the thread: the reply reports an internal error.
    try {
      result = work(stop_.get_token());
    } catch (const std::exception& e) {
      spdlog::error("exception in a request's work: {}", e.what());
    } catch (...) {
      spdlog::error("non-standard exception in a request's work");
    }
    std::lock_guard lock(mutex_);
    result_ = std::move(result);
    ended_.notify_all();
  });
}

WorkStream::~WorkStream() {
  stop_.request_stop();
  thread_.join();
}

std::optional<Expected<nlohmann::json>> WorkStream::Wait(std::chrono::milliseconds wait) {
  std::unique_lock lock(mutex_);
  ended_.wait_for(lock, wait, [this] { return result_.has_value(); });
  return result_;
}

}  // namespace server
