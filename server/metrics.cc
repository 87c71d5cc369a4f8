#include "server/metrics.h"

#include <sstream>
#include <tuple>

namespace server {

Histogram::Histogram(std::vector<double> bounds_s)
    : upper_bounds_s(std::move(bounds_s)), counts(upper_bounds_s.size(), 0) {}

void Histogram::Observe(double value_s) {
  for (size_t i = 0; i < upper_bounds_s.size(); ++i) {
    if (value_s <= upper_bounds_s[i]) {
      ++counts[i];
      break;
    }
  }
  ++count;
  sum_s += value_s;
}

Metrics::Metrics()
    // Evaluations take milliseconds (short test episodes) to tens of seconds (65 s of simulated time).
    : evaluation_seconds_({0.01, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120}),
      // DESIGN.md §15 targets a commit under 10 ms; the buckets resolve around it.
      commit_seconds_({0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1}) {}

void Metrics::CountRequest(const std::string& method, const std::string& route, int status) {
  std::lock_guard lock(mutex_);
  ++requests_[{method, route, status}];
}

void Metrics::ObserveEvaluation(double seconds, int rank) {
  std::lock_guard lock(mutex_);
  ++evaluations_by_rank_[rank];
  evaluation_seconds_.Observe(seconds);
}

void Metrics::ObserveCommit(double seconds) {
  std::lock_guard lock(mutex_);
  commit_seconds_.Observe(seconds);
}

namespace {

// Label values escape backslash, double quote and newline.
std::string Escape(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

void RenderHistogram(std::ostringstream& out, const std::string& name, const std::string& help,
                     const Histogram& histogram) {
  out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " histogram\n";
  uint64_t cumulative = 0;
  for (size_t i = 0; i < histogram.upper_bounds_s.size(); ++i) {
    cumulative += histogram.counts[i];
    out << name << "_bucket{le=\"" << histogram.upper_bounds_s[i] << "\"} " << cumulative << '\n';
  }
  out << name << "_bucket{le=\"+Inf\"} " << histogram.count << '\n';
  out << name << "_sum " << histogram.sum_s << '\n';
  out << name << "_count " << histogram.count << '\n';
}

}  // namespace

std::string Metrics::Render(const std::map<std::string, int64_t>& jobs_by_state, size_t event_streams) const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  out.precision(9);
  out << "# HELP tensegrity_jobs Jobs by state.\n# TYPE tensegrity_jobs gauge\n";
  for (const auto& [state, count] : jobs_by_state) {
    out << "tensegrity_jobs{state=\"" << Escape(state) << "\"} " << count << '\n';
  }
  out << "# HELP tensegrity_event_streams Open event streams (GET /v1/events).\n"
         "# TYPE tensegrity_event_streams gauge\ntensegrity_event_streams "
      << event_streams << '\n';
  // One series per MPI rank that evaluated (rank 0 always: the only one without MPI); sum() is the total.
  out << "# HELP tensegrity_evaluations_total Simulated episodes since start-up, by the MPI rank that ran "
         "them.\n# TYPE tensegrity_evaluations_total counter\n";
  auto by_rank = evaluations_by_rank_;
  by_rank.try_emplace(0, 0);
  for (const auto& [rank, count] : by_rank) {
    out << "tensegrity_evaluations_total{rank=\"" << rank << "\"} " << count << '\n';
  }
  RenderHistogram(out, "tensegrity_evaluation_seconds", "Wall time of one evaluation.", evaluation_seconds_);
  RenderHistogram(out, "tensegrity_generation_commit_seconds",
                  "Wall time of the store transaction that ends a generation.", commit_seconds_);
  out << "# HELP tensegrity_http_requests_total HTTP requests by route and status.\n"
         "# TYPE tensegrity_http_requests_total counter\n";
  for (const auto& [key, count] : requests_) {
    const auto& [method, route, status] = key;
    out << "tensegrity_http_requests_total{method=\"" << Escape(method) << "\",route=\"" << Escape(route)
        << "\",status=\"" << status << "\"} " << count << '\n';
  }
  return out.str();
}

}  // namespace server
