#include "server/http_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/beast/core/buffers_range.hpp>
#include <boost/beast/http/error.hpp>
#include <boost/beast/http/parser.hpp>
#include <boost/beast/http/string_body.hpp>
#include <cctype>
#include <chrono>
#include <cstring>
#include <ctime>
#include <list>
#include <mutex>
#include <thread>

namespace server {

namespace http = boost::beast::http;
using Clock = std::chrono::steady_clock;

std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space) {
  const auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '+' && plus_is_space) {
      out += ' ';
    } else if (c != '%') {
      out += c;
    } else {
      if (i + 2 >= text.size()) return std::nullopt;
      const int high = hex(text[i + 1]), low = hex(text[i + 2]);
      if (high < 0 || low < 0) return std::nullopt;
      out += static_cast<char>(high * 16 + low);
      i += 2;
    }
  }
  return out;
}

namespace {

// An IMF-fixdate for the Date header (RFC 9110 §5.6.7).
std::string HttpDate() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[64];
  std::strftime(text, sizeof text, "%a, %d %b %Y %H:%M:%S GMT", &utc);
  return text;
}

bool IsLoopbackAddress(const sockaddr_storage& address) {
  if (address.ss_family == AF_INET) {
    const auto* v4 = reinterpret_cast<const sockaddr_in*>(&address);
    return (ntohl(v4->sin_addr.s_addr) >> 24) == 127;
  }
  if (address.ss_family == AF_INET6) {
    const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&address);
    if (IN6_IS_ADDR_LOOPBACK(&v6->sin6_addr)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6->sin6_addr) && v6->sin6_addr.s6_addr[12] == 127;
  }
  return false;
}

// The numeric address and port of a socket address.
std::pair<std::string, int> NumericAddress(const sockaddr_storage& address) {
  char host[INET6_ADDRSTRLEN] = "";
  int port = 0;
  if (address.ss_family == AF_INET) {
    const auto* v4 = reinterpret_cast<const sockaddr_in*>(&address);
    inet_ntop(AF_INET, &v4->sin_addr, host, sizeof host);
    port = ntohs(v4->sin_port);
  } else if (address.ss_family == AF_INET6) {
    const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&address);
    inet_ntop(AF_INET6, &v6->sin6_addr, host, sizeof host);
    port = ntohs(v6->sin6_port);
  }
  return {host, port};
}

// What a look at a connected socket found.
enum class Peer {
  kOpen,        // nothing to say
  kHalfClosed,  // it sent FIN: it sends nothing more, but may still read (or may be gone)
  kGone,        // reset, or shut down both ways: nothing can reach it
};

// One accepted connection: a non-blocking socket, what was read of it but not parsed yet, and I/O with
// deadlines. Thread safety: none (one connection thread).
class Connection {
 public:
  Connection(int fd, std::string remote) : fd_(fd), remote_(std::move(remote)) {}

  const std::string& remote() const { return remote_; }
  std::string& buffer() { return buffer_; }
  bool saw_eof() const { return eof_; }

  // Reads what is available into the buffer, waiting until `deadline` for at least one byte. False on
  // a timeout, end of file or error (then saw_eof() tells end of file).
  bool ReadMore(Clock::time_point deadline) {
    if (eof_) return false;
    char chunk[16384];
    for (;;) {
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n > 0) {
        buffer_.append(chunk, static_cast<size_t>(n));
        return true;
      }
      if (n == 0) {
        eof_ = true;
        return false;
      }
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return false;
      if (!Wait(POLLIN, deadline)) return false;
    }
  }

  // Writes all of `data`; each wait for room lasts at most `timeout`. False once the peer is gone or
  // made no room in time.
  bool WriteAll(std::string_view data, std::chrono::milliseconds timeout) {
    while (!data.empty()) {
      const ssize_t n = ::send(fd_, data.data(), data.size(), MSG_NOSIGNAL);
      if (n > 0) {
        data.remove_prefix(static_cast<size_t>(n));
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return false;
      if (!Wait(POLLOUT, Clock::now() + timeout)) return false;
    }
    return true;
  }

  // Whether the peer is still there, without waiting.
  Peer Look() const {
    pollfd p{fd_, static_cast<short>(POLLIN | POLLRDHUP), 0};
    if (::poll(&p, 1, 0) <= 0) return Peer::kOpen;
    if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) return Peer::kGone;
    if (p.revents & POLLRDHUP) return Peer::kHalfClosed;
    return Peer::kOpen;
  }

  // After a reply to a request whose body was not read: stop sending, then read and drop what the
  // client still sends for a moment, so that closing does not reset the connection before the client
  // has read the reply (RFC 9112 §9.6).
  void LingeringClose() {
    ::shutdown(fd_, SHUT_WR);
    const auto deadline = Clock::now() + std::chrono::milliseconds(500);
    size_t dropped = 0;
    while (dropped < (1u << 20)) {
      buffer_.clear();
      if (!ReadMore(deadline)) break;
      dropped += buffer_.size();
    }
  }

 private:
  // Polls for `events` until `deadline`; false on a timeout or a dead socket.
  bool Wait(short events, Clock::time_point deadline) const {
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return false;
      pollfd p{fd_, events, 0};
      const int ready = ::poll(&p, 1, static_cast<int>(std::min<int64_t>(left.count(), 1000)));
      if (ready < 0 && errno != EINTR) return false;
      if (ready > 0) return (p.revents & POLLNVAL) == 0;
    }
  }

  int fd_;
  std::string remote_;
  std::string buffer_;
  bool eof_ = false;
};

}  // namespace

