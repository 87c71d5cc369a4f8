// Every route of tensegrityd (DESIGN.md §11), one line each, and the thin handlers behind them: parse,
// call one Service function, serialise. Error bodies are built only by ProblemReply.
#include "server/routes.h"

#include <spdlog/spdlog.h>

#include <regex>

#include "base/history.h"
#include "server/service.h"

namespace server {

namespace {

// The reply of a Service result: the JSON body with `status`, or the problem.
Expected<Reply> Json(const Expected<nlohmann::json>& result, int status = 200) {
  if (!result) return result.error();
  return JsonReply(*result, status);
}

// 201/202 with a Location header pointing at the created resource.
Expected<Reply> Created(const Expected<nlohmann::json>& result, const std::string& collection, int status) {
  if (!result) return result.error();
  Reply reply = JsonReply(*result, status);
  reply.headers.emplace_back("Location", collection + result->at("id").get<std::string>());
  return reply;
}

// The common list query parameters; each bad one is named.
Expected<ListQuery> ParseListQuery(const HttpRequest& request) {
  ListQuery query;
  std::vector<FieldError> errors;
  if (auto limit = request.Query("limit")) {
    auto parsed = ParseIntParam(*limit, "limit", 1, 1000);
    if (parsed) {
      query.limit = *parsed;
    } else {
      errors.insert(errors.end(), parsed.error().errors.begin(), parsed.error().errors.end());
    }
  }
  query.status = request.Query("status");
  query.job_id = request.Query("job_id");
  query.page_token = request.Query("page_token");
  if (auto sort = request.Query("sort")) {
    if (*sort != "-fitness" && *sort != "-created_at") {
      errors.push_back({"sort", "must be -fitness (best first) or -created_at (newest first)"});
    }
    query.sort = *sort;
  }
  if (!errors.empty()) return Unprocessable(std::move(errors));
  return query;
}

// A JSON-valued query parameter (condition=..., episode=...): JSON if it parses, else the raw string
// (so that shorthands such as condition=noise:0.1 work unquoted).
nlohmann::json JsonOrString(const std::string& text) {
  nlohmann::json value = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) return text;
  return value;
}

// ---- Handlers -------------------------------------------------------------------------------------

Expected<Reply> HandleCreateJob(Service& service, const HttpRequest& request) {
  auto body = ParseJsonBody(request);
  if (!body) return body.error();
  return Created(service.CreateJob(*body), "/v1/jobs/", 201);
}

Expected<Reply> HandleListJobs(Service& service, const HttpRequest& request) {
  auto query = ParseListQuery(request);
  if (!query) return query.error();
  return Json(service.ListJobs(*query));
}

Expected<Reply> HandleGetJob(Service& service, const HttpRequest& request) {
  return Json(service.GetJob(request.path_params.at(0)));
}

Expected<Reply> HandleDeleteJob(Service& service, const HttpRequest& request) {
  return Json(service.DeleteJob(request.path_params.at(0)));
}

Expected<Reply> HandleGetHistory(Service& service, const HttpRequest& request) {
  int64_t after = -1;
  if (auto text = request.Query("after")) {
    auto parsed = ParseIntParam(*text, "after", -1, int64_t{1} << 40);
    if (!parsed) return parsed.error();
    after = *parsed;
  }
  const std::string format = request.Query("format").value_or("json");
  if (format != "json" && format != "csv") return InvalidField("format", "must be json or csv");
  auto history = service.History(request.path_params.at(0), after);
  if (!history) return history.error();
  // The one JSON and the one CSV writer of the history row (base/history.h); the path's id is canonical
  // once the service accepted it.
  if (format == "json")
    return JsonReply(nlohmann::json{{"job_id", request.path_params.at(0)}, {"history", *history}});
  Reply reply;
  reply.content_type = "text/csv";
  reply.body = base::HistoryCsv(*history);
  return reply;
}

Expected<Reply> HandleGetPopulation(Service& service, const HttpRequest& request) {
  return Json(service.Population(request.path_params.at(0)));
}

Expected<Reply> HandleGetBest(Service& service, const HttpRequest& request) {
  return Json(service.Best(request.path_params.at(0)));
}

Expected<Reply> HandlePauseJob(Service& service, const HttpRequest& request) {
  return Json(service.Pause(request.path_params.at(0)));
}

Expected<Reply> HandleResumeJob(Service& service, const HttpRequest& request) {
  return Json(service.Resume(request.path_params.at(0)));
}

Expected<Reply> HandleCancelJob(Service& service, const HttpRequest& request) {
  return Json(service.Cancel(request.path_params.at(0)));
}

Expected<Reply> HandleExtendJob(Service& service, const HttpRequest& request) {
  auto body = ParseJsonBody(request);
  if (!body) return body.error();
  return Json(service.Extend(request.path_params.at(0), *body));
}

Expected<Reply> HandleListPolicies(Service& service, const HttpRequest& request) {
  auto query = ParseListQuery(request);
  if (!query) return query.error();
  return Json(service.ListPolicies(*query));
}

Expected<Reply> HandleGetPolicy(Service& service, const HttpRequest& request) {
  return Json(service.GetPolicy(request.path_params.at(0)));
}

Expected<Reply> HandleImportPolicy(Service& service, const HttpRequest& request) {
  auto body = ParseJsonBody(request);
  if (!body) return body.error();
  return Created(service.ImportPolicy(*body), "/v1/policies/", 201);
}

Expected<Reply> HandleEvaluatePolicy(Service& service, const HttpRequest& request) {
  nlohmann::json body = nlohmann::json::object();
  if (!request.body.empty()) {
    auto parsed = ParseJsonBody(request);
    if (!parsed) return parsed.error();
    body = *parsed;
  }
  return Created(service.EvaluatePolicy(request.path_params.at(0), body), "/v1/jobs/", 202);
}

Expected<Reply> HandleGetTrajectory(Service& service, const HttpRequest& request) {
  TrajectoryQuery query;
  std::vector<FieldError> errors;
  if (auto fps = request.Query("fps")) {
    auto parsed = ParseDoubleParam(*fps, "fps", 1.0, 1000.0);
    if (parsed) {
      query.fps = *parsed;
    } else {
      errors.insert(errors.end(), parsed.error().errors.begin(), parsed.error().errors.end());
    }
  }
  if (auto seed = request.Query("seed")) {
    auto parsed = ParseIntParam(*seed, "seed", 0, INT64_MAX);
    if (parsed) {
      query.seed = static_cast<uint64_t>(*parsed);
    } else {
      errors.insert(errors.end(), parsed.error().errors.begin(), parsed.error().errors.end());
    }
  }
  if (!errors.empty()) return Unprocessable(std::move(errors));
  if (auto condition = request.Query("condition")) query.condition = JsonOrString(*condition);
  if (auto episode = request.Query("episode")) query.episode = JsonOrString(*episode);
  return Json(service.Trajectory(request.path_params.at(0), query));
}

Expected<Reply> HandleCreateExperiment(Service&, const HttpRequest&) {
  return NotImplemented("Experiments are not implemented yet.");
}

Expected<Reply> HandleGetExperiment(Service&, const HttpRequest&) {
  return NotImplemented("Experiments are not implemented yet.");
}

Expected<Reply> HandleBackup(Service& service, const HttpRequest& request) {
  auto body = ParseJsonBody(request);
  if (!body) return body.error();
  return Json(service.Backup(*body));
}

Expected<Reply> HandleHealth(Service& service, const HttpRequest&) { return Json(service.Health()); }

Expected<Reply> HandleMetrics(Service& service, const HttpRequest&) {
  Reply reply;
  reply.content_type = "text/plain; version=0.0.4";
  reply.body = service.MetricsText();
  return reply;
}

Expected<Reply> HandleOpenApi(Service&, const HttpRequest&) {
  return JsonReply(OpenApiDocument(RouteTable()));
}

Expected<Reply> HandleDashboard(Service&, const HttpRequest&) {
  Reply reply;
  reply.content_type = "text/html; charset=utf-8";
  reply.body =
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>tensegrityd</title></head><body>"
      "<h1>tensegrityd</h1><p>The API is described by <a href=\"/v1/openapi.json\">/v1/openapi.json</a>; "
      "jobs are listed at <a href=\"/v1/jobs\">/v1/jobs</a>.</p></body></html>";
  return reply;
}

}  // namespace

