// The Service's live events (GET /v1/events, docs/dashboard.md).
#include <spdlog/spdlog.h>

#include "server/service.h"
#include "store/store.h"

namespace server {

Expected<std::shared_ptr<EventSubscription>> Service::SubscribeEvents(const std::string& client) {
  std::unique_ptr<EventSubscription> subscription = events_->Subscribe(client);
  if (!subscription) {
    return Unavailable("Too many event streams are open (at most " + std::to_string(kMaxEventStreams) + ", " +
                       std::to_string(kMaxEventStreamsPerClient) +
                       " from one address); poll /v1/jobs instead, or close one.");
  }
  return std::shared_ptr<EventSubscription>(std::move(subscription));
}

void Service::PublishJobEvent(int64_t id, const char* kind) {
  if (!events_->HasSubscribers()) return;
  auto job = store_.GetJob(id);
  nlohmann::json data;
  if (job) {
    // The job resource without an evaluation job's results (GET /v1/jobs/{id} has them).
    data = *job;
  } else if (job.error().code == base::ErrorCode::kNotFound) {
    data = {{"id", std::to_string(id)}, {"state", "deleted"}};
  } else {
    spdlog::warn("job {}: no {} event ({})", id, kind, job.error().message);
    return;
  }
  events_->Publish(kind, DumpJson(data));
}

void Service::CloseEvents() { events_->Close(); }

}  // namespace server
