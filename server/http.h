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

// One request after routing. Thread safety: constant.
struct HttpRequest {
  std::string method;                    // "GET", "POST", ...
  std::string path;                      // as received, without the query
  std::string route;                     // the matching template, e.g. "/v1/jobs/{id}"
  std::vector<std::string> path_params;  // the values of the template's {…} parts, in order
  std::multimap<std::string, std::string> query;
  std::multimap<std::string, std::string> headers;  // names as received
  std::string body;                                 // raw bytes, whatever the content type

  // The first value of query parameter `name`, if present.
  std::optional<std::string> Query(const std::string& name) const;
  // The first value of header `name` (any case), if present.
  std::optional<std::string> Header(const std::string& name) const;
};

// Writes bytes of a streaming reply to the client; false once the client is gone.
using StreamWrite = std::function<bool(std::string_view)>;
// A streaming body (server-sent events): called again and again until it returns false (done or the
// client gone). Each call waits at most about a second, so that a stopping daemon is not held up, and
// writes what it has through `write`. It must not throw.
using StreamBody = std::function<bool(const StreamWrite& write)>;

// One reply. Handlers fill it; routes.cc writes it. Thread safety: none.
struct Reply {
  int status = 200;
  std::string content_type = kJsonContentType;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  StreamBody stream;  // when set, the body is streamed (chunked) from it instead of `body`
};

// A JSON reply with the given status.
Reply JsonReply(const nlohmann::json& body, int status = 200);

// The request body parsed as JSON by base::ParseJson: 400 when empty, when malformed (naming the byte
// where it broke), and when nested deeper than base::kMaxJsonDepth (64) levels (naming the bound).
Expected<nlohmann::json> ParseJsonBody(const HttpRequest& request);

// Checked parsers for query values: an integer in [min, max] (422 naming `field` otherwise).
Expected<int64_t> ParseIntParam(const std::string& text, const std::string& field, int64_t min, int64_t max);
Expected<double> ParseDoubleParam(const std::string& text, const std::string& field, double min, double max);

// Constant-time comparison of two byte strings (the time depends only on the lengths).
bool ConstantTimeEquals(const std::string& a, const std::string& b);

}  // namespace server
