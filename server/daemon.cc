// The HTTP layer's policy: the route table on the wire of server/http_server.h, with the checks every
// request passes before its body is read (Host, Origin, cross-site fetches, the bearer token, the route
// and its method), the admission of heavy requests, and one problem+json shape for every 4xx/5xx.
#include "server/daemon.h"

#include <arpa/inet.h>
#include <malloc.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <string_view>

#include "server/events.h"
#include "server/http_server.h"
#include "server/log.h"
#include "server/routes.h"
#include "server/runner.h"
#include "server/service.h"
#include "store/store.h"

namespace server {

namespace {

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

std::string Lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The host part of a Host header ("Example:8080" -> "example", "[::1]:80" -> "::1"), lower case.
std::string HostName(std::string_view host) {
  if (!host.empty() && host.front() == '[') {
    const size_t close = host.find(']');
    return Lower(host.substr(1, close == std::string_view::npos ? std::string_view::npos : close - 1));
  }
  const size_t colon = host.rfind(':');
  if (colon != std::string_view::npos && host.find(':') == colon) host = host.substr(0, colon);
  return Lower(host);
}

// Whether `name` is an IPv4 or IPv6 literal: a page of another site cannot make a browser send one for
// this daemon (DNS rebinding needs a name).
bool IsIpLiteral(const std::string& name) {
  unsigned char address[16];
  return inet_pton(AF_INET, name.c_str(), address) == 1 || inet_pton(AF_INET6, name.c_str(), address) == 1;
}

// Admission of heavy requests (routes declared heavy): at most `limit` at once; the last to end gives
// the memory it used back to the system (glibc keeps freed memory in its arenas otherwise).
// Thread safety: basic.
class HeavyGate {
 public:
  explicit HeavyGate(int limit) : limit_(limit) {}

  // One admitted request; its slot is free again when the last copy is destroyed.
  class Slot {
   public:
    explicit Slot(HeavyGate& gate) : gate_(gate) {}
    ~Slot() { gate_.Leave(); }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    HeavyGate& gate_;
  };

  // A slot, or null when every slot is taken.
  std::shared_ptr<Slot> TryEnter() {
    {
      std::lock_guard lock(mutex_);
      if (active_ >= limit_) return nullptr;
      ++active_;
    }
    return std::make_shared<Slot>(*this);
  }

 private:
  void Leave() {
    bool last = false;
    {
      std::lock_guard lock(mutex_);
      last = --active_ == 0;
    }
    if (last) malloc_trim(0);
  }

  const int limit_;
  std::mutex mutex_;
  int active_ = 0;
};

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

// How long a client refused for lack of a heavy-request slot is told to wait.
constexpr const char* kHeavyRetryAfter_s = "1";

}  // namespace

class DaemonImpl {
 public:
  DaemonOptions options;
  std::unique_ptr<store::Store> store;
  Metrics metrics;
  std::unique_ptr<Runner> runner;
  std::unique_ptr<Service> service;
  std::vector<Route> routes;
  std::unique_ptr<HttpServer> http;
  std::shared_ptr<FaultInjector> faults;
  std::unique_ptr<HeavyGate> heavy;
  BoundAddress bound;

