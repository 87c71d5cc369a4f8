// The HTTP layer: installs the route table on a cpp-httplib server with the limits of DaemonOptions,
// checks the bearer token, and shapes every 4xx/5xx (httplib's own 404/413 included) as problem+json.
#include "server/daemon.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <filesystem>
#include <regex>
#include <string_view>

#include "server/routes.h"
#include "server/runner.h"
#include "server/service.h"
#include "store/store.h"

namespace server {

namespace {

// The first value of each query parameter, kept as a multimap like httplib's.
HttpRequest ToHttpRequest(const httplib::Request& req, const Route& route, std::string body) {
  HttpRequest request;
  request.method = req.method;
  request.path = req.path;
  request.route = route.path;
  for (size_t i = 1; i < req.matches.size(); ++i) request.path_params.push_back(req.matches[i].str());
  for (const auto& [key, value] : req.params) request.query.emplace(key, value);
  request.body = std::move(body);
  return request;
}

void WriteReply(const Reply& reply, httplib::Response& res) {
  res.status = reply.status;
  for (const auto& [name, value] : reply.headers) res.set_header(name, value);
  res.set_content(reply.body, reply.content_type.c_str());
}

// Store fault injection for anomaly tests: --fault-injection N fails the Nth store write step after
// start-up once, "N+" fails it and every later one. Counting starts when armed (after Open).
struct FaultInjector {
  int64_t nth = 0;
  bool sticky = false;
  std::atomic<bool> armed{false};
  std::atomic<int64_t> count{0};

  store::InjectedFault Next() {
    if (!armed.load()) return store::InjectedFault::kNone;
    const int64_t n = ++count;
    if (n == nth || (sticky && n > nth)) {
      spdlog::warn("fault injection: failing store write step {}", n);
      return store::InjectedFault::kIoError;
    }
    return store::InjectedFault::kNone;
  }
};

// Parses "N" or "N+" (N >= 1); null for an empty spec or a malformed one (`ok` false then).
std::shared_ptr<FaultInjector> ParseFaultSpec(const std::string& spec, bool& ok) {
  ok = true;
  if (spec.empty()) return nullptr;
  auto injector = std::make_shared<FaultInjector>();
  injector->sticky = spec.back() == '+';
  const std::string digits = injector->sticky ? spec.substr(0, spec.size() - 1) : spec;
  if (digits.empty() || digits.size() > 12 || digits.find_first_not_of("0123456789") != std::string::npos) {
    ok = false;
    return nullptr;
  }
  injector->nth = std::stoll(digits);
  ok = injector->nth >= 1;
  return injector;
}

}  // namespace

class DaemonImpl {
 public:
  DaemonOptions options;
  std::unique_ptr<store::Store> store;
  Metrics metrics;
  std::unique_ptr<Runner> runner;
  std::unique_ptr<Service> service;
  httplib::Server http;
  std::vector<Route> routes;
  std::vector<std::pair<std::string, std::regex>> route_patterns;  // for metrics labels
  std::shared_ptr<FaultInjector> faults;
  int port = 0;

  void Install();
  std::string RouteLabel(const std::string& method, const std::string& path) const;
};

std::string DaemonImpl::RouteLabel(const std::string& method, const std::string& path) const {
  for (size_t i = 0; i < routes.size(); ++i) {
    if (method == routes[i].method && std::regex_match(path, route_patterns[i].second)) return routes[i].path;
  }
  return "unmatched";
}

void DaemonImpl::Install() {
  // Limits, set at run time on the compiled library.
  http.set_payload_max_length(options.body_limit_bytes);
  http.set_read_timeout(options.read_timeout_s, 0);
  http.set_write_timeout(options.write_timeout_s, 0);
  // Idle keep-alive connections hold a worker; a short timeout keeps shutdown within DESIGN.md's 2 s.
  http.set_keep_alive_timeout(1);
  // Headers and body go out in separate writes: without TCP_NODELAY, Nagle and delayed ACKs add ~40 ms
  // to every keep-alive reply.
  http.set_tcp_nodelay(true);
  const int http_threads = options.http_threads;
  http.new_task_queue = [http_threads] { return new httplib::ThreadPool(static_cast<size_t>(http_threads)); };

  // Bearer token on every route but /healthz, compared in constant time.
  if (!options.token.empty()) {
    const std::string expected = "Bearer " + options.token;
    http.set_pre_routing_handler([expected](const httplib::Request& req, httplib::Response& res) {
      if (req.path == "/healthz") return httplib::Server::HandlerResponse::Unhandled;
      const std::string given = req.get_header_value("Authorization");
      if (ConstantTimeEquals(given, expected)) return httplib::Server::HandlerResponse::Unhandled;
      WriteReply(ProblemReply(Unauthorized(given.empty() ? "Missing Authorization: Bearer token."
                                                         : "Invalid bearer token."),
                              req.path),
                 res);
      return httplib::Server::HandlerResponse::Handled;
    });
  }

  // Every route of the table. POST bodies are read by hand, whatever their content type (so that
  // `curl -d @job.json` works), and limited to body_limit_bytes.
  for (const Route& route : routes) {
    const std::string pattern = RoutePattern(route.path);
    const std::string method = route.method;
    if (method == "POST") {
      http.Post(pattern, [this, &route](const httplib::Request& req, httplib::Response& res,
                                        const httplib::ContentReader& reader) {
        if (req.is_multipart_form_data()) {
          WriteReply(ProblemReply(BadRequest("Multipart bodies are not accepted; send JSON."), req.path),
                     res);
          return;
        }
        std::string body;
        bool too_large = false;
        const bool has_body = req.has_header("Content-Length") || req.has_header("Transfer-Encoding");
        if (has_body) {
          const bool ok = reader([&](const char* data, size_t length) {
            if (body.size() + length > options.body_limit_bytes) {
              too_large = true;
              return false;
            }
            body.append(data, length);
            return true;
          });
          if (too_large || res.status == 413) {
            WriteReply(ProblemReply(PayloadTooLarge("The request body exceeds " +
                                                    std::to_string(options.body_limit_bytes) + " bytes."),
                                    req.path),
                       res);
            return;
          }
          if (!ok) {
            WriteReply(ProblemReply(BadRequest("The request body could not be read."), req.path), res);
            return;
          }
        }
        WriteReply(Dispatch(route, *service, ToHttpRequest(req, route, std::move(body))), res);
      });
    } else {
      auto handler = [this, &route](const httplib::Request& req, httplib::Response& res) {
        WriteReply(Dispatch(route, *service, ToHttpRequest(req, route, req.body)), res);
      };
      if (method == "GET") http.Get(pattern, handler);
      if (method == "DELETE") http.Delete(pattern, handler);
    }
  }

  // The one error handler: every 4xx/5xx that is not already problem+json (httplib's own 400, 404, 413,
  // 414, 500) gets one, and no exception text leaves the process.
  http.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        res.headers.erase("EXCEPTION_WHAT");
        if (res.get_header_value("Content-Type") == kProblemContentType) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        ApiError error{res.status, "", {}};
        if (res.status == 404)
          error.detail = "No route matches " + req.method + " " + req.path.substr(0, 200) + ".";
        if (res.status == 413) error.detail = "The request body is too large.";
        if (res.status >= 500) error = Internal();
        WriteReply(ProblemReply(error, req.path.substr(0, 200)), res);
        return httplib::Server::HandlerResponse::Handled;
      }));
  http.set_exception_handler([](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    WriteReply(ExceptionReply(ep, req.path), res);
  });

  // Request metrics, labelled by route template so that ids do not make new series.
  http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    metrics.CountRequest(req.method, RouteLabel(req.method, req.path), res.status);
  });
}

