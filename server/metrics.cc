#include "server/metrics.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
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

ProcessStats ReadProcessStats() {
  ProcessStats stats;
  const double ticks_per_s = static_cast<double>(sysconf(_SC_CLK_TCK));
  // /proc/self/stat: the fields after the command's closing parenthesis (which may hold spaces) start at
  // field 3 (state); utime and stime are fields 14 and 15, starttime 22 (ticks since boot), rss 24 (pages).
  std::ifstream stat_file("/proc/self/stat");
  std::string stat((std::istreambuf_iterator<char>(stat_file)), std::istreambuf_iterator<char>());
  const size_t paren = stat.rfind(')');
  std::vector<std::string> fields;
  if (paren != std::string::npos) {
    std::istringstream rest(stat.substr(paren + 1));
    for (std::string field; rest >> field;) fields.push_back(field);
  }
  const auto field = [&](size_t number) -> std::optional<double> {
    if (number < 3 || fields.size() <= number - 3) return std::nullopt;
    char* end = nullptr;
    const double value = std::strtod(fields[number - 3].c_str(), &end);
    if (end == fields[number - 3].c_str()) return std::nullopt;
    return value;
  };
  if (ticks_per_s > 0) {
    if (auto utime = field(14), stime = field(15); utime && stime)
      stats.cpu_s = (*utime + *stime) / ticks_per_s;
    // The boot time, since the epoch: /proc/stat's btime line.
    std::ifstream proc_stat("/proc/stat");
    for (std::string line; std::getline(proc_stat, line);) {
      if (!line.starts_with("btime ")) continue;
      const double boot_s = std::strtod(line.c_str() + 6, nullptr);
      if (auto start = field(22); start && boot_s > 0) stats.start_time_s = boot_s + *start / ticks_per_s;
      break;
    }
  }
  if (auto rss = field(24)) stats.resident_bytes = *rss * static_cast<double>(sysconf(_SC_PAGESIZE));
  std::error_code ec;
  double open = 0;
  for (std::filesystem::directory_iterator it("/proc/self/fd", ec), end; !ec && it != end; it.increment(ec))
    ++open;
  if (!ec) stats.open_fds = open;
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
    stats.max_fds = static_cast<double>(limit.rlim_cur);
  return stats;
}

Metrics::Metrics()
    // Evaluations take milliseconds (short test episodes) to tens of seconds (65 s of simulated time).
    : evaluation_seconds_({0.01, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120}),
      // DESIGN.md §15 targets a commit under 10 ms; the buckets resolve around it.
      commit_seconds_({0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1}) {}

namespace {

// HTTP requests take a millisecond (a read) to seconds (a simulated test, a backup); streams (events,
// trajectories) last as long as their reader, past the last bound.
const std::vector<double> kRequestBounds_s = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
                                              0.25,  0.5,    1,     2.5,  5,     10,   30};

}  // namespace

void Metrics::ObserveRequest(const std::string& method, const std::string& route, int status,
                             double duration_s) {
  std::lock_guard lock(mutex_);
  ++requests_[{method, route, status}];
  request_seconds_.try_emplace(route, kRequestBounds_s).first->second.Observe(duration_s);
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

// The series of one histogram; `labels` ("route=\"/x\",") go before le and alone on _sum and _count.
void RenderHistogramSeries(std::ostringstream& out, const std::string& name, const Histogram& histogram,
                           const std::string& labels = "") {
  uint64_t cumulative = 0;
  for (size_t i = 0; i < histogram.upper_bounds_s.size(); ++i) {
    cumulative += histogram.counts[i];
    out << name << "_bucket{" << labels << "le=\"" << histogram.upper_bounds_s[i] << "\"} " << cumulative
        << '\n';
  }
  out << name << "_bucket{" << labels << "le=\"+Inf\"} " << histogram.count << '\n';
  std::string own;  // the labels without their trailing comma
  if (!labels.empty()) {
    own = "{";
    own.append(labels, 0, labels.size() - 1);
    own += '}';
  }
  out << name << "_sum" << own << ' ' << histogram.sum_s << '\n';
  out << name << "_count" << own << ' ' << histogram.count << '\n';
}

void RenderHistogram(std::ostringstream& out, const std::string& name, const std::string& help,
                     const Histogram& histogram) {
  out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " histogram\n";
  RenderHistogramSeries(out, name, histogram);
}

// One gauge or counter of the process, when it was read.
void RenderProcess(std::ostringstream& out, const char* name, const char* type, const char* help,
                   const std::optional<double>& value) {
  if (!value) return;
  out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n'
      << name << ' ' << *value << '\n';
}

}  // namespace

std::string Metrics::Render(const std::map<std::string, int64_t>& jobs_by_state, size_t event_streams,
                            const BuildInfo& build, const ProcessStats& process) const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  out.precision(9);
  out << "# HELP tensegrity_build_info The daemon's version and git commit (always 1).\n"
         "# TYPE tensegrity_build_info gauge\ntensegrity_build_info{version=\""
      << Escape(build.version) << "\",commit=\"" << Escape(build.commit) << "\"} 1\n";
  // The process, as Prometheus' client libraries name it.
  out.precision(15);
  RenderProcess(out, "process_cpu_seconds_total", "counter", "User and system CPU time spent, in seconds.",
                process.cpu_s);
  RenderProcess(out, "process_resident_memory_bytes", "gauge", "Resident memory size in bytes.",
                process.resident_bytes);
  RenderProcess(out, "process_start_time_seconds", "gauge",
                "Start time of the process since the Unix epoch, in seconds.", process.start_time_s);
  RenderProcess(out, "process_open_fds", "gauge", "Number of open file descriptors.", process.open_fds);
  RenderProcess(out, "process_max_fds", "gauge", "Maximum number of open file descriptors.", process.max_fds);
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
  out << "# HELP http_request_duration_seconds Time from a request's first byte to its reply's last, by "
         "route template (\"unmatched\": no route).\n# TYPE http_request_duration_seconds histogram\n";
  for (const auto& [route, histogram] : request_seconds_) {
    RenderHistogramSeries(out, "http_request_duration_seconds", histogram,
                          "route=\"" + Escape(route) + "\",");
  }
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
