// Counters and histograms of the daemon, rendered in the Prometheus text exposition format (0.0.4).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace server {

// A cumulative histogram with fixed upper bounds in seconds. Thread safety: none (Metrics locks it).
struct Histogram {
  std::vector<double> upper_bounds_s;
  std::vector<uint64_t> counts;  // one per bound, not cumulative; the +Inf bucket is `count`
  uint64_t count = 0;
  double sum_s = 0.0;

  explicit Histogram(std::vector<double> bounds_s);
  void Observe(double value_s);
};

// Every metric the daemon exports. Thread safety: basic (internally locked; shared by all threads).
class Metrics {
 public:
  Metrics();

  // One HTTP request answered: `route` is the route template (or "unmatched"), `status` the HTTP status.
  void CountRequest(const std::string& method, const std::string& route, int status);
  // One evaluation took `seconds` of wall time on MPI rank `rank` (0 without MPI).
  void ObserveEvaluation(double seconds, int rank = 0);
  // One generation's store transaction took `seconds`.
  void ObserveCommit(double seconds);

  // The Prometheus text. `jobs_by_state` (from the store) and `event_streams` (open GET /v1/events
  // streams) are sampled by the caller at scrape time.
  std::string Render(const std::map<std::string, int64_t>& jobs_by_state, size_t event_streams = 0) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::map<int, uint64_t> evaluations_by_rank_;
  Histogram evaluation_seconds_;
  Histogram commit_seconds_;
};

}  // namespace server