class HttpServer::Impl {
 public:
  Impl(int listen_fd, BoundAddress bound, HttpServerOptions options, HttpCallbacks callbacks)
      : listen_fd_(listen_fd),
        bound_(std::move(bound)),
        options_(options),
        callbacks_(std::move(callbacks)) {}

  ~Impl() {
    Stop();
    JoinAll();
    if (listen_fd_ >= 0) ::close(listen_fd_);
  }

  const BoundAddress& bound() const { return bound_; }

  bool Serve() {
    for (;;) {
      pollfd p{listen_fd_, POLLIN, 0};
      const int ready = ::poll(&p, 1, 200);
      if (stopping_.load()) return true;
      Reap();
      if (ready <= 0) continue;
      sockaddr_storage peer{};
      socklen_t length = sizeof peer;
      const int fd =
          ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&peer), &length, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd < 0) {
        if (errno == EINTR || errno == EAGAIN || errno == ECONNABORTED || errno == EMFILE ||
            errno == ENFILE || errno == ENOBUFS || errno == ENOMEM)
          continue;
        if (stopping_.load()) return true;
        spdlog::error("accept failed: {}", std::strerror(errno));
        return false;
      }
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      Start(fd, NumericAddress(peer).first);
    }
  }

  void Stop() {
    {
      std::lock_guard lock(mutex_);
      if (!stopping_.exchange(true)) ::shutdown(listen_fd_, SHUT_RDWR);
      for (const auto& worker : workers_) {
        if (!worker->done) ::shutdown(worker->fd, SHUT_RDWR);
      }
    }
  }

  // Joins every connection thread (after Stop).
  void JoinAll() {
    std::list<std::unique_ptr<Worker>> all;
    {
      std::lock_guard lock(mutex_);
      all.swap(workers_);
    }
    for (auto& worker : all) {
      if (worker->thread.joinable()) worker->thread.join();
    }
  }

 private:
  struct Worker {
    int fd = -1;
    std::atomic<bool> done{false};
    std::thread thread;
  };

  // Starts a thread for connection `fd`, or refuses it with 503 when max_connections are open.
  void Start(int fd, std::string remote) {
    std::lock_guard lock(mutex_);
    if (stopping_.load()) {
      ::close(fd);
      return;
    }
    if (workers_.size() >= options_.max_connections) {
      Connection connection(fd, std::move(remote));
      HttpRequest none;
      Reply reply = Problem(503, "Too many open connections; try again.", none);
      reply.headers.emplace_back("Retry-After", "1");
      size_t sent = 0;
      WriteReply(connection, reply, {.close = true}, sent);
      ::close(fd);
      return;
    }
    auto worker = std::make_unique<Worker>();
    worker->fd = fd;
    Worker* self = worker.get();
    try {
      worker->thread = std::thread([this, self, remote = std::move(remote)]() mutable {
        try {
          ServeConnection(self->fd, std::move(remote));
        } catch (...) {
          spdlog::error("exception in an HTTP connection thread");
        }
        ::close(self->fd);
        self->done = true;
      });
    } catch (const std::exception& e) {
      spdlog::error("cannot start an HTTP connection thread: {}", e.what());
      ::close(fd);
      return;
    }
    workers_.push_back(std::move(worker));
  }

  // Joins the threads of closed connections.
  void Reap() {
    std::list<std::unique_ptr<Worker>> finished;
    {
      std::lock_guard lock(mutex_);
      for (auto it = workers_.begin(); it != workers_.end();) {
        if ((*it)->done) {
          finished.push_back(std::move(*it));
          it = workers_.erase(it);
        } else {
          ++it;
        }
      }
    }
    for (auto& worker : finished) worker->thread.join();
  }

  Reply Problem(int status, const std::string& detail, const HttpRequest& head) const {
    try {
      if (callbacks_.problem) return callbacks_.problem(status, detail, head);
    } catch (...) {
      spdlog::error("exception in the HTTP problem callback");
    }
    Reply reply;
    reply.status = status;
    reply.content_type = "text/plain";
    reply.body = detail;
    return reply;
  }

  // Reports one reply of a request whose first byte was read at `start`.
  void Log(const HttpRequest& request, int status, size_t body_bytes, bool completed,
           Clock::time_point start) const {
    try {
      const ReplyRecord record{status, body_bytes,
                               std::chrono::duration<double>(Clock::now() - start).count(), completed};
      if (callbacks_.log) callbacks_.log(request, record);
    } catch (...) {
      spdlog::error("exception in the HTTP log callback");
    }
  }

  // Serves requests on one connection until it closes, idles past the keep-alive timeout, or the
  // server stops.
  void ServeConnection(int fd, std::string remote) {
    Connection connection(fd, std::move(remote));
    for (bool first = true; !stopping_.load(); first = false) {
      if (connection.buffer().empty()) {
        const auto idle = first ? std::chrono::milliseconds(options_.read_timeout_s * 1000)
                                : std::chrono::milliseconds(options_.keep_alive_timeout_ms);
        if (!connection.ReadMore(Clock::now() + idle)) return;
      }
      if (!ServeRequest(connection)) return;
    }
  }

  // Reads, answers and logs one request. True when the connection may carry another.
  bool ServeRequest(Connection& connection) {
    const Clock::time_point start = Clock::now();
    const auto deadline = start + std::chrono::seconds(options_.read_timeout_s);
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(options_.max_header_bytes));
    parser.body_limit(options_.body_limit_bytes);
    parser.eager(false);
    HttpRequest request;
    request.remote_address = connection.remote();

    // A refusal by the wire: the reply, then the connection closes (its framing cannot be trusted).
    const auto refuse = [&](int status, const std::string& detail) {
      Reply reply = Problem(status, detail, request);
      size_t sent = 0;
      const bool written = WriteReply(connection, reply, {.close = true}, sent);
      Log(request, status, sent, written, start);
      connection.LingeringClose();
      return false;
    };

    // The head.
    while (!parser.is_header_done()) {
      boost::system::error_code ec;
      const size_t used =
          connection.buffer().empty() ? 0 : parser.put(boost::asio::buffer(connection.buffer()), ec);
      connection.buffer().erase(0, used);
      if (ec == http::error::header_limit) {
        const size_t line_end = connection.buffer().find("\r\n");
        if (line_end == std::string::npos || line_end > options_.max_target_bytes)
          return refuse(414, "The request target is longer than " +
                                 std::to_string(options_.max_target_bytes) + " bytes.");
        return refuse(
            431, "The request head is longer than " + std::to_string(options_.max_header_bytes) + " bytes.");
      }
      if (ec == http::error::body_limit)
        return refuse(413,
                      "The request body exceeds " + std::to_string(options_.body_limit_bytes) + " bytes.");
      if (ec && ec != http::error::need_more) return refuse(400, "Malformed request: " + ec.message() + ".");
      if (parser.is_header_done()) break;
      if (connection.buffer().size() > options_.max_header_bytes)
        return refuse(431, "The request head is too long.");
      if (!connection.ReadMore(deadline)) {
        if (connection.saw_eof() || connection.buffer().empty()) return false;  // gone before a request
        return refuse(
            408, "The request head did not arrive within " + std::to_string(options_.read_timeout_s) + " s.");
      }
    }
    auto& message = parser.get();
    request.method = std::string(message.method_string());
    const std::string_view target(message.target().data(), message.target().size());
    const size_t question = target.find('?');
    request.path = std::string(target.substr(0, question));
    for (const auto& field : message) {
      request.headers.emplace(std::string(field.name_string()), std::string(field.value()));
    }

    // What the wire itself refuses: versions, framing, targets, Host, expectations.
    if (message.version() != 10 && message.version() != 11)
      return refuse(505, "Only HTTP/1.0 and HTTP/1.1 are served.");
    if (target.size() > options_.max_target_bytes)
      return refuse(
          414, "The request target is longer than " + std::to_string(options_.max_target_bytes) + " bytes.");
    if (message.count(http::field::transfer_encoding) > 0 && (!parser.chunked() || message.version() == 10))
      return refuse(400, "Transfer-Encoding must end in chunked (HTTP/1.1); no other coding is accepted.");
    if (target.empty() || target.front() != '/') {
      if (!(request.method == "OPTIONS" && target == "*"))
        return refuse(400, "The request target must be a path starting with '/'.");
    }
    if (question != std::string_view::npos && !ParseQuery(target.substr(question + 1), request.query))
      return refuse(400, "The query string has a malformed percent-escape.");
    if (message.version() == 11 && message.count(http::field::host) != 1)
      return refuse(400, "An HTTP/1.1 request needs exactly one Host header.");
    const auto expect = message.find(http::field::expect);
    const bool wants_continue =
        expect != message.end() && boost::beast::iequals(expect->value(), "100-continue");
    if (expect != message.end() && !wants_continue)
      return refuse(417, "Only Expect: 100-continue is understood.");

    // The daemon's checks of the head, before any body byte is read.
    std::optional<Reply> refused;
    try {
      if (callbacks_.check_head) refused = callbacks_.check_head(request);
    } catch (...) {
      spdlog::error("exception in the HTTP head check");
      refused = Problem(500, "Internal error.", request);
    }
    const bool has_body = parser.chunked() || (parser.content_length() && *parser.content_length() > 0);
    if (refused) {
      const bool unread = has_body && !parser.is_done();
      size_t sent = 0;
      const bool written = WriteReply(connection, *refused,
                                      {.close = unread || !message.keep_alive(),
                                       .head_only = request.method == "HEAD",
                                       .http10 = message.version() == 10},
                                      sent);
      Log(request, refused->status, sent, written, start);
      if (unread) connection.LingeringClose();
      return !unread && message.keep_alive() && !connection.saw_eof();
    }

    // The body.
    if (has_body && !parser.is_done()) {
      if (wants_continue && message.version() == 11 &&
          !connection.WriteAll("HTTP/1.1 100 Continue\r\n\r\n",
                               std::chrono::seconds(options_.write_timeout_s)))
        return false;
      parser.eager(true);
      for (;;) {
        boost::system::error_code ec;
        const size_t used =
            connection.buffer().empty() ? 0 : parser.put(boost::asio::buffer(connection.buffer()), ec);
        connection.buffer().erase(0, used);
        if (ec == http::error::body_limit)
          return refuse(413,
                        "The request body exceeds " + std::to_string(options_.body_limit_bytes) + " bytes.");
        if (ec && ec != http::error::need_more)
          return refuse(400, "Malformed request body: " + ec.message() + ".");
        if (parser.is_done()) break;
        if (!connection.ReadMore(deadline)) {
          if (connection.saw_eof()) return false;  // gone before the end of its body
          return refuse(408, "The request body did not arrive within " +
                                 std::to_string(options_.read_timeout_s) + " s.");
        }
      }
    }
    request.body = std::move(message.body());

    // The answer.
    Reply reply;
    try {
      reply = callbacks_.handle(request);
    } catch (...) {
      spdlog::error("exception in an HTTP handler");
      reply = Problem(500, "Internal error.", request);
    }
    // A client that half-closed after its request gets its reply, and then the connection closes.
    const bool close = !message.keep_alive() || connection.saw_eof() || stopping_.load();
    size_t sent = 0;
    const bool written = WriteReply(
        connection, reply,
        {.close = close, .head_only = request.method == "HEAD", .http10 = message.version() == 10}, sent);
    Log(request, reply.status, sent, written, start);
    return written && !close;
  }

  // Parses "a=1&b=%20x" into `query` (first value first); false for a malformed escape.
  static bool ParseQuery(std::string_view text, std::multimap<std::string, std::string>& query) {
    while (!text.empty()) {
      const size_t amp = text.find('&');
      const std::string_view pair = text.substr(0, amp);
      text = amp == std::string_view::npos ? std::string_view() : text.substr(amp + 1);
      if (pair.empty()) continue;
      const size_t equals = pair.find('=');
      auto key = PercentDecode(pair.substr(0, equals), true);
      auto value = PercentDecode(equals == std::string_view::npos ? "" : pair.substr(equals + 1), true);
      if (!key || !value) return false;
      query.emplace(std::move(*key), std::move(*value));
    }
    return true;
  }

  // How a reply goes out: whether the connection closes after it, whether it is the reply to a HEAD
  // (the head alone), and whether the client speaks HTTP/1.0 (no chunks: a stream ends with the close).
  struct ReplyMode {
    bool close = false;
    bool head_only = false;
    bool http10 = false;
  };

  // Writes `reply` (its head, then its body or its stream), adding the body bytes written to `sent`.
  // False when the client is gone.
  bool WriteReply(Connection& connection, Reply& reply, ReplyMode mode, size_t& sent) {
    const auto timeout = std::chrono::milliseconds(options_.write_timeout_s * 1000);
    const bool no_body =
        reply.status == 204 || reply.status == 304 || (reply.status >= 100 && reply.status < 200);
    const bool head_only = mode.head_only;
    const bool close = mode.close || (reply.stream && mode.http10);
    std::string head = "HTTP/1.1 " + std::to_string(reply.status) + " " + StatusTitle(reply.status) + "\r\n";
    head += "Date: " + HttpDate() + "\r\n";
    if (!no_body && (!reply.body.empty() || reply.stream || !reply.content_type.empty()))
      head += "Content-Type: " + reply.content_type + "\r\n";
    const bool chunked = reply.stream && !head_only && !no_body && !mode.http10;
    if (!no_body && !reply.stream) head += "Content-Length: " + std::to_string(reply.body.size()) + "\r\n";
    if (chunked) head += "Transfer-Encoding: chunked\r\n";
    if (close) head += "Connection: close\r\n";
    for (const auto& [name, value] : callbacks_.common_headers) head += name + ": " + value + "\r\n";
    for (const auto& [name, value] : reply.headers) head += name + ": " + value + "\r\n";
    head += "\r\n";
    if (no_body || head_only || !reply.stream) {
      if (!no_body && !head_only) head += reply.body;
      if (!connection.WriteAll(head, timeout)) return false;
      if (!no_body && !head_only) sent += reply.body.size();
      return true;
    }
    if (!connection.WriteAll(head, timeout)) return false;

    // The stream, in chunks; between calls, a look at the client (and one probe once it sent FIN).
    const StreamWrite write = [&](std::string_view data) {
      if (data.empty()) return true;
      bool ok = false;
      if (!chunked) {
        ok = connection.WriteAll(data, timeout);
      } else {
        char size[32];
        const int n = std::snprintf(size, sizeof size, "%zx\r\n", data.size());
        std::string chunk(size, static_cast<size_t>(n));
        chunk.append(data);
        chunk += "\r\n";
        ok = connection.WriteAll(chunk, timeout);
      }
      if (ok) sent += data.size();
      return ok;
    };
    bool probed = false;
    for (;;) {
      const Peer peer = connection.Look();
      if (peer == Peer::kGone || stopping_.load()) return false;
      if (peer == Peer::kHalfClosed && reply.stream_ends_on_fin) return false;
      if (peer == Peer::kHalfClosed && !probed) {
        probed = true;
        if (!reply.stream_probe.empty() && !write(reply.stream_probe)) return false;
      }
      StreamStep step = StreamStep::kAbort;
      try {
        step = reply.stream(write);
      } catch (...) {
        spdlog::error("exception in a streamed reply");
      }
      if (step == StreamStep::kAbort) return false;  // no last chunk: the client sees the reply cut
      if (step == StreamStep::kEnd) break;
    }
    return !chunked || connection.WriteAll("0\r\n\r\n", timeout);
  }

  const int listen_fd_;
  const BoundAddress bound_;
  const HttpServerOptions options_;
  const HttpCallbacks callbacks_;
  std::atomic<bool> stopping_{false};
  std::mutex mutex_;
  std::list<std::unique_ptr<Worker>> workers_;  // guarded by mutex_
};

