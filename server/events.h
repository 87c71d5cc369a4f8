// The event bus behind GET /v1/events (docs/dashboard.md): job state changes and generation commits,
// published by the runner's threads and the HTTP threads, read by the server-sent event streams. A
// publisher never waits for a reader: each subscriber has a bounded queue that drops its oldest event
// when full (and says so), and the number of subscribers is capped.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace server {

inline constexpr const char* kEventsPath = "/v1/events";
// At most this many event streams at once (each holds an HTTP thread), then 503.
inline constexpr size_t kMaxEventStreams = 16;
// At most this many of them from one client address, so that one client cannot hold every slot.
inline constexpr size_t kMaxEventStreamsPerClient = 8;
// Events a slow reader may fall behind by; past that its oldest are dropped.
inline constexpr size_t kEventQueueCapacity = 256;
// A comment line goes out after this long without an event, so that proxies keep the stream open and a
// gone client is noticed.
inline constexpr int kEventHeartbeatSeconds = 15;

// One event as a server-sent event block ("event: job\ndata: {...}\n\n").
std::string SseBlock(const std::string& event, const std::string& data);

// One published event: its name ("job", "generation") and its data (JSON text). A reader writes it with
// SseBlock, after whatever rewrite it was asked for (?seeds=string).
struct Event {
  std::string name;
  std::string data;
  friend bool operator==(const Event&, const Event&) = default;
};

class EventBus;

// A reader's queue. Thread safety: basic. Unsubscribes when destroyed.
class EventSubscription {
 public:
  ~EventSubscription();
  EventSubscription(const EventSubscription&) = delete;
  EventSubscription& operator=(const EventSubscription&) = delete;

  // Waits at most `timeout` for events, then returns (and removes) every queued one, oldest first;
  // empty when none came or the bus is closing.
  std::vector<Event> Wait(std::chrono::milliseconds timeout);

  // How many events were dropped because this reader was too slow.
  size_t dropped() const;

  // Whether the bus closed (the daemon is stopping): the stream should end.
  bool closed() const;

 private:
  friend class EventBus;
  EventSubscription(std::shared_ptr<EventBus> bus, std::string client)
      : bus_(std::move(bus)), client_(std::move(client)) {}
  void Push(Event event, size_t capacity);
  void Close();

  std::shared_ptr<EventBus> bus_;
  const std::string client_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Event> queue_;
  size_t dropped_ = 0;
  bool closed_ = false;
};

// Thread safety: basic (every method may be called from any thread).
class EventBus : public std::enable_shared_from_this<EventBus> {
 public:
  // At most `max_subscribers` at once (`max_per_client` from one client), each with at most
  // `queue_capacity` pending events.
  static std::shared_ptr<EventBus> Create(size_t max_subscribers, size_t max_per_client,
                                          size_t queue_capacity);

  // A new reader for `client` (its address), or null when `max_subscribers` are already reading, or
  // `max_per_client` for that client (the route answers 503).
  std::unique_ptr<EventSubscription> Subscribe(const std::string& client);

  // Queues one event for every reader; never blocks on a reader.
  void Publish(const std::string& event, const std::string& data);

  // Whether anyone reads (publishers skip building events otherwise).
  bool HasSubscribers() const;
  // How many read.
  size_t subscribers() const;

  // Wakes every reader and refuses new ones (the daemon is stopping).
  void Close();
  bool closed() const;

 private:
  friend class EventSubscription;
  EventBus(size_t max_subscribers, size_t max_per_client, size_t queue_capacity)
      : max_subscribers_(max_subscribers), max_per_client_(max_per_client), queue_capacity_(queue_capacity) {}
  void Remove(EventSubscription* subscription);

  const size_t max_subscribers_;
  const size_t max_per_client_;
  const size_t queue_capacity_;
  mutable std::mutex mutex_;
  std::vector<EventSubscription*> subscribers_;  // guarded by mutex_
  bool closed_ = false;
};

}  // namespace server
