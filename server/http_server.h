// The HTTP/1.1 wire of tensegrityd (docs/http.md, "Limits"): a listening socket, one thread per open
// connection (started on demand, at most max_connections), Boost.Beast's strict request parser, and
// replies written by hand. It knows nothing of routes, tokens or origins: the daemon decides those in
// its callbacks (server/daemon.cc). What it guarantees on its own:
// - framing: a request whose length is ambiguous (conflicting Content-Length, a Transfer-Encoding that
//   does not end in chunked, both at once) is refused with 400 and the connection closed, before any
//   body byte is read; a request without either has no body (RFC 9112 §6.3), so nothing waits for one;
// - bounds: the request target (414), the head (431), the body (413), and the whole request, which must
//   arrive within read_timeout_s of its first byte (408); each write must make progress within
//   write_timeout_s;
// - a client that half-closes its side after sending its request still gets its reply;
// - a streamed reply ends as soon as the client is gone: between calls of the stream body the socket is
//   checked, and a client that sent FIN is probed (Reply::stream_probe) so that a closed peer answers
//   with a reset instead of looking like a half-closed one;
// - no exception from a callback leaves a connection thread (it becomes a 500).
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "base/result.h"
#include "server/http.h"

namespace server {

// Limits of the wire. The defaults are DaemonOptions'.
struct HttpServerOptions {
  size_t body_limit_bytes = 1 << 20;
  int read_timeout_s = 10;             // a whole request, head and body, from its first byte
  int write_timeout_s = 10;            // without progress, a write fails and the connection closes
  int keep_alive_timeout_ms = 1000;    // an idle keep-alive connection closes after this
  size_t max_connections = 512;        // connections past this get 503 and are closed
  size_t max_target_bytes = 8192;      // a longer request target gets 414
  size_t max_header_bytes = 64 << 10;  // a longer head gets 431
};

// What the wire knows of one reply once it is written (or abandoned): the access log and the metrics.
struct ReplyRecord {
  int status = 0;
  size_t body_bytes = 0;  // body bytes written (a stream's data without its chunk framing; 0 for HEAD)
  double duration_s = 0;  // from the request's first byte read to its reply's last byte written [s]
  bool completed = true;  // false when the client went away or a stream was cut short
};

// The daemon's side of the wire. Each callback runs on a connection thread and may run on many at once.
struct HttpCallbacks {
  // Called once a request's head has been read, before its body: a reply refuses the request (its body
  // is then never read, and the connection closes after the reply); nullopt lets it go on. It may fill
  // in the request's route and path parameters.
  std::function<std::optional<Reply>(HttpRequest& head)> check_head;
  // Answers a complete request.
  std::function<Reply(const HttpRequest& request)> handle;
  // The reply for a request the wire refuses itself (400, 408, 413, 414, 417, 431, 501, 503, 505):
  // `head` holds what was read of it (possibly only the method and path, or nothing).
  std::function<Reply(int status, const std::string& detail, const HttpRequest& head)> problem;
  // Called once per reply written (or abandoned): the access log and metrics.
  std::function<void(const HttpRequest& request, const ReplyRecord& reply)> log;
  // Headers added to every reply (security headers).
  std::vector<std::pair<std::string, std::string>> common_headers;
};

// What binding the listening socket gave.
struct BoundAddress {
  std::string address;  // numeric, e.g. "127.0.0.1" or "::1"
  int port = 0;
  bool loopback = false;  // 127.0.0.0/8, ::1 or an IPv4-mapped 127.x address
};

// Thread safety: Stop() from any thread; the rest from the owning thread.
class HttpServer {
 public:
  // Resolves `host` (numeric or a name), binds the first of its addresses that binds on `port` (0: any
  // free port) and listens. The error says what failed.
  static base::Result<std::unique_ptr<HttpServer>, std::string> Listen(const std::string& host, int port,
                                                                       HttpServerOptions options,
                                                                       HttpCallbacks callbacks);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  const BoundAddress& bound() const;

  // Accepts and serves connections until Stop(). Returns false if accepting failed for another reason.
  bool Serve();

  // Closes the listening socket and shuts every open connection down both ways (a thread inside a
  // handler finishes it; a stream ends at its next check). Does not wait. Idempotent.
  void Stop();

  // Waits for every connection thread to end (after Stop; the destructor does it too).
  void Join();

 private:
  class Impl;
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// "%41b" -> "Ab"; with `plus_is_space`, '+' is a space (query strings). Nullopt for a malformed escape.
std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space);

}  // namespace server
