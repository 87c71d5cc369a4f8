// The route table of DESIGN.md §11: every route, one line each, in server/routes.cc. The HTTP layer
// (daemon.cc) installs it, the OpenAPI document is generated from it, and metrics are labelled by it.
#pragma once

#include <exception>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/http.h"
#include "server/problem.h"

namespace server {

class Service;

using HandlerFn = Expected<Reply> (*)(Service& service, const HttpRequest& request);

// One route: `path` is an OpenAPI template ("/v1/jobs/{id}"); `query` lists the query parameters the
// handler reads ("status,limit,page_token"); `body` says whether it takes a JSON body; `auth` is false only
// for /healthz.
struct Route {
  const char* method;
  const char* path;
  HandlerFn handler;
  const char* name;     // the handler's name, e.g. "HandleCreateJob" (OpenAPI operationId)
  const char* summary;  // one line for the OpenAPI document
  const char* query;
  bool body;
  bool auth;
};

// Every route of the daemon.
std::vector<Route> RouteTable();

// The regular expression httplib matches for a template: each {name} becomes ([^/]+).
std::string RoutePattern(const std::string& path_template);

// The OpenAPI 3.0 document describing `routes`.
nlohmann::json OpenApiDocument(const std::vector<Route>& routes);

// Runs a route's handler and turns its outcome into a reply: an ApiError becomes problem+json; any
// exception becomes a 500 that says nothing about its cause (logged instead).
Reply Dispatch(const Route& route, Service& service, const HttpRequest& request);

// The one place that turns an ApiError into a reply (application/problem+json).
Reply ProblemReply(const ApiError& error, const std::string& instance);

// The one exception handler: logs, and answers 500 without internals.
Reply ExceptionReply(std::exception_ptr exception, const std::string& instance);

}  // namespace server
