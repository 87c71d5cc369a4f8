// Transport-neutral request and reply values seen by handlers, and the checked helpers that parse path
// and query strings. Handlers never see httplib types.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/json.h"
#include "server/problem.h"

namespace server {

struct Route;

// One request after routing. Thread safety: constant.
struct HttpRequest {
  std::string method;                    // "GET", "POST", ...
  std::string path;                      // as received, without the query
  std::string route;                     // the matching template, e.g. "/v1/jobs/{id}"
  const Route* matched = nullptr;        // its row of the route table (server/routes.h), once routed
  std::vector<std::string> path_params;  // the values of the template's {…} parts, in order
  std::multimap<std::string, std::string> query;
  std::multimap<std::string, std::string> headers;  // names as received
  std::string body;                                 // raw bytes, whatever the content type
  std::string remote_address;                       // the client's numeric address ("127.0.0.1")

  // The first value of query parameter `name`, if present.
  std::optional<std::string> Query(const std::string& name) const;
  // The first value of header `name` (any case), if present.
  std::optional<std::string> Header(const std::string& name) const;
};

// Writes bytes of a streaming reply to the client; false once the client is gone.
using StreamWrite = std::function<bool(std::string_view)>;
// What a streaming body says after each call: more to come, the end (the reply is complete), or an abort
// (it cannot be completed, e.g. the daemon is stopping: the connection closes without the last chunk, so
// that the client sees a truncated reply, never a whole-looking one).
enum class StreamStep { kMore, kEnd, kAbort };

// A streaming body (server-sent events, trajectories, histories): called again and again until it
// returns kEnd or kAbort (a failed write means the client is gone: abort). Each call waits at most about half
// a second, so that a client that left or a stopping daemon is noticed between calls, and writes what it has
// through `write`. It must not throw. When the client goes, the wire stops calling it and destroys it:
// whatever work it started must end then (its destructor cancels it).
using StreamBody = std::function<StreamStep(const StreamWrite& write)>;

// One reply. Handlers fill it; routes.cc writes it. Thread safety: none.
struct Reply {
  int status = 200;
  std::string content_type = kJsonContentType;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  StreamBody stream;  // when set, the body is streamed (chunked) from it instead of `body`
  // Bytes that may stand anywhere between two writes of `stream` without changing what the reader gets
  // (JSON whitespace): the wire sends them once when the client has sent FIN, to tell a half-closed
  // client (which acknowledges them) from a gone one (which resets). Empty: the stream cannot be
  // probed, and a gone client is noticed at the stream's next write.
  std::string stream_probe;
  // Whether a client's FIN ends the stream (an endless one, the event stream: its reader never
  // half-closes while it reads, and a TCP forward whose browser left keeps acknowledging bytes).
  bool stream_ends_on_fin = false;
};

// A JSON reply with the given status.
Reply JsonReply(const nlohmann::json& body, int status = 200);

// The request body parsed as JSON by base::ParseJson: 400 when empty, when malformed (naming the byte
// where it broke), and when nested deeper than base::kMaxJsonDepth (64) levels (naming the bound).
Expected<nlohmann::json> ParseJsonBody(const HttpRequest& request);

// Checked parsers for query values: an integer (T is int64_t or uint64_t) or a finite number in
// [min, max] (422 naming `field` otherwise).
template <class T>
Expected<T> ParseIntegerParam(const std::string& text, const std::string& field, T min, T max);
Expected<double> ParseDoubleParam(const std::string& text, const std::string& field, double min, double max);

// Constant-time comparison of two byte strings (the time depends only on the lengths).
bool ConstantTimeEquals(const std::string& a, const std::string& b);

}  // namespace server
