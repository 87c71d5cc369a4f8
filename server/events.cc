#include "server/events.h"

#include <algorithm>

namespace server {

std::string SseBlock(const std::string& event, const std::string& data) {
  // A data line may not hold a line break: each line of `data` becomes one data: field.
  std::string block = "event: " + event + "\n";
  size_t start = 0;
  for (;;) {
    const size_t end = data.find('\n', start);
    block += "data: " + data.substr(start, end == std::string::npos ? std::string::npos : end - start) + "\n";
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return block + "\n";
}

EventSubscription::~EventSubscription() { bus_->Remove(this); }

std::vector<Event> EventSubscription::Wait(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  ready_.wait_for(lock, timeout, [this] { return !queue_.empty() || closed_; });
  std::vector<Event> events(std::make_move_iterator(queue_.begin()), std::make_move_iterator(queue_.end()));
  queue_.clear();
  return events;
}

size_t EventSubscription::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

bool EventSubscription::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

void EventSubscription::Push(Event event, size_t capacity) {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    while (queue_.size() >= capacity) {
      queue_.pop_front();
      ++dropped_;
    }
    queue_.push_back(std::move(event));
  }
  ready_.notify_one();
}

void EventSubscription::Close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  ready_.notify_all();
}

std::shared_ptr<EventBus> EventBus::Create(size_t max_subscribers, size_t max_per_client,
                                           size_t queue_capacity) {
  return std::shared_ptr<EventBus>(
      new EventBus(max_subscribers, max_per_client, std::max<size_t>(1, queue_capacity)));
}

std::unique_ptr<EventSubscription> EventBus::Subscribe(const std::string& client) {
  std::lock_guard lock(mutex_);
  if (closed_ || subscribers_.size() >= max_subscribers_) return nullptr;
  const auto of_client = std::count_if(subscribers_.begin(), subscribers_.end(),
                                       [&](const EventSubscription* s) { return s->client_ == client; });
  if (static_cast<size_t>(of_client) >= max_per_client_) return nullptr;
  std::unique_ptr<EventSubscription> subscription(new EventSubscription(shared_from_this(), client));
  subscribers_.push_back(subscription.get());
  return subscription;
}

void EventBus::Publish(const std::string& event, const std::string& data) {
  std::lock_guard lock(mutex_);  // subscribers unregister under it, so each pointer is alive here
  for (EventSubscription* subscription : subscribers_) subscription->Push({event, data}, queue_capacity_);
}

bool EventBus::HasSubscribers() const {
  std::lock_guard lock(mutex_);
  return !subscribers_.empty();
}

size_t EventBus::subscribers() const {
  std::lock_guard lock(mutex_);
  return subscribers_.size();
}

void EventBus::Close() {
  std::lock_guard lock(mutex_);
  closed_ = true;
  for (EventSubscription* subscription : subscribers_) subscription->Close();
}

bool EventBus::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

void EventBus::Remove(EventSubscription* subscription) {
  std::lock_guard lock(mutex_);
  subscribers_.erase(std::remove(subscribers_.begin(), subscribers_.end(), subscription), subscribers_.end());
}

}  // namespace server
