// The HTTP layer: installs the route table on a cpp-httplib server with the limits of DaemonOptions,
// checks the bearer token, and shapes every 4xx/5xx (httplib's own 404/413 included) as problem+json.
#include "server/daemon.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <mutex>
#include <regex>
#include <string_view>
#include <thread>

#include "server/events.h"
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
  for (const auto& [key, value] : req.headers) request.headers.emplace(key, value);
  request.body = std::move(body);
  return request;
}

void WriteReply(const Reply& reply, httplib::Response& res) {
  res.status = reply.status;
  for (const auto& [name, value] : reply.headers) res.set_header(name, value);
  if (!reply.stream) {
    res.set_content(reply.body, reply.content_type.c_str());
    return;
  }
  // Streamed in chunks; httplib stops calling once the server stops or a write fails. The body ends
  // the stream by returning false (it does not throw: StreamBody's contract, checked here anyway).
  res.set_chunked_content_provider(reply.content_type,
                                   [stream = reply.stream](size_t, httplib::DataSink& sink) {
                                     bool more = false;
                                     try {
                                       more = stream([&sink](std::string_view data) {
                                         return data.empty() || sink.write(data.data(), data.size());
                                       });
                                     } catch (...) {
                                       spdlog::error("exception in a streaming reply");
                                     }
                                     if (!more) sink.done();
                                     return true;
                                   });
}

// Logs an exception caught at an httplib callback boundary (inside a catch block).
void LogCaught(const char* where) noexcept {
  try {
    throw;
  } catch (const std::exception& e) {
    spdlog::error("exception in {}: {}", where, e.what());
  } catch (...) {
    spdlog::error("non-standard exception in {}", where);
  }
}

// Runs one httplib callback body; whatever it throws becomes a 500 problem+json, so that no exception
// leaves a handler, the pre-routing handler, the error handler or the exception handler (httplib calls
// the error handler outside its own try block: an escape there aborts the process).
template <class Fn>
void Guard(const char* where, httplib::Response& res, Fn&& fn) noexcept {
  try {
    fn();
  } catch (...) {
    LogCaught(where);
    try {
      WriteReply(ProblemReply(Internal(), "/"), res);
    } catch (...) {
      res.status = 500;
    }
  }
}

// The token of an "Authorization: Bearer TOKEN" header, the scheme in any case; "" if absent.
std::string BearerToken(const std::string& authorization) {
  constexpr std::string_view kScheme = "bearer";
  if (authorization.size() <= kScheme.size() || authorization[kScheme.size()] != ' ') return "";
  for (size_t i = 0; i < kScheme.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(authorization[i])) != kScheme[i]) return "";
  }
  const size_t start = authorization.find_first_not_of(' ', kScheme.size());
  return start == std::string::npos ? "" : authorization.substr(start);
}

// A task queue that starts a thread whenever no idle one can take a task, up to `max_threads`; past
// that, tasks wait. httplib gives each connection one task for its whole life, so a fixed pool lets a
// few slow clients block everyone. Threads stay until shutdown. Thread safety: basic.
class GrowingThreadPool : public httplib::TaskQueue {
 public:
  explicit GrowingThreadPool(size_t max_threads) : max_threads_(max_threads) {}
  ~GrowingThreadPool() override = default;

  void enqueue(std::function<void()> fn) override {
    std::unique_lock<std::mutex> lock(mutex_);
    tasks_.push_back(std::move(fn));
    if (tasks_.size() > idle_ && threads_.size() < max_threads_) {
      threads_.emplace_back([this] { Work(); });
    } else {
      wake_.notify_one();
    }
  }

  void shutdown() override {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    for (std::thread& thread : threads_) thread.join();
  }

 private:
  void Work() {
    for (;;) {
      std::function<void()> task;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ++idle_;
        wake_.wait(lock, [this] { return !tasks_.empty() || stopping_; });
        --idle_;
        if (tasks_.empty()) return;  // stopping, nothing left
        task = std::move(tasks_.front());
        tasks_.pop_front();
      }
      task();
    }
  }

  const size_t max_threads_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;  // guarded by mutex_ until shutdown
  size_t idle_ = 0;
  bool stopping_ = false;
};

