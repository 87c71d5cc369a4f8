// Transport-neutral request and reply values seen by handlers, and the checked helpers that parse path
// and query strings. Handlers never see httplib types.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "server/problem.h"

namespace server {

// One request after routing. Thread safety: constant.
struct HttpRequest {
  std::string method;                    // "GET", "POST", ...
  std::string path;                      // as received, without the query
  std::string route;                     // the matching template, e.g. "/v1/jobs/{id}"
  std::vector<std::string> path_params;  // the values of the template's {…} parts, in order
  std::multimap<std::string, std::string> query;
  std::string body;  // raw bytes, whatever the content type

  // The first value of query parameter `name`, if present.
  std::optional<std::string> Query(const std::string& name) const;
};

// One reply. Handlers fill it; routes.cc writes it. Thread safety: none.
struct Reply {
  int status = 200;
  std::string content_type = kJsonContentType;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

// A JSON reply with the given status.
Reply JsonReply(const nlohmann::json& body, int status = 200);

// The request body parsed as JSON (400 naming the position when malformed, 400 when empty).
Expected<nlohmann::json> ParseJsonBody(const HttpRequest& request);

// Checked parsers for query values: an integer in [min, max] (422 naming `field` otherwise).
Expected<int64_t> ParseIntParam(const std::string& text, const std::string& field, int64_t min, int64_t max);
Expected<double> ParseDoubleParam(const std::string& text, const std::string& field, double min, double max);

// Constant-time comparison of two byte strings (the time depends only on the lengths).
bool ConstantTimeEquals(const std::string& a, const std::string& b);

}  // namespace server
