// The route table of DESIGN.md §11: every route, one line each, in server/routes.cc. The HTTP layer
// (daemon.cc) installs it, the OpenAPI document is generated from it, and metrics are labelled by it.
#pragma once

#include <exception>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "server/http.h"
#include "server/problem.h"

namespace server {

class Service;

using HandlerFn = Expected<Reply> (*)(Service& service, const HttpRequest& request);

// A query parameter of a route: its name, JSON Schema and one line for the API document.
struct Param {
  const char* name;
  nlohmann::json schema;
  const char* description;
};

// A numeric query parameter, declared once: the route table documents it (ToParam) and its handler reads
// it (Read) with the same name, bounds and default. T is int64_t, uint64_t or double.
template <class T>
struct NumberQuery {
  const char* name;
  T min;
  T max;
  std::optional<T> fallback;  // the value when absent; none: the handler decides (its description says how)
  const char* description;

  Param ToParam() const {
    nlohmann::json schema = {
        {"type", std::is_integral_v<T> ? "integer" : "number"}, {"minimum", min}, {"maximum", max}};
    if (fallback) schema["default"] = *fallback;
    return {name, std::move(schema), description};
  }
  // The parameter's value in `request`, else the fallback; a malformed or out-of-range value is added
  // to `errors` (named) and gives the fallback.
  std::optional<T> Read(const HttpRequest& request, std::vector<FieldError>& errors) const {
    const std::optional<std::string> text = request.Query(name);
    if (!text) return fallback;
    Expected<T> parsed = [&]() -> Expected<T> {
      if constexpr (std::is_integral_v<T>) {
        return ParseIntegerParam<T>(*text, name, min, max);
      } else {
        return ParseDoubleParam(*text, name, min, max);
      }
    }();
    if (!parsed) {
      errors.insert(errors.end(), parsed.error().errors.begin(), parsed.error().errors.end());
      return fallback;
    }
    return *parsed;
  }
};

// One documented successful reply of a route: `schema` names a component schema of the API document
// ("Job"), empty for a plain string body; `media` is its content type, empty for no body.
struct Outcome {
  int status;
  const char* description;
  const char* schema = "";
  const char* media = kJsonContentType;
  bool location = false;  // whether it carries a Location header
  bool csv = false;       // whether ?format=csv gives the same as text/csv
};

// One route, everything the daemon and its API document know of it: `path` is an OpenAPI template
// ("/v1/jobs/{id}"); `operation_id` is stable (clients generate method names from it); `request` names
// the component schema of the JSON body ("" for none); `query` declares every query parameter the route
// takes (one line each: Dispatch refuses any other with 422 naming it, and the API document lists them);
// `problems` lists the error statuses the handler answers with (401 when a token is set, 403 for state
// changes, 422 for an undeclared query parameter and 500 are added to every route);
// `auth` is false for the routes anyone may read (/healthz, the documentation); `heavy` marks a route
// whose work or reply is large (a simulation, a checkpoint decoded, many rows): at most
// --max-heavy-requests of them run at once, the rest get 503 with Retry-After.
struct Route {
  const char* method;
  const char* path;
  HandlerFn handler;
  const char* operation_id;
  const char* tag;
  const char* summary;
  const char* description;
  std::vector<Param> query;
  const char* request;
  bool body_required;
  std::vector<Outcome> responses;
  std::vector<int> problems;
  bool auth;
  bool heavy = false;
};

// Every route of the daemon.
std::vector<Route> RouteTable();

// The route of a request. `route` is the one whose method (GET routes also answer HEAD) and template
// match, with `params` the template's {…} values in order; when only templates match, `allowed` lists
// their methods (for 405 and its Allow header).
struct RouteMatch {
  const Route* route = nullptr;
  std::vector<std::string> params;
  std::vector<std::string> allowed;
};

// Matches `path` (as received, without the query) against `routes` segment by segment: each segment is
// percent-decoded on its own (so "%2F" never splits one), a literal segment must equal its decoded
// counterpart and a {name} takes exactly one non-empty segment. A malformed escape matches nothing.
RouteMatch MatchRoute(std::span<const Route> routes, std::string_view method, std::string_view path);

// Whether a request for `path` needs the bearer token (when one is set): false only for the paths of
// routes declared with auth = false; an unknown path needs it (so that a 401 hides which paths exist).
bool RequiresToken(std::span<const Route> routes, std::string_view path);

// Runs a route's handler and turns its outcome into a reply: a query parameter the route does not declare
// is a 422 naming it (the handler does not run); an ApiError becomes problem+json; any exception becomes
// a 500 that says nothing about its cause (logged instead).
Reply Dispatch(const Route& route, Service& service, const HttpRequest& request);

// The one place that turns an ApiError into a reply (application/problem+json).
Reply ProblemReply(const ApiError& error, const std::string& instance);

// The one exception handler: logs, and answers 500 without internals.
Reply ExceptionReply(std::exception_ptr exception, const std::string& instance);

}  // namespace server