// Shuts down (both ways) every connected TCP socket of this process whose local port is `port`: the
// server side of each HTTP connection still open. httplib's stop() closes only the listening socket and
// then joins its workers, which a client trickling header bytes keeps busy for ever; after this their
// reads see end-of-file and they return. httplib offers no hook to track accepted sockets, so they are
// found by scanning the process's file descriptors.
void ShutdownConnections(int port) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd", ec)) {
    int fd = -1;
    const std::string name = entry.path().filename().string();
    if (std::from_chars(name.data(), name.data() + name.size(), fd).ec != std::errc()) continue;
    struct stat info {};
    if (fstat(fd, &info) != 0 || !S_ISSOCK(info.st_mode)) continue;
    sockaddr_storage local{}, peer{};
    socklen_t local_length = sizeof local, peer_length = sizeof peer;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &local_length) != 0) continue;
    if (getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &peer_length) != 0) continue;  // not connected
    int local_port = -1;
    if (local.ss_family == AF_INET) local_port = ntohs(reinterpret_cast<sockaddr_in*>(&local)->sin_port);
    if (local.ss_family == AF_INET6) local_port = ntohs(reinterpret_cast<sockaddr_in6*>(&local)->sin6_port);
    if (local_port == port) ::shutdown(fd, SHUT_RDWR);
  }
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
  httplib::Server::HandlerResponse PreRoute(const httplib::Request& req, httplib::Response& res);
  void HandlePost(const Route& route, const httplib::Request& req, httplib::Response& res,
                  const httplib::ContentReader& reader);
  bool IsAllowedOrigin(const std::string& origin) const;
  bool IsOwnOrigin(const std::string& origin, const httplib::Request& req) const;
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
  // One thread per connection, started on demand up to --http-threads, so that slow clients holding
  // connections do not starve the others (httplib's fixed pool of 8 did).
  const size_t http_threads = static_cast<size_t>(options.http_threads);
  http.new_task_queue = [http_threads] { return new GrowingThreadPool(http_threads); };

  // Before routing: Range is ignored, preflights and foreign origins are answered, the token checked.
  http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    auto handled = httplib::Server::HandlerResponse::Handled;
    Guard("the pre-routing handler", res, [&] { handled = PreRoute(req, res); });
    return handled;
  });

  // Every route of the table. POST bodies are read by hand, whatever their content type (so that
  // `curl -d @job.json` works), and limited to body_limit_bytes.
  for (const Route& route : routes) {
    const std::string pattern = RoutePattern(route.path);
    const std::string method = route.method;
    if (method == "POST") {
      http.Post(pattern, [this, &route](const httplib::Request& req, httplib::Response& res,
                                        const httplib::ContentReader& reader) {
        Guard("a POST handler", res, [&] { HandlePost(route, req, res, reader); });
      });
    } else {
      auto handler = [this, &route](const httplib::Request& req, httplib::Response& res) {
        Guard("a handler", res,
              [&] { WriteReply(Dispatch(route, *service, ToHttpRequest(req, route, req.body)), res); });
      };
      if (method == "GET") http.Get(pattern, handler);
      if (method == "DELETE") http.Delete(pattern, handler);
    }
  }

  // The one error handler: every 4xx/5xx that is not already problem+json (httplib's own 400, 404, 413,
  // 414, 500) gets one, and no exception text leaves the process.
  http.set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request& req,
                                                                 httplib::Response& res) {
    Guard("the error handler", res, [&] {
      res.headers.erase("EXCEPTION_WHAT");
      if (res.get_header_value("Content-Type") == kProblemContentType) return;
      ApiError error{res.status, "", {}};
      if (res.status == 404)
        error.detail = "No route matches " + req.method.substr(0, 20) + " " + req.path.substr(0, 200) + ".";
      if (res.status == 413) error.detail = "The request body is too large.";
      if (res.status >= 500) error = Internal();
      WriteReply(ProblemReply(error, req.path.substr(0, 200)), res);
    });
    return httplib::Server::HandlerResponse::Handled;
  }));
  http.set_exception_handler([](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    Guard("the exception handler", res,
          [&] { WriteReply(ExceptionReply(ep, req.path.substr(0, 200)), res); });
  });

  // Request metrics, labelled by route template so that ids do not make new series.
  http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    try {
      // Any bytes may stand in the method: only the standard ones become label values, so that
      // clients can neither add series without bound nor break the exposition format.
      static constexpr std::string_view kMethods[] = {"GET",    "HEAD",  "POST",   "PUT",
                                                      "DELETE", "PATCH", "OPTIONS"};
      const bool standard =
          std::find(std::begin(kMethods), std::end(kMethods), req.method) != std::end(kMethods);
      metrics.CountRequest(standard ? req.method : "other", RouteLabel(req.method, req.path), res.status);
    } catch (...) {
      LogCaught("the request logger");
    }
  });
}

