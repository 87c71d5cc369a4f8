// Counters and histograms of the daemon, rendered in the Prometheus text exposition format (0.0.4).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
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

// The build of the daemon: tensegrity_build_info{version, commit}.
struct BuildInfo {
  std::string version;
  std::string commit;  // git's short commit at configure time, "unknown" outside a git checkout
};

// The process's own figures at scrape time (read from /proc/self by ReadProcessStats); an absent one
// is not exported.
struct ProcessStats {
  std::optional<double> cpu_s;           // user and system CPU time since start [s]
  std::optional<double> resident_bytes;  // resident set size [B]
  std::optional<double> start_time_s;    // start, since the Unix epoch [s]
  std::optional<double> open_fds;        // open file descriptors
  std::optional<double> max_fds;         // the soft limit of open file descriptors
};

// The process figures of Linux's /proc/self/stat, /proc/stat, /proc/self/fd and getrlimit; whatever
// cannot be read stays absent.
ProcessStats ReadProcessStats();

// Every metric the daemon exports. Thread safety: basic (internally locked; shared by all threads).
class Metrics {
 public:
  Metrics();

  // One HTTP request answered: `route` is the route template (or "unmatched"), `status` the HTTP status,
  // `duration_s` the time from its first byte to its reply's last (a stream's whole life).
  void ObserveRequest(const std::string& method, const std::string& route, int status, double duration_s);
  // One evaluation took `seconds` of wall time on MPI rank `rank` (0 without MPI).
  void ObserveEvaluation(double seconds, int rank = 0);
  // One generation's store transaction took `seconds`.
  void ObserveCommit(double seconds);

  // The Prometheus text. `jobs_by_state` (from the store), `event_streams` (open GET /v1/events
  // streams) and `process` are sampled by the caller at scrape time.
  std::string Render(const std::map<std::string, int64_t>& jobs_by_state, size_t event_streams = 0,
                     const BuildInfo& build = {}, const ProcessStats& process = {}) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::map<std::string, Histogram> request_seconds_;  // by route template (or "unmatched")
  std::map<int, uint64_t> evaluations_by_rank_;
  Histogram evaluation_seconds_;
  Histogram commit_seconds_;
};

}  // namespace server