  HttpCallbacks Callbacks();
  std::optional<Reply> CheckHead(HttpRequest& request) const;
  Reply Handle(const HttpRequest& request);
  bool IsServedHost(const std::string& host_header) const;
  bool IsAllowedOrigin(const std::string& origin) const;
  bool IsOwnOrigin(const std::string& origin) const;
  void AddCorsHeaders(const HttpRequest& request, Reply& reply) const;
};

bool DaemonImpl::IsServedHost(const std::string& host_header) const {
  // Like Jupyter's check: a browser page of another site that resolved its own name to this machine
  // (DNS rebinding) sends that name, never one of these.
  // A daemon on a non-loopback address is reached by names nobody can list in advance (a container's
  // host, a cluster node) and always has a token (the listening rule): there the check is on only when
  // --allow-host names the hosts. On loopback, where --no-token is allowed, it is always on.
  if (!bound.loopback && options.allowed_hosts.empty()) return true;
  const std::string name = HostName(host_header);
  if (name.empty()) return false;
  if (IsIpLiteral(name) || name == "localhost" || name.ends_with(".localhost")) return true;
  if (name == Lower(options.host)) return true;
  for (const std::string& allowed : options.allowed_hosts) {
    if (allowed == "*" || Lower(allowed) == name) return true;
  }
  return false;
}

bool DaemonImpl::IsAllowedOrigin(const std::string& origin) const {
  return std::find(options.allowed_origins.begin(), options.allowed_origins.end(), origin) !=
         options.allowed_origins.end();
}

bool DaemonImpl::IsOwnOrigin(const std::string& origin) const {
  // The daemon's own pages are served from http://HOST:PORT where HOST is the --listen host, the bound
  // address, or (on loopback) any loopback name.
  const std::string suffix = ":" + std::to_string(bound.port);
  auto bracket = [](const std::string& host) {
    return host.find(':') != std::string::npos ? "[" + host + "]" : host;
  };
  std::vector<std::string> hosts = {bracket(options.host), bracket(bound.address)};
  if (bound.loopback) hosts.insert(hosts.end(), {"localhost", "127.0.0.1", "[::1]"});
  for (const std::string& host : hosts) {
    if (origin == "http://" + host + suffix) return true;
  }
  return false;
}

void DaemonImpl::AddCorsHeaders(const HttpRequest& request, Reply& reply) const {
  const std::optional<std::string> origin = request.Header("Origin");
  if (!origin || !IsAllowedOrigin(*origin)) return;
  reply.headers.emplace_back("Access-Control-Allow-Origin", *origin);
  reply.headers.emplace_back("Vary", "Origin");
  reply.headers.emplace_back("Access-Control-Expose-Headers", "Location, WWW-Authenticate, Retry-After");
}

std::optional<Reply> DaemonImpl::CheckHead(HttpRequest& request) const {
  const std::string instance = request.path.substr(0, 200);
  const auto refuse = [&](const ApiError& error) -> std::optional<Reply> {
    Reply reply = ProblemReply(error, instance);
    AddCorsHeaders(request, reply);
    return reply;
  };

  // Host: only the names this daemon serves (a missing Host is HTTP/1.0's, which the wire allows).
  if (const std::optional<std::string> host = request.Header("Host"); host && !IsServedHost(*host)) {
    return refuse(Forbidden("Host '" + host->substr(0, 100) +
                            "' is not a name this daemon serves; start tensegrityd with --allow-host NAME to "
                            "serve it."));
  }

  // Origin: allowed origins get CORS headers, and their preflights an answer (without a token: browsers
  // send none on a preflight); a foreign origin may read nothing (no CORS headers) and change nothing.
  const std::string origin = request.Header("Origin").value_or("");
  const bool allowed = !origin.empty() && IsAllowedOrigin(origin);
  if (allowed && request.method == "OPTIONS") {
    Reply reply;
    reply.status = 204;
    reply.content_type.clear();
    AddCorsHeaders(request, reply);
    reply.headers.emplace_back("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
    reply.headers.emplace_back("Access-Control-Allow-Headers", "Authorization, Content-Type");
    reply.headers.emplace_back("Access-Control-Max-Age", "600");
    return reply;
  }
  const bool changes_state =
      request.method != "GET" && request.method != "HEAD" && request.method != "OPTIONS";
  if (changes_state && !origin.empty() && !allowed && !IsOwnOrigin(origin)) {
    return refuse(Forbidden("Requests from origin " + origin.substr(0, 200) +
                            " may not change state; start tensegrityd with --allow-origin " +
                            origin.substr(0, 200) + " to allow it."));
  }

  const RouteMatch match = MatchRoute(routes, request.method, request.path);
  if (match.route) {
    request.matched = match.route;
    request.route = match.route->path;
    request.path_params = match.params;
  }
  const bool is_public = !RequiresToken(routes, request.path);

  // A fetch that a page of another site made (an <img>, a form, a script), which no Origin check sees on
  // a GET: browsers say so in Sec-Fetch-Site. It may start no work and read nothing of the API.
  const std::string fetch_site = Lower(request.Header("Sec-Fetch-Site").value_or(""));
  if (!is_public && !allowed && (fetch_site == "cross-site" || fetch_site == "same-site")) {
    return refuse(Forbidden("A page of another site may not use the API (Sec-Fetch-Site: " + fetch_site +
                            "); start tensegrityd with --allow-origin ORIGIN to allow one."));
  }

  // The bearer token on every route but the public ones, compared in constant time; the scheme is
  // case-insensitive (RFC 9110 §11.1). A browser's EventSource cannot send headers: the event stream
  // alone also takes ?access_token=.
  if (!options.token.empty() && !is_public) {
    const std::string given = request.Header("Authorization").value_or("");
    const bool ok = ConstantTimeEquals(BearerToken(given), options.token) ||
                    (request.path == kEventsPath && request.Query("access_token") &&
                     ConstantTimeEquals(*request.Query("access_token"), options.token));
    if (!ok) {
      return refuse(
          Unauthorized(given.empty() ? "Missing Authorization: Bearer token." : "Invalid bearer token."));
    }
  }

  // The route and its method.
  if (!match.route) {
    if (match.allowed.empty()) {
      return refuse(NotFound("No route matches " + request.method.substr(0, 20) + " " + instance + "."));
    }
    // The route table's methods of the path, and OPTIONS, which every path answers (this 204).
    std::string allow;
    for (const std::string& method : match.allowed) allow += method + ", ";
    allow += "OPTIONS";
    if (request.method == "OPTIONS") {
      Reply reply;
      reply.status = 204;
      reply.content_type.clear();
      reply.headers.emplace_back("Allow", allow);
      return reply;
    }
    auto reply = refuse(ApiError{
        405,
        request.method.substr(0, 20) + " is not allowed on " + instance + "; it allows " + allow + ".",
        {}});
    reply->headers.emplace_back("Allow", allow);
    return reply;
  }
  if (request.Header("Content-Type").value_or("").starts_with("multipart/form-data")) {
    return refuse(BadRequest("Multipart bodies are not accepted; send JSON."));
  }
  return std::nullopt;
}

Reply DaemonImpl::Handle(const HttpRequest& request) {
  const Route* route = request.matched;  // CheckHead routed it
  if (!route) return ProblemReply(Internal(), request.path.substr(0, 200));
  // Heavy requests (large replies or simulations) are admitted a few at a time; a streamed reply keeps
  // its slot until it ends.
  std::shared_ptr<HeavyGate::Slot> slot;
  if (route->heavy) {
    slot = heavy->TryEnter();
    if (!slot) {
      Reply reply = ProblemReply(
          Unavailable("Too many heavy requests are running (at most " +
                      std::to_string(options.max_heavy_requests) + " at once); retry in a moment."),
          request.path.substr(0, 200));
      reply.headers.emplace_back("Retry-After", kHeavyRetryAfter_s);
      AddCorsHeaders(request, reply);
      return reply;
    }
  }
  Reply reply = Dispatch(*route, *service, request);
  if (reply.stream && slot) {
    reply.stream = [stream = std::move(reply.stream), slot](const StreamWrite& write) {
      return stream(write);
    };
  }
  AddCorsHeaders(request, reply);
  return reply;
}

HttpCallbacks DaemonImpl::Callbacks() {
  HttpCallbacks callbacks;
  callbacks.check_head = [this](HttpRequest& request) { return CheckHead(request); };
  callbacks.handle = [this](const HttpRequest& request) { return Handle(request); };
  // The one shape of the wire's own refusals (malformed framing, timeouts, limits).
  callbacks.problem = [](int status, const std::string& detail, const HttpRequest& head) {
    ApiError error{status, detail, {}};
    if (status >= 500 && status != 503 && status != 505) error = Internal();
    return ProblemReply(error, head.path.substr(0, 200));
  };
  // Request metrics and the access log, labelled by route template so that ids do not make new series
  // (and the log never holds a query, which may carry the token). Any bytes may stand in the method:
  // only the standard ones become label values, so that clients can neither add series without bound
  // nor break the exposition format.
  callbacks.log = [this](const HttpRequest& request, const ReplyRecord& reply) {
    static constexpr std::string_view kMethods[] = {"GET",    "HEAD",  "POST",   "PUT",
                                                    "DELETE", "PATCH", "OPTIONS"};
    const bool standard =
        std::find(std::begin(kMethods), std::end(kMethods), request.method) != std::end(kMethods);
    const std::string method = standard ? request.method : "other";
    const std::string route = request.matched ? request.route : "unmatched";
    metrics.ObserveRequest(method, route, reply.status, reply.duration_s);
    nlohmann::ordered_json fields = {
        {"method", method},          {"route", route},
        {"status", reply.status},    {"duration_ms", std::round(reply.duration_s * 1e6) / 1e3},
        {"bytes", reply.body_bytes}, {"peer", request.remote_address}};
    if (!reply.completed) fields["completed"] = false;
    LogInfoWithFields("request", fields);
  };
  // Every reply: no framing by other sites (clickjacking), no content sniffing.
  callbacks.common_headers = {{"X-Content-Type-Options", "nosniff"},
                              {"X-Frame-Options", "DENY"},
                              {"Content-Security-Policy", "frame-ancestors 'none'"},
                              {"Referrer-Policy", "no-referrer"}};
  return callbacks;
}

base::Result<std::unique_ptr<Daemon>> Daemon::Create(const DaemonOptions& options) {
  auto impl = std::make_unique<DaemonImpl>();
  impl->options = options;

  // The database folder, then the store (migrations run inside Open).
  const std::filesystem::path db_path(options.db_path);
  std::error_code ec;
  if (db_path.has_parent_path()) std::filesystem::create_directories(db_path.parent_path(), ec);
  if (ec) {
    return base::Error{base::ErrorCode::kIoError, "--db",
                       "cannot create the folder of --db " + options.db_path + ": " + ec.message()};
  }
  store::StoreOptions store_options;
  bool fault_ok = true;
  impl->faults = ParseFaultSpec(options.fault_spec, fault_ok);
  if (!fault_ok)
    return base::Error{base::ErrorCode::kInvalidField, "--fault-injection",
                       "--fault-injection: expected N or N+ with N >= 1"};
  if (impl->faults) {
    store_options.fault_hook = [faults = impl->faults](std::string_view) { return faults->Next(); };
  }
  auto opened = store::Store::Open(options.db_path, store_options);
  if (!opened) {
    return base::Error{base::ErrorCode::kIoError, "--db",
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
  impl->heavy = std::make_unique<HeavyGate>(options.max_heavy_requests);

  // Bind now, so that a taken port is reported before anything runs.
  HttpServerOptions wire;
  wire.body_limit_bytes = options.body_limit_bytes;
  wire.read_timeout_s = options.read_timeout_s;
  wire.write_timeout_s = options.write_timeout_s;
  wire.max_connections = static_cast<size_t>(options.http_threads);
  auto http = HttpServer::Listen(options.host, options.port, wire, impl->Callbacks());
  if (!http) return base::Error{base::ErrorCode::kIoError, "--listen", http.error()};
  impl->http = std::move(http).value();
  impl->bound = impl->http->bound();
  // The listening rule, judged on the address actually bound (a name such as 127.evil.example may
  // resolve anywhere): only loopback is reachable without a token.
  if (!impl->bound.loopback && options.token.empty() && !options.insecure) {
    return base::Error{
        base::ErrorCode::kInvalidField, "--listen",
        "--listen " + options.host + " bound " + impl->bound.address +
            ", which is not a loopback address: it needs a token: drop --no-token (the default token, or "
            "--token-file), or add --insecure to serve it unauthenticated"};
  }
  return std::unique_ptr<Daemon>(new Daemon(std::move(impl)));
}

Daemon::Daemon(std::unique_ptr<DaemonImpl> impl) : impl_(std::move(impl)) {}

Daemon::~Daemon() { Stop(); }

int Daemon::port() const { return impl_->bound.port; }

bool Daemon::Serve() {
  impl_->runner->Start();
  spdlog::info("tensegrityd listening on {}:{} (database {})", impl_->bound.address, impl_->bound.port,
               impl_->options.db_path);
  return impl_->http->Serve();
}

void Daemon::Stop(int grace_ms) {
  impl_->service->CloseEvents();  // event streams end at once
  impl_->http->Stop();            // the listening socket closes; every connection is shut down
  impl_->runner->Stop(grace_ms);  // work that requests started on the pool ends too
  impl_->http->Join();
  // Then the WAL into the .db and every connection closed, so that the .db file stands alone; a job
  // thread still inside an evaluation can write nothing more (it resumes from its last commit).
  if (auto closed = impl_->store->Close(); !closed) {
    spdlog::warn("closing the database: {}", closed.error().message);
  }
}

}  // namespace server