httplib::Server::HandlerResponse DaemonImpl::PreRoute(const httplib::Request& req, httplib::Response& res) {
  using httplib::Server;
  // Range: a JSON API has no use for byte ranges, and httplib would build one multipart copy of the
  // body per range (2,660 ranges of a 20 KB reply made 54.7 MB). RFC 9110 §14.2 lets a server ignore
  // Range; httplib offers no switch, but hands us its own, non-const Request object.
  const_cast<httplib::Request&>(req).ranges.clear();
  // The dashboard's files are large (three.js: 1.5 MB): httplib's brotli (quality 11) takes seconds per
  // reply, its gzip milliseconds; so for them only gzip is offered to it.
  if (req.path == "/" || req.path.rfind("/assets/", 0) == 0) {
    const std::string accept = req.get_header_value("Accept-Encoding");
    auto& headers = const_cast<httplib::Request&>(req).headers;
    headers.erase("Accept-Encoding");
    if (accept.find("gzip") != std::string::npos) headers.emplace("Accept-Encoding", "gzip");
  }

  // Origin: browsers send it on cross-origin requests. Allowed origins get CORS headers (and their
  // preflights an answer, without a token: browsers send none on a preflight); a foreign origin may read
  // nothing (no CORS headers) and change nothing (403).
  const std::string origin = req.get_header_value("Origin");
  const bool allowed = !origin.empty() && IsAllowedOrigin(origin);
  if (allowed) {
    res.set_header("Access-Control-Allow-Origin", origin);
    res.set_header("Vary", "Origin");
    res.set_header("Access-Control-Expose-Headers", "Location, WWW-Authenticate");
    if (req.method == "OPTIONS") {
      res.status = 204;
      res.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
      res.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type");
      res.set_header("Access-Control-Max-Age", "600");
      return Server::HandlerResponse::Handled;
    }
  }
  const bool changes_state = req.method != "GET" && req.method != "HEAD" && req.method != "OPTIONS";
  if (changes_state && !origin.empty() && !allowed && !IsOwnOrigin(origin, req)) {
    WriteReply(ProblemReply(Forbidden("Requests from origin " + origin.substr(0, 200) +
                                      " may not change state; start tensegrityd with --allow-origin " +
                                      origin.substr(0, 200) + " to allow it."),
                            req.path.substr(0, 200)),
               res);
    return Server::HandlerResponse::Handled;
  }

  // Bearer token on every route but the public ones (/healthz, the documentation), compared in constant
  // time; the scheme is case-insensitive (RFC 9110 §11.1).
  if (options.token.empty() || !RequiresToken(req.path)) return Server::HandlerResponse::Unhandled;
  const std::string given = req.get_header_value("Authorization");
  if (ConstantTimeEquals(BearerToken(given), options.token)) return Server::HandlerResponse::Unhandled;
  // A browser's EventSource cannot send headers: the event stream alone also takes ?access_token=.
  if (req.path == kEventsPath && req.has_param("access_token") &&
      ConstantTimeEquals(req.get_param_value("access_token"), options.token))
    return Server::HandlerResponse::Unhandled;
  WriteReply(ProblemReply(Unauthorized(given.empty() ? "Missing Authorization: Bearer token."
                                                     : "Invalid bearer token."),
                          req.path.substr(0, 200)),
             res);
  return Server::HandlerResponse::Handled;
}