Expected<std::unique_ptr<Daemon>> Daemon::Create(const DaemonOptions& options) {
  auto impl = std::make_unique<DaemonImpl>();
  impl->options = options;

  // The database folder, then the store (migrations run inside Open).
  const std::filesystem::path db_path(options.db_path);
  std::error_code ec;
  if (db_path.has_parent_path()) std::filesystem::create_directories(db_path.parent_path(), ec);
  if (ec) return Unavailable("cannot create the folder of --db " + options.db_path + ": " + ec.message());
  store::StoreOptions store_options;
  bool fault_ok = true;
  impl->faults = ParseFaultSpec(options.fault_spec, fault_ok);
  if (!fault_ok) return InvalidField("--fault-injection", "expected N or N+ with N >= 1");
  if (impl->faults) {
    store_options.fault_hook = [faults = impl->faults](std::string_view) { return faults->Next(); };
  }
  auto opened = store::Store::Open(options.db_path, store_options);
  if (!opened) {
    return Unavailable("cannot open the database " + options.db_path + ": " + opened.error().message);
  }
  impl->store = std::move(opened).value();
  if (impl->faults) impl->faults->armed = true;

  RunnerOptions runner_options;
  runner_options.threads = options.threads;
  runner_options.concurrent_jobs = options.concurrent_jobs;
  impl->runner = std::make_unique<Runner>(runner_options, *impl->store, impl->metrics);
  impl->service = std::make_unique<Service>(impl->options, *impl->store, *impl->runner, impl->metrics);

  impl->routes = RouteTable();
  for (const Route& route : impl->routes) {
    impl->route_patterns.emplace_back(route.path, std::regex(RoutePattern(route.path)));
  }
  impl->Install();

  // Bind now, so that a taken port is reported before anything runs.
  if (options.port == 0) {
    impl->port = impl->http.bind_to_any_port(options.host);
  } else {
    impl->port = impl->http.bind_to_port(options.host, options.port) ? options.port : -1;
  }
  if (impl->port <= 0) {
    return Unavailable("cannot listen on " + options.host + ":" + std::to_string(options.port));
  }
  return std::unique_ptr<Daemon>(new Daemon(std::move(impl)));
}

Daemon::Daemon(std::unique_ptr<DaemonImpl> impl) : impl_(std::move(impl)) {}

Daemon::~Daemon() { Stop(); }

int Daemon::port() const { return impl_->port; }

bool Daemon::Serve() {
  impl_->runner->Start();
  spdlog::info("tensegrityd listening on {}:{} (database {})", impl_->options.host, impl_->port,
               impl_->options.db_path);
  return impl_->http.listen_after_bind();
}

void Daemon::Stop(int grace_ms) {
  if (impl_->http.is_running()) impl_->http.stop();
  impl_->runner->Stop(grace_ms);
  // Then the WAL into the .db and every connection closed, so that the .db file stands alone; a job
  // thread still inside an evaluation can write nothing more (it resumes from its last commit).
  if (auto closed = impl_->store->Close(); !closed) {
    spdlog::warn("closing the database: {}", closed.error().message);
  }
}

}  // namespace server