// clang-format off
#define ROUTE(method, path, handler, summary, query, body, auth) \
  Route{method, path, &handler, #handler, summary, query, body, auth}

std::vector<Route> RouteTable() {
  return {
    ROUTE("POST",   "/v1/jobs",                        HandleCreateJob,        "Submit a job spec", "", true, true),
    ROUTE("GET",    "/v1/jobs",                        HandleListJobs,         "List jobs", "status,limit,page_token", false, true),
    ROUTE("GET",    "/v1/jobs/{id}",                   HandleGetJob,           "A job: spec, state, progress", "", false, true),
    ROUTE("DELETE", "/v1/jobs/{id}",                   HandleDeleteJob,        "Delete a job that is not running", "", false, true),
    ROUTE("GET",    "/v1/jobs/{id}/history",           HandleGetHistory,       "Per-generation statistics", "after,format", false, true),
    ROUTE("GET",    "/v1/jobs/{id}/population",        HandleGetPopulation,    "Current population(s)", "", false, true),
    ROUTE("GET",    "/v1/jobs/{id}/best",              HandleGetBest,          "Best policy so far", "", false, true),
    ROUTE("POST",   "/v1/jobs/{id}/pause",             HandlePauseJob,         "Pause a queued or running job", "", false, true),
    ROUTE("POST",   "/v1/jobs/{id}/resume",            HandleResumeJob,        "Resume a paused job", "", false, true),
    ROUTE("POST",   "/v1/jobs/{id}/cancel",            HandleCancelJob,        "Cancel a job", "", false, true),
    ROUTE("POST",   "/v1/jobs/{id}/extend",            HandleExtendJob,        "Raise a job's generation budget", "", true, true),
    ROUTE("GET",    "/v1/policies",                    HandleListPolicies,     "List policies", "job_id,sort,limit,page_token", false, true),
    ROUTE("POST",   "/v1/policies",                    HandleImportPolicy,     "Import a policy", "", true, true),
    ROUTE("GET",    "/v1/policies/{id}",               HandleGetPolicy,        "A policy", "", false, true),
    ROUTE("POST",   "/v1/policies/{id}/evaluate",      HandleEvaluatePolicy,   "Evaluate a policy (an evaluation job)", "", true, true),
    ROUTE("GET",    "/v1/policies/{id}/trajectory",    HandleGetTrajectory,    "Frames of a policy's episode", "fps,condition,episode,seed", false, true),
    ROUTE("POST",   "/v1/experiments",                 HandleCreateExperiment, "Submit an experiment", "", true, true),
    ROUTE("GET",    "/v1/experiments/{id}",            HandleGetExperiment,    "An experiment and its summary", "", false, true),
    ROUTE("POST",   "/v1/backup",                      HandleBackup,           "Write a consistent copy of the database to a new file", "", true, true),
    ROUTE("GET",    "/healthz",                        HandleHealth,           "Liveness", "", false, false),
    ROUTE("GET",    "/metrics",                        HandleMetrics,          "Prometheus metrics", "", false, true),
    ROUTE("GET",    "/v1/openapi.json",                HandleOpenApi,          "This document", "", false, true),
    ROUTE("GET",    "/",                               HandleDashboard,        "Dashboard", "", false, true),
  };
}
#undef ROUTE
// clang-format on

std::string RoutePattern(const std::string& path_template) {
  const std::regex kParam(R"(\{[a-z_]+\})");
  return std::regex_replace(path_template, kParam, "([^/]+)");
}

nlohmann::json OpenApiDocument(const std::vector<Route>& routes) {
  const std::regex kParam(R"(\{([a-z_]+)\})");
  const nlohmann::json problem = {{"description", "Problem (RFC 9457)"},
                                  {"content", {{kProblemContentType, {{"schema", {{"type", "object"}}}}}}}};
  nlohmann::json paths = nlohmann::json::object();
  for (const Route& route : routes) {
    std::string method = route.method;
    for (char& c : method) c = static_cast<char>(c - 'A' + 'a');
    nlohmann::json parameters = nlohmann::json::array();
    const std::string path = route.path;
    for (std::sregex_iterator it(path.begin(), path.end(), kParam), end; it != end; ++it) {
      parameters.push_back(
          {{"name", (*it)[1].str()}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}});
    }
    std::stringstream query(route.query);
    for (std::string name; std::getline(query, name, ',');) {
      if (!name.empty()) {
        parameters.push_back(
            {{"name", name}, {"in", "query"}, {"required", false}, {"schema", {{"type", "string"}}}});
      }
    }
    nlohmann::json operation = {{"operationId", route.name},
                                {"summary", route.summary},
                                {"parameters", parameters},
                                {"responses",
                                 {{"200", {{"description", "OK"}}},
                                  {"400", problem},
                                  {"401", problem},
                                  {"403", problem},
                                  {"404", problem},
                                  {"409", problem},
                                  {"413", problem},
                                  {"422", problem}}}};
    if (route.body) {
      operation["requestBody"] = {{"required", true},
                                  {"content", {{kJsonContentType, {{"schema", {{"type", "object"}}}}}}}};
    }
    if (!route.auth) operation["security"] = nlohmann::json::array();
    paths[route.path][method] = operation;
  }
  return {{"openapi", "3.0.3"},
          {"info", {{"title", "tensegrityd"}, {"version", "0.1.0"}}},
          {"components", {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}},
          {"security", {{{"bearer", nlohmann::json::array()}}}},
          {"paths", paths}};
}

Reply ProblemReply(const ApiError& error, const std::string& instance) {
  Reply reply;
  reply.status = error.status;
  reply.content_type = kProblemContentType;
  reply.body = DumpJson(ProblemJson(error, instance));
  if (error.status == 401) reply.headers.emplace_back("WWW-Authenticate", "Bearer");
  return reply;
}

Reply ExceptionReply(std::exception_ptr exception, const std::string& instance) {
  try {
    std::rethrow_exception(exception);
  } catch (const std::exception& e) {
    spdlog::error("unhandled exception on {}: {}", instance, e.what());
  } catch (...) {
    spdlog::error("unhandled non-standard exception on {}", instance);
  }
  return ProblemReply(Internal(), instance);
}

Reply Dispatch(const Route& route, Service& service, const HttpRequest& request) {
  try {
    Expected<Reply> reply = route.handler(service, request);
    if (!reply) return ProblemReply(reply.error(), request.path);
    return std::move(reply).value();
  } catch (...) {
    return ExceptionReply(std::current_exception(), request.path);
  }
}

}  // namespace server