void DaemonImpl::HandlePost(const Route& route, const httplib::Request& req, httplib::Response& res,
                            const httplib::ContentReader& reader) {
  if (req.is_multipart_form_data()) {
    WriteReply(ProblemReply(BadRequest("Multipart bodies are not accepted; send JSON."), req.path), res);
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
}

bool DaemonImpl::IsAllowedOrigin(const std::string& origin) const {
  return std::find(options.allowed_origins.begin(), options.allowed_origins.end(), origin) !=
         options.allowed_origins.end();
}

bool DaemonImpl::IsOwnOrigin(const std::string& origin, const httplib::Request& req) const {
  // The daemon's own pages are served from http://HOST:PORT where HOST is the --listen host, the address
  // the connection arrived on, or (on loopback) any loopback name. A Host header is not trusted: DNS
  // rebinding makes a foreign page's requests carry its own name.
  const std::string suffix = ":" + std::to_string(port);
  auto bracket = [](const std::string& host) {
    return host.find(':') != std::string::npos ? "[" + host + "]" : host;
  };
  std::vector<std::string> hosts = {bracket(options.host), bracket(req.local_addr)};
  if (IsLoopbackHost(options.host) || IsLoopbackHost(req.local_addr)) {
    hosts.insert(hosts.end(), {"localhost", "127.0.0.1", "[::1]"});
  }
  for (const std::string& host : hosts) {
    if (origin == "http://" + host + suffix) return true;
  }
  return false;
}

sim::Result<std::unique_ptr<Daemon>, StartError> Daemon::Create(const DaemonOptions& options) {
  auto impl = std::make_unique<DaemonImpl>();
  impl->options = options;

  // The database folder, then the store (migrations run inside Open).
  const std::filesystem::path db_path(options.db_path);
  std::error_code ec;
  if (db_path.has_parent_path()) std::filesystem::create_directories(db_path.parent_path(), ec);
  if (ec) {
    return StartError{StartErrorCode::kDatabase,
                      "cannot create the folder of --db " + options.db_path + ": " + ec.message()};
  }
  store::StoreOptions store_options;
  bool fault_ok = true;
  impl->faults = ParseFaultSpec(options.fault_spec, fault_ok);
  if (!fault_ok)
    return StartError{StartErrorCode::kInvalidOption, "--fault-injection: expected N or N+ with N >= 1"};
  if (impl->faults) {
    store_options.fault_hook = [faults = impl->faults](std::string_view) { return faults->Next(); };
  }
  auto opened = store::Store::Open(options.db_path, store_options);
  if (!opened) {
    return StartError{StartErrorCode::kDatabase,
                      "cannot open the database " + options.db_path + ": " + opened.error().message};
  }
  impl->store = std::move(opened).value();
  if (impl->faults) impl->faults->armed = true;

  RunnerOptions runner_options;
  runner_options.threads = options.threads;
  runner_options.concurrent_jobs = options.concurrent_jobs;
  runner_options.remote = options.remote;
  // Job changes go to the event streams (GET /v1/events); the service exists before the runner starts.
  runner_options.on_change = [impl = impl.get()](int64_t id, const char* kind) {
    if (impl->service) impl->service->PublishJobEvent(id, kind);
  };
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
    return StartError{StartErrorCode::kListen,
                      "cannot listen on " + options.host + ":" + std::to_string(options.port)};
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
  impl_->service->CloseEvents();  // event streams end at once
  if (impl_->http.is_running()) {
    impl_->http.stop();
    ShutdownConnections(impl_->port);
  }
  impl_->runner->Stop(grace_ms);
  // Then the WAL into the .db and every connection closed, so that the .db file stands alone; a job
  // thread still inside an evaluation can write nothing more (it resumes from its last commit).
  if (auto closed = impl_->store->Close(); !closed) {
    spdlog::warn("closing the database: {}", closed.error().message);
  }
}

}  // namespace server