base::Result<std::unique_ptr<HttpServer>, std::string> HttpServer::Listen(const std::string& host, int port,
                                                                          HttpServerOptions options,
                                                                          HttpCallbacks callbacks) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  if (const int rc = ::getaddrinfo(host.empty() ? nullptr : host.c_str(), service.c_str(), &hints, &found);
      rc != 0)
    return std::string("cannot resolve '") + host + "': " + ::gai_strerror(rc);
  std::string last_error = "no address";
  int fd = -1;
  for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last_error = std::strerror(errno);
      continue;
    }
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, 1024) == 0) break;
    last_error = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  ::freeaddrinfo(found);
  if (fd < 0) return "cannot listen on " + host + ":" + service + ": " + last_error;
  sockaddr_storage local{};
  socklen_t length = sizeof local;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &length);
  BoundAddress bound;
  std::tie(bound.address, bound.port) = NumericAddress(local);
  bound.loopback = IsLoopbackAddress(local);
  return std::unique_ptr<HttpServer>(
      new HttpServer(std::make_unique<Impl>(fd, std::move(bound), options, std::move(callbacks))));
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() = default;
const BoundAddress& HttpServer::bound() const { return impl_->bound(); }
bool HttpServer::Serve() { return impl_->Serve(); }
void HttpServer::Stop() { impl_->Stop(); }
void HttpServer::Join() { impl_->JoinAll(); }

}  // namespace server
