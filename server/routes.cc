// Every route of tensegrityd (DESIGN.md §11), one line each, and the thin handlers behind them: parse,
// call one Service function, serialise. Error bodies are built only by ProblemReply.
#include "server/routes.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

#include "base/history.h"
#include "base/seeds.h"
#include "jobs/experiment.h"
#include "server/http_server.h"
#include "server/openapi.h"
#include "server/seeds.h"
#include "server/service.h"
#include "server/web_assets.h"
#include "server/work_stream.h"
#include "store/records.h"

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

// The numeric query parameters, each declared once for its route's document and its handler.
constexpr NumberQuery<int64_t> kLimitQuery{"limit", 1, 1000, 50, "page size"};
constexpr NumberQuery<int64_t> kAfterQuery{
    "after", -1, int64_t{1} << 40, -1,
    "only generations after this one (the next_after of the previous page)"};
constexpr NumberQuery<int64_t> kHistoryLimitQuery{"limit", 1, 100000, 10000, "rows per page"};
constexpr NumberQuery<int64_t> kMemberAfterQuery{
    "after", 0, int64_t{1} << 40, 0, "members before the page (the next_after of the previous page)"};
constexpr NumberQuery<int64_t> kMemberLimitQuery{"limit", 1, 10000, 1000, "members per page"};
// History rows read from the store at a time while a page streams.
constexpr int64_t kHistoryChunkRows = 1000;
constexpr NumberQuery<int64_t> kAfterEventQuery{
    "after", 0, INT64_MAX, 0, "only events after this event id (the next_after of the previous page)"};
constexpr NumberQuery<double> kFpsQuery{"fps", 1.0, 1000.0, 30.0, "frames per second of simulated time"};
constexpr NumberQuery<uint64_t> kSeedQuery{"seed", 0, UINT64_MAX, std::nullopt,
                                           "the episode's seed; default: the policy's evaluation seed"};

// A true/false query parameter, declared once for its route's document and its handler: absent is false,
// anything but true or false a 422 naming it.
struct FlagQuery {
  const char* name;
  const char* description;

  Param ToParam() const {
    return {name, {{"type", "string"}, {"enum", {"true", "false"}}, {"default", "false"}}, description};
  }
  Expected<bool> Read(const HttpRequest& request) const {
    const std::string text = request.Query(name).value_or("false");
    if (text != "true" && text != "false") return InvalidField(name, "must be true or false");
    return text == "true";
  }
};
// POST /v1/jobs?dry_run=true: validate and estimate, store nothing (docs/jobs.md, "Cost before running").
constexpr FlagQuery kDryRunQuery{
    "dry_run",
    "true: validate the spec exactly as a submission and reply 200 with its cost estimate, creating nothing"};

// The common list query parameters; each bad one is named.
Expected<ListQuery> ParseListQuery(const HttpRequest& request) {
  ListQuery query;
  std::vector<FieldError> errors;
  query.limit = *kLimitQuery.Read(request, errors);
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

// The label filters of GET /v1/jobs and GET /v1/experiments (NameFilterParam, TagFilterParam,
// AttrFilterParam): name=, tag= (repeated or a comma list: all must match) and attr=KEY:VALUE (repeated:
// all must match); each bad one is named.
Expected<ListQuery> ParseLabelFilters(const HttpRequest& request, ListQuery query) {
  std::vector<FieldError> errors;
  query.name = request.Query("name");
  auto [tag_begin, tag_end] = request.query.equal_range("tag");
  for (auto it = tag_begin; it != tag_end; ++it) {
    std::string_view list = it->second;
    for (;;) {
      const size_t comma = list.find(',');
      const std::string tag(list.substr(0, comma));
      if (!jobs::IsTag(tag)) {
        std::string message = "is not a tag (1 to 64 characters of A-Z a-z 0-9 _ . : / + -): ";
        message.append(tag, 0, 80);
        errors.push_back({"tag", std::move(message)});
      } else if (std::ranges::find(query.tags, tag) == query.tags.end()) {
        query.tags.push_back(tag);
      }
      if (comma == std::string_view::npos) break;
      list.remove_prefix(comma + 1);
    }
  }
  auto [attr_begin, attr_end] = request.query.equal_range("attr");
  for (auto it = attr_begin; it != attr_end; ++it) {
    const size_t colon = it->second.find(':');
    const std::string key = it->second.substr(0, colon);
    if (colon == std::string::npos || !jobs::IsUserAttrKey(key)) {
      std::string message = "must be KEY:VALUE with a key of 1 to 64 characters of A-Z a-z 0-9 _ . -, got ";
      message.append(it->second, 0, 80);
      errors.push_back({"attr", std::move(message)});
      continue;
    }
    query.attrs.emplace_back(key, it->second.substr(colon + 1));
  }
  if (query.tags.size() + query.attrs.size() > jobs::kMaxTags + jobs::kMaxUserAttrs) {
    errors.push_back({"tag", "at most " + std::to_string(jobs::kMaxTags + jobs::kMaxUserAttrs) +
                                 " tags and attributes together"});
  }
  if (!errors.empty()) return Unprocessable(std::move(errors));
  return query;
}

// A JSON-valued query parameter (condition=..., episode=...): JSON if it parses, else the raw string
// (so that shorthands such as condition=noise:0.1 work unquoted); JSON nested past base::kMaxJsonDepth is
// a 400 naming the parameter and the bound.
Expected<nlohmann::json> JsonOrString(const std::string& name, const std::string& text) {
  auto value = base::ParseJson(text);
  if (value) return std::move(value).value();
  if (value.error().kind == base::JsonError::Kind::kTooDeep) {
    return BadRequest("The query parameter " + name + " " + value.error().message + ".");
  }
  return nlohmann::json(text);
}

// ---- Handlers -------------------------------------------------------------------------------------

Expected<Reply> HandleCreateJob(Service& service, const HttpRequest& request) {
  BASE_TRY(dry_run, kDryRunQuery.Read(request));
  BASE_TRY(body, ParseJsonBody(request));
  if (*dry_run) return Json(service.EstimateJob(*body));
  return Created(service.CreateJob(*body), "/v1/jobs/", 201);
}

Expected<Reply> HandleListJobs(Service& service, const HttpRequest& request) {
  BASE_TRY(common, ParseListQuery(request));
  BASE_TRY(query, ParseLabelFilters(request, *common));
  return Json(service.ListJobs(*query));
}

// The ?format= of a route that also answers CSV: true for csv, false for json, else a 422.
Expected<bool> WantsCsv(const HttpRequest& request) {
  const std::string format = request.Query("format").value_or("json");
  if (format != "json" && format != "csv") return InvalidField("format", "must be json or csv");
  return format == "csv";
}

Expected<Reply> CsvReply(const Expected<std::string>& result) {
  if (!result) return result.error();
  Reply reply;
  reply.content_type = "text/csv";
  reply.body = *result;
  return reply;
}

Expected<Reply> HandleGetJob(Service& service, const HttpRequest& request) {
  BASE_TRY(csv, WantsCsv(request));
  if (*csv) return CsvReply(service.EvaluationResultsCsv(request.path_params.at(0)));
  return Json(service.GetJob(request.path_params.at(0)));
}

Expected<Reply> HandleDeleteJob(Service& service, const HttpRequest& request) {
  return Json(service.DeleteJob(request.path_params.at(0)));
}

// A page of the history (at most ?limit= rows after ?after=), streamed as the store gives it
// kHistoryChunkRows at a time, so that memory does not grow with the page: JSON
// {"job_id", "history": [...], "next_after"} (next_after: the last row's generation when the page is
// full, else null), or CSV with a header row.
Expected<Reply> HandleGetHistory(Service& service, const HttpRequest& request) {
  std::vector<FieldError> errors;
  const int64_t after = *kAfterQuery.Read(request, errors);
  const int64_t limit = *kHistoryLimitQuery.Read(request, errors);
  if (!errors.empty()) return Unprocessable(std::move(errors));
  BASE_TRY(csv, WantsCsv(request));
  const std::string& id = request.path_params.at(0);
  // The first chunk before the reply starts, so that an unknown job is a 404.
  BASE_TRY(first, service.StartHistory(id, after, std::min(limit, kHistoryChunkRows)));

  struct State {
    std::string id;
    bool csv = false;
    int64_t remaining = 0;  // rows still to send
    int64_t cursor = 0;     // the last generation sent
    int64_t sent = 0;
    bool started = false;
    double froude_per_m2 = 0;
    std::vector<base::GenerationStats> chunk;
  };
  auto state = std::make_shared<State>();
  state->id = id;
  state->csv = *csv;
  state->remaining = limit;
  state->cursor = std::max<int64_t>(after, 0);
  state->chunk = std::move(first->rows);
  state->froude_per_m2 = first->froude_per_m2;
  Reply reply;
  reply.content_type = state->csv ? "text/csv" : kJsonContentType;
  reply.stream_probe = state->csv ? "" : "\n";
  reply.stream = [&service, state](const StreamWrite& write) {
    std::string out;
    if (!state->started) {
      state->started = true;
      // The path's id is canonical once the service accepted it.
      out = state->csv ? base::HistoryCsvHeader() : "{\"job_id\":" + DumpJson(state->id) + ",\"history\":[";
    } else {
      auto next = service.History(state->id, state->cursor, std::min(state->remaining, kHistoryChunkRows));
      if (!next) return StreamStep::kAbort;  // the job was deleted meanwhile, or the store failed
      state->chunk = std::move(next).value();
    }
    const bool last = std::cmp_less(state->chunk.size(), std::min(state->remaining, kHistoryChunkRows)) ||
                      std::cmp_equal(state->chunk.size(), state->remaining);
    if (state->csv) {
      base::AppendHistoryCsvRows(state->chunk, state->froude_per_m2, out);
    } else {
      for (const base::GenerationStats& row : state->chunk) {
        if (state->sent + (&row - state->chunk.data()) > 0) out += ',';
        out += DumpJson(base::HistoryRowJson(row, state->froude_per_m2));
      }
    }
    state->sent += static_cast<int64_t>(state->chunk.size());
    state->remaining -= static_cast<int64_t>(state->chunk.size());
    if (!state->chunk.empty()) state->cursor = state->chunk.back().generation;
    if (last && !state->csv) {
      const bool full = state->remaining == 0;
      out += "],\"next_after\":" + (full ? std::to_string(state->cursor) : std::string("null")) + "}";
    }
    if (!write(out)) return StreamStep::kAbort;
    return last ? StreamStep::kEnd : StreamStep::kMore;
  };
  return reply;
}

Expected<Reply> HandleGetJobEvents(Service& service, const HttpRequest& request) {
  std::vector<FieldError> errors;
  const int64_t after = *kAfterEventQuery.Read(request, errors);
  const int64_t limit = *kLimitQuery.Read(request, errors);
  if (!errors.empty()) return Unprocessable(std::move(errors));
  return Json(service.Events(request.path_params.at(0), after, limit));
}

Expected<Reply> HandleGetPopulation(Service& service, const HttpRequest& request) {
  std::vector<FieldError> errors;
  const int64_t after = *kMemberAfterQuery.Read(request, errors);
  const int64_t limit = *kMemberLimitQuery.Read(request, errors);
  if (!errors.empty()) return Unprocessable(std::move(errors));
  return Json(service.Population(request.path_params.at(0), after, limit));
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
  BASE_TRY(body, ParseJsonBody(request));
  return Json(service.Extend(request.path_params.at(0), *body));
}

Expected<Reply> HandleListPolicies(Service& service, const HttpRequest& request) {
  BASE_TRY(query, ParseListQuery(request));
  return Json(service.ListPolicies(*query));
}

Expected<Reply> HandleGetPolicy(Service& service, const HttpRequest& request) {
  return Json(service.GetPolicy(request.path_params.at(0)));
}

Expected<Reply> HandleImportPolicy(Service& service, const HttpRequest& request) {
  BASE_TRY(body, ParseJsonBody(request));
  return Created(service.ImportPolicy(*body), "/v1/policies/", 201);
}

// A body that may be empty (an empty object then), else JSON.
Expected<nlohmann::json> OptionalJsonBody(const HttpRequest& request) {
  if (request.body.empty()) return nlohmann::json::object();
  return ParseJsonBody(request);
}

Expected<Reply> HandleEvaluatePolicy(Service& service, const HttpRequest& request) {
  BASE_TRY(body, OptionalJsonBody(request));
  return Created(service.EvaluatePolicy(request.path_params.at(0), *body), "/v1/jobs/", 202);
}

// Waits of 0.5 s between two newlines of a held-out test's reply while its episodes run (5 s).
constexpr int kTestKeepAliveWaits = 10;

// The stored test at once; else the test computed on the episode pool while the reply waits (chunked:
// a JSON whitespace every kTestKeepAliveWaits waits, so that a client's read timeout and a proxy see the
// reply alive), stopped when the client goes; a test that cannot end (the daemon is stopping) aborts the
// reply.
Expected<Reply> HandleTestPolicy(Service& service, const HttpRequest& request) {
  BASE_TRY(body, OptionalJsonBody(request));
  BASE_TRY(plan, service.PlanTest(request.path_params.at(0), *body));
  if (plan->stored) return JsonReply(*plan->stored);
  BASE_TRY(seeds_as_strings, SeedsAsStrings(request));
  auto work = std::make_shared<WorkStream>([&service, plan = std::move(plan).value()](std::stop_token stop) {
    return service.RunTest(plan, stop);
  });
  Reply reply;
  reply.stream_probe = "\n";
  reply.stream = [work, waits = 0, strings = *seeds_as_strings](const StreamWrite& write) mutable {
    auto result = work->Wait(std::chrono::milliseconds(500));
    if (!result)
      return ++waits % kTestKeepAliveWaits != 0 || write("\n") ? StreamStep::kMore : StreamStep::kAbort;
    if (!*result) return StreamStep::kAbort;
    if (strings) base::WriteSeedsAsStrings(**result);
    return write(DumpJson(**result)) ? StreamStep::kEnd : StreamStep::kAbort;
  };
  return reply;
}

// The frames as they are simulated (chunked): the JSON object's fps, layout and obstacles first, then
// each frame, or the CSV's header and then one row per frame. The simulation runs on the evaluation
// pool and ends when the client goes; an episode that the daemon's stop cuts short aborts the reply.
Expected<Reply> HandleGetTrajectory(Service& service, const HttpRequest& request) {
  TrajectoryQuery query;
  std::vector<FieldError> errors;
  query.fps = *kFpsQuery.Read(request, errors);
  query.seed = kSeedQuery.Read(request, errors);
  auto csv = WantsCsv(request);
  if (!csv) errors.insert(errors.end(), csv.error().errors.begin(), csv.error().errors.end());
  if (!errors.empty()) return Unprocessable(std::move(errors));
  for (const char* name : {"condition", "episode"}) {
    const std::optional<std::string> text = request.Query(name);
    if (!text) continue;
    BASE_TRY(value, JsonOrString(name, *text));
    (std::string_view(name) == "condition" ? query.condition : query.episode) = std::move(value).value();
  }
  BASE_TRY(plan, service.PlanTrajectory(request.path_params.at(0), query));

  struct State {
    bool csv = false;
    std::string prefix;  // what goes before the first frame
    bool started = false;
    bool first = true;
    std::unique_ptr<FrameStream> frames;
  };
  auto state = std::make_shared<State>();
  state->csv = *csv;
  if (state->csv) {
    state->prefix = sim::TrajectoryCsvHeader();
  } else {
    // {"fps", "layout", "obstacles"} of §12 (their order is JSON's), then "frames": [...].
    nlohmann::json head = sim::ToJson(
        sim::TrajectoryHeader(plan->robot, plan->condition, plan->episode, plan->seed, plan->fps));
    head.erase("frames");
    state->prefix = DumpJson(head);
    state->prefix.pop_back();
    state->prefix += ",\"frames\":[";
  }
  state->frames = service.StartTrajectory(std::move(plan).value());

  Reply reply;
  reply.content_type = state->csv ? "text/csv" : kJsonContentType;
  reply.stream_probe = state->csv ? "" : "\n";  // JSON whitespace
  reply.stream = [state](const StreamWrite& write) {
    if (!state->started) {
      state->started = true;
      return write(state->prefix) ? StreamStep::kMore : StreamStep::kAbort;
    }
    const FrameStream::Batch batch = state->frames->Next(std::chrono::milliseconds(200));
    std::string out;
    for (const sim::Frame& frame : batch.frames) {
      if (state->csv) {
        sim::AppendTrajectoryCsvRow(frame, out);
      } else {
        if (!state->first) out += ',';
        state->first = false;
        out += DumpJson(sim::FrameJson(frame));
      }
    }
    if (!out.empty() && !write(out)) return StreamStep::kAbort;
    if (!batch.ended) return StreamStep::kMore;
    if (batch.stopped) return StreamStep::kAbort;
    if (!state->csv && !write("]}")) return StreamStep::kAbort;
    return StreamStep::kEnd;
  };
  return reply;
}

// ---- experiments (docs/experiments.md) ------------------------------------------------------------

Expected<Reply> HandleCreateExperiment(Service& service, const HttpRequest& request) {
  BASE_TRY(body, ParseJsonBody(request));
  return Created(service.CreateExperiment(*body), "/v1/experiments/", 201);
}

Expected<Reply> HandleListExperiments(Service& service, const HttpRequest& request) {
  BASE_TRY(common, ParseListQuery(request));
  BASE_TRY(query, ParseLabelFilters(request, *common));
  return Json(service.ListExperiments(*query));
}

// JSON with the summary, or ?format=csv: the table ?table=curves (default), runs, comparisons or
// test_comparisons.
Expected<Reply> HandleGetExperiment(Service& service, const HttpRequest& request) {
  BASE_TRY(csv, WantsCsv(request));
  const std::optional<std::string> table = request.Query("table");
  if (!*csv) {
    if (table) return InvalidField("table", "applies only with format=csv");
    return Json(service.GetExperiment(request.path_params.at(0)));
  }
  return CsvReply(service.ExperimentCsv(request.path_params.at(0), table.value_or("curves")));
}

Expected<Reply> HandleDeleteExperiment(Service& service, const HttpRequest& request) {
  return Json(service.DeleteExperiment(request.path_params.at(0)));
}

Expected<Reply> HandlePauseExperiment(Service& service, const HttpRequest& request) {
  return Json(service.ExperimentAction(request.path_params.at(0), "pause"));
}

Expected<Reply> HandleResumeExperiment(Service& service, const HttpRequest& request) {
  return Json(service.ExperimentAction(request.path_params.at(0), "resume"));
}

Expected<Reply> HandleCancelExperiment(Service& service, const HttpRequest& request) {
  return Json(service.ExperimentAction(request.path_params.at(0), "cancel"));
}

Expected<Reply> HandleBackup(Service& service, const HttpRequest& request) {
  BASE_TRY(body, ParseJsonBody(request));
  return Json(service.Backup(*body));
}

Expected<Reply> HandleHealth(Service& service, const HttpRequest&) { return Json(service.Health()); }

Expected<Reply> HandleMetrics(Service& service, const HttpRequest&) {
  Reply reply;
  reply.content_type = "text/plain; version=0.0.4";
  reply.body = service.MetricsText();
  return reply;
}

Expected<Reply> HandleOpenApi(Service& service, const HttpRequest&) {
  return JsonReply(OpenApiDocument(RouteTable(), service.ApiOptions()));
}

Reply Html(std::string body) {
  Reply reply;
  reply.content_type = "text/html; charset=utf-8";
  reply.body = std::move(body);
  return reply;
}

Expected<Reply> HandleDocs(Service& service, const HttpRequest&) {
  return Html(DocsHtml(OpenApiDocument(RouteTable(), service.ApiOptions())));
}

Expected<Reply> HandleProblemType(Service&, const HttpRequest& request) {
  std::string page = ProblemPageHtml(request.path_params.at(0));
  if (page.empty())
    return NotFound("No problem type '" + request.path_params.at(0).substr(0, 40) + "'; see /docs.");
  return Html(std::move(page));
}

// ---- the dashboard (docs/dashboard.md) --------------------------------------------------------------

// Whether an Accept-Encoding header accepts gzip (RFC 9110 §12.5.3): "gzip" or "*" listed without q=0.
bool AcceptsGzip(std::string_view accept) {
  while (!accept.empty()) {
    const size_t comma = accept.find(',');
    std::string_view item = accept.substr(0, comma);
    accept = comma == std::string_view::npos ? std::string_view() : accept.substr(comma + 1);
    const size_t semicolon = item.find(';');
    std::string_view coding = item.substr(0, semicolon);
    while (!coding.empty() && coding.front() == ' ') coding.remove_prefix(1);
    while (!coding.empty() && coding.back() == ' ') coding.remove_suffix(1);
    std::string name(coding);
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (name != "gzip" && name != "*") continue;
    std::string params(semicolon == std::string_view::npos ? "" : item.substr(semicolon + 1));
    params.erase(std::remove(params.begin(), params.end(), ' '), params.end());
    const bool refused = params == "q=0" || params == "q=0.0" || params == "q=0.00" || params == "q=0.000";
    if (!refused) return true;
  }
  return false;
}

// An embedded file with its ETag, gzip-compressed when the client accepts it (each encoding has its own
// ETag); 304 when the client has it already. The files change only with the daemon, so clients
// revalidate (no-cache) rather than keep stale copies after an upgrade.
Reply AssetReply(const WebAsset& asset, const HttpRequest& request) {
  const bool gzip = AcceptsGzip(request.Header("Accept-Encoding").value_or(""));
  std::string etag(asset.etag);
  if (gzip) etag.insert(etag.size() - 1, "-gzip");
  Reply reply;
  reply.content_type = std::string(asset.content_type);
  reply.headers = {{"ETag", etag}, {"Cache-Control", "no-cache"}, {"Vary", "Accept-Encoding"}};
  if (request.Header("If-None-Match") == etag) {
    reply.status = 304;
    return reply;
  }
  if (gzip) reply.headers.emplace_back("Content-Encoding", "gzip");
  reply.body = std::string(gzip ? asset.gzip : asset.data);
  return reply;
}

Expected<Reply> HandleDashboard(Service&, const HttpRequest& request) {
  const WebAsset* page = FindWebAsset("index.html");
  if (!page) return Internal();
  return AssetReply(*page, request);
}

Expected<Reply> HandleAsset(Service&, const HttpRequest& request) {
  // Only names of the embedded set: nothing is read from the file system.
  const std::string& name = request.path_params.at(0);
  const WebAsset* asset = name == "index.html" ? nullptr : FindWebAsset(name);
  if (!asset) return NotFound("No dashboard file '" + name.substr(0, 80) + "'.");
  return AssetReply(*asset, request);
}

// The event stream: a preamble, then each event as it comes, a comment line after kEventHeartbeatSeconds
// of silence, and a "resync" event when this reader fell behind and lost some (the page reloads then).
Expected<Reply> HandleEvents(Service& service, const HttpRequest& request) {
  BASE_TRY(seeds_as_strings, SeedsAsStrings(request));
  BASE_TRY(subscription, service.SubscribeEvents(request.remote_address));
  using Clock = std::chrono::steady_clock;
  struct State {
    bool started = false;
    Clock::time_point last_write;
    size_t dropped = 0;
  };
  Reply reply;
  reply.content_type = "text/event-stream";
  reply.headers = {{"Cache-Control", "no-cache"}, {"X-Accel-Buffering", "no"}};
  reply.stream_ends_on_fin = true;
  reply.stream = [events = *subscription, state = std::make_shared<State>(),
                  strings = *seeds_as_strings](const StreamWrite& write) {
    if (!state->started) {
      state->started = true;
      state->last_write = Clock::now();
      return write("retry: 3000\n: tensegrityd events\n\n") ? StreamStep::kMore : StreamStep::kAbort;
    }
    std::vector<Event> pending = events->Wait(std::chrono::milliseconds(500));
    if (events->closed()) return StreamStep::kEnd;
    if (const size_t dropped = events->dropped(); dropped != state->dropped) {
      pending.push_back({"resync", "{\"dropped\":" + std::to_string(dropped - state->dropped) + "}"});
      state->dropped = dropped;
    }
    if (pending.empty()) {
      if (Clock::now() - state->last_write < std::chrono::seconds(kEventHeartbeatSeconds))
        return StreamStep::kMore;
      if (!write(": heartbeat\n\n")) return StreamStep::kAbort;
    }
    for (const Event& event : pending) {
      if (!write(SseBlock(event.name, strings ? SeedsAsStringsText(event.data) : event.data)))
        return StreamStep::kAbort;
    }
    state->last_write = Clock::now();
    return StreamStep::kMore;
  };
  return reply;
}

// The query parameters shared by the list routes.
Param LimitParam() { return kLimitQuery.ToParam(); }
Param FormatParam() {
  return {"format", {{"type", "string"}, {"enum", {"json", "csv"}}, {"default", "json"}}, "json or csv"};
}
Param PageTokenParam() {
  return {"page_token", {{"type", "string"}}, "the next_page_token of the previous page"};
}
// The label filters of the job and experiment lists (ParseLabelFilters reads them).
Param NameFilterParam() { return {"name", {{"type", "string"}}, "only those with exactly this name"}; }
Param TagFilterParam() {
  return {"tag",
          {{"type", "string"}},
          "only those with every one of these tags (repeat tag= or give a comma list)"};
}
Param AttrFilterParam() {
  return {
      "attr",
      {{"type", "string"}, {"pattern", "^[A-Za-z0-9_.-]{1,64}:"}},
      "KEY:VALUE: only those whose user attribute KEY is VALUE (a string equal to it, a number equal to it, "
      "a bool by true or false); repeat for several, all must match"};
}

// The table as written below, before RouteTable adds ?seeds= to the routes whose reply can hold a seed.
std::vector<Route> DeclaredRoutes();

}  // namespace

std::vector<Route> RouteTable() {
  // Made once (the schema walks of SchemaHoldsSeeds are not redone for each /v1/openapi.json): ?seeds= on
  // the routes whose reply can hold a seed, a JSON reply whose schema has one and the event stream (its
  // data are Job resources).
  static const std::vector<Route> table = [] {
    std::vector<Route> routes = DeclaredRoutes();
    for (Route& route : routes) {
      const bool seeds = std::string_view(route.path) == kEventsPath
                             ? SchemaHoldsSeeds("Job")
                             : std::ranges::any_of(route.responses, [](const Outcome& outcome) {
                                 return std::string_view(outcome.media) == kJsonContentType &&
                                        outcome.schema[0] != '\0' && SchemaHoldsSeeds(outcome.schema);
                               });
      if (seeds) route.query.push_back(SeedsParam());
    }
    return routes;
  }();
  return table;
}

namespace {

// clang-format off
std::vector<Route> DeclaredRoutes() {
  using O = Outcome;
  const char* kJson = kJsonContentType;
  return {
    {"POST", "/v1/jobs", &HandleCreateJob, "createJob", "jobs", "Submit a job spec",
     "Validates the spec (every bad field is named in one 422), stores it with every default filled in and queues it. The job runs when a worker is free. Refused with 503 when --max-unfinished-jobs jobs (queued, running, paused or interrupted) exist, and with 507 while the database is past --max-store-mib. With ?dry_run=true the spec is validated the same way (the same 422s) and the reply is 200 with the spec, every default filled in, and what the job would cost (episodes, physics steps, core and wall seconds on this daemon); nothing is created.",
     {kDryRunQuery.ToParam()}, "JobSpec", true, {O{201, "The job, queued", "Job", kJson, true}, O{200, "?dry_run=true: the spec with its defaults and its cost estimate; nothing created", "JobEstimateReply"}}, {400, 413, 422, 503, 507}, true},
    {"GET", "/v1/jobs", &HandleListJobs, "listJobs", "jobs", "List jobs",
     "Newest first, one page at a time; name=, tag= and attr= narrow the list (every filter must match) without breaking the paging.",
     {{"status", {{"type", "string"}, {"enum", store::JobStateNames()}}, "only jobs in this state"},
      LimitParam(), PageTokenParam(), NameFilterParam(), TagFilterParam(), AttrFilterParam()},
     "", false, {O{200, "One page of jobs", "JobList"}}, {422, 503}, true},
    {"GET", "/v1/jobs/{id}", &HandleGetJob, "getJob", "jobs", "A job: spec, state, progress",
     "The job with its spec, state, progress (with an ETA while it runs) and, for an evaluation job, its results: one row per level and seed, and per level the summary over seeds (?format=csv: the rows as CSV).",
     {FormatParam()}, "", false, {O{200, "The job (JSON), or an evaluation job's rows (CSV with a header row)", "Job", kJson, false, true}}, {404, 422, 503}, true},
    {"DELETE", "/v1/jobs/{id}", &HandleDeleteJob, "deleteJob", "jobs", "Delete a job that is not running",
     "Deletes the job with its history, checkpoints and events; its policies stay.",
     {}, "", false, {O{200, "Deleted", "Deleted"}}, {404, 409, 503}, true},
    {"GET", "/v1/jobs/{id}/history", &HandleGetHistory, "getJobHistory", "jobs", "Per-generation statistics",
     "The learning curve: one row per committed generation, as JSON or CSV (the same shortest exact numbers), one page at a time: at most ?limit= rows (10,000 by default, 100,000 at most) after ?after=; the JSON's next_after is the last row's generation when the page is full (ask again with after=next_after), else null. Streamed as it is read.",
     {kAfterQuery.ToParam(), kHistoryLimitQuery.ToParam(), FormatParam()},
     "", false, {O{200, "The history (JSON, or CSV with a header row)", "History", kJson, false, true}}, {404, 422, 503}, true, /*heavy=*/true},
    {"GET", "/v1/jobs/{id}/events", &HandleGetJobEvents, "getJobEvents", "jobs", "A job's event log",
     "What happened to the job, oldest first: its creation, every state change with its reason, budget extensions. Page with ?after= the last event id of the previous page (`next_after`).",
     {kAfterEventQuery.ToParam(), LimitParam()},
     "", false, {O{200, "One page of the job's events", "EventList"}}, {404, 422, 503}, true},
    {"GET", "/v1/jobs/{id}/population", &HandleGetPopulation, "getJobPopulation", "jobs", "Current population(s)",
     "The members of the current generation with their fitness: one population for centralized evolution, one per agent for CCEA. One page at a time: the members are counted in order, first population first, and a page holds at most ?limit= of them (1,000 by default, 10,000 at most) after the first ?after= (every population is listed, with the part of its members on the page); next_after is the ?after= of the next page, null on the last.",
     {kMemberAfterQuery.ToParam(), kMemberLimitQuery.ToParam()}, "", false, {O{200, "The population(s)", "Population"}}, {404, 503}, true, /*heavy=*/true},
    {"GET", "/v1/jobs/{id}/best", &HandleGetBest, "getJobBest", "jobs", "Best policy so far",
     "The job's best policy, ranked by its re-evaluated mean where the algorithm re-evaluates.",
     {}, "", false, {O{200, "The best policy", "Policy"}}, {404, 503}, true},
    {"POST", "/v1/jobs/{id}/pause", &HandlePauseJob, "pauseJob", "jobs", "Pause a queued or running job",
     "A running job stops after its current generation is committed; resume continues it bit-identically.",
     {}, "", false, {O{200, "The job, paused", "Job"}}, {404, 409, 503}, true},
    {"POST", "/v1/jobs/{id}/resume", &HandleResumeJob, "resumeJob", "jobs", "Resume a paused job",
     "Queues a paused or interrupted job again; it continues from its last checkpoint.",
     {}, "", false, {O{200, "The job, queued", "Job"}}, {404, 409, 503}, true},
    {"POST", "/v1/jobs/{id}/cancel", &HandleCancelJob, "cancelJob", "jobs", "Cancel a job",
     "Ends the job for good; what it committed stays readable.",
     {}, "", false, {O{200, "The job, cancelled", "Job"}}, {404, 409, 503}, true},
    {"POST", "/v1/jobs/{id}/extend", &HandleExtendJob, "extendJob", "jobs", "Add generations or evaluations to a job's budget",
     "ADDS the given generations and/or evaluations to the job's budget (a key the budget lacks counts from the job's progress). A completed job is queued again and continues from its last checkpoint.",
     {}, "ExtendRequest", true, {O{200, "The job with its new budget", "Job"}}, {400, 404, 409, 413, 422, 503}, true},
    {"GET", "/v1/policies", &HandleListPolicies, "listPolicies", "policies", "List policies",
     "One page at a time, newest first or best first.",
     {{"job_id", {{"type", "string"}, {"pattern", "^[1-9][0-9]*$"}}, "only policies found by this job"},
      {"sort", {{"type", "string"}, {"enum", {"-created_at", "-fitness"}}, {"default", "-created_at"}}, "-created_at (newest first) or -fitness (best first)"},
      LimitParam(), PageTokenParam()},
     "", false, {O{200, "One page of policies", "PolicyList"}}, {422, 503}, true},
    {"POST", "/v1/policies", &HandleImportPolicy, "importPolicy", "policies", "Import a policy",
     "Stores a policy given by its 24 cables or its 96-gene genome, with the robot, condition and episode it is meant for.",
     {}, "PolicyImport", true, {O{201, "The stored policy", "Policy", kJson, true}}, {400, 413, 422, 503}, true},
    {"GET", "/v1/policies/{id}", &HandleGetPolicy, "getPolicy", "policies", "A policy",
     "The policy's cables, genome, provenance and fitness.",
     {}, "", false, {O{200, "The policy", "Policy"}}, {404, 503}, true},
    {"POST", "/v1/policies/{id}/evaluate", &HandleEvaluatePolicy, "evaluatePolicy", "policies", "Evaluate a policy (an evaluation job)",
     "Queues an evaluation job that runs the policy on the given seeds (or `count` seeds from `seed`) under a condition and episode (default: the policy's own), and with a `sweep` on each of its levels (noise, start jitter, obstacle densities, each broken cable). The body may be empty.",
     {}, "EvaluationRequest", false, {O{202, "The evaluation job, queued", "Job", kJson, true}}, {400, 404, 413, 422, 503, 507}, true},
    {"POST", "/v1/policies/{id}/test", &HandleTestPolicy, "testPolicy", "policies", "The held-out test of a policy",
     "The policy's distances on `seeds` fresh seeds that training never used (optim::TestSeed of its job's seed, 0 for an imported policy), under its condition with the start jitter set to `start_jitter_m` (defaults: its job's test block, else 10 seeds and 0.05 m): the stored test when it is that one, else computed on the episode pool (as an evaluation job's episodes) and stored when the policy has none yet (`stored`). A computed reply is streamed while the episodes run and stops when the client goes. The body may be empty.",
     {}, "PolicyTestRequest", false, {O{200, "The test, stored or computed", "PolicyTestReply"}}, {400, 404, 413, 422, 503, 507}, true, /*heavy=*/true},
    {"GET", "/v1/policies/{id}/trajectory", &HandleGetTrajectory, "getPolicyTrajectory", "policies", "Frames of a policy's episode",
     "Simulates one episode of the policy on the episode pool and returns its frames for replay.",
     {kFpsQuery.ToParam(),
      {"condition", {{"type", "string"}}, "a condition as JSON or a shorthand (nominal, noise:X, broken:I[,J...], obstacles); default: the policy's"},
      {"episode", {{"type", "string"}}, "an episode as JSON; default: the policy's"},
      kSeedQuery.ToParam(),
      FormatParam()},
     "", false, {O{200, "The frames (JSON, or CSV: one row per frame)", "Trajectory", kJson, false, true}}, {404, 422, 503}, true, /*heavy=*/true},
    {"POST", "/v1/experiments", &HandleCreateExperiment, "createExperiment", "experiments", "Submit an experiment",
     "Expands a base job spec over arms (\"vary\": the cartesian product of dotted fields' values, or named \"arms\") times runs (run r uses the arm's seed + r), validates every job spec (errors name the request field) and queues the jobs in one transaction. At most 1000 jobs; all of them count against --max-unfinished-jobs (503) and --max-store-mib (507) like single jobs.",
     {}, "ExperimentRequest", true, {O{201, "The experiment, its jobs queued", "Experiment", kJson, true}}, {400, 413, 422, 503, 507}, true},
    {"GET", "/v1/experiments", &HandleListExperiments, "listExperiments", "experiments", "List experiments",
     "Newest first, one page at a time; name=, tag= and attr= narrow the list (every filter must match) without breaking the paging.",
     {LimitParam(), PageTokenParam(), NameFilterParam(), TagFilterParam(), AttrFilterParam()},
     "", false, {O{200, "One page of experiments", "ExperimentList"}}, {422, 503}, true},
    {"GET", "/v1/experiments/{id}", &HandleGetExperiment, "getExperiment", "experiments", "An experiment and its summary",
     "Its jobs with their states, progress over all of them, and per arm the final fitness mean, sd, 95 % CI, median and quartiles and the mean learning curve with its standard error (against evaluations and generations); Welch, Mann-Whitney and (for real pairs only) Wilcoxon signed-rank tests between every pair of arms, each p beside its Holm-adjusted value, with the runs per arm for 80 % power; an arm whose runs are all identical has n_eff 1 and is not tested. Statistics are over completed runs. ?format=csv gives a tidy table instead: ?table=curves (one row per arm, run and generation), ?table=runs or ?table=comparisons.",
     {{"format", {{"type", "string"}, {"enum", {"json", "csv"}}, {"default", "json"}}, "json or csv"},
      {"table", {{"type", "string"}, {"enum", jobs::kExperimentCsvTables}, {"default", jobs::kExperimentCsvTables[0]}}, "with format=csv: curves, runs, comparisons (one row per pair of arms, the columns of summary.comparisons: training fitness) or test_comparisons (the same on the held-out test means, summary.test.comparisons)"}},
     "", false, {O{200, "The experiment (JSON), or a CSV table with a header row", "Experiment", kJson, false, true}}, {404, 422, 503}, true, /*heavy=*/true},
    {"DELETE", "/v1/experiments/{id}", &HandleDeleteExperiment, "deleteExperiment", "experiments", "Delete an experiment and its jobs",
     "Deletes the experiment with all its jobs (their histories and checkpoints); refused while one of them runs.",
     {}, "", false, {O{200, "Deleted", "Deleted"}}, {404, 409, 503}, true},
    {"POST", "/v1/experiments/{id}/pause", &HandlePauseExperiment, "pauseExperiment", "experiments", "Pause every job of an experiment",
     "Pauses each of its queued, running or interrupted jobs (others are left as they are).",
     {}, "", false, {O{200, "The experiment", "Experiment"}}, {404, 503}, true},
    {"POST", "/v1/experiments/{id}/resume", &HandleResumeExperiment, "resumeExperiment", "experiments", "Resume an experiment's paused jobs",
     "Queues each of its paused or interrupted jobs again; each continues from its last checkpoint.",
     {}, "", false, {O{200, "The experiment", "Experiment"}}, {404, 503}, true},
    {"POST", "/v1/experiments/{id}/cancel", &HandleCancelExperiment, "cancelExperiment", "experiments", "Cancel an experiment's unfinished jobs",
     "Cancels each of its jobs that has not ended; what they committed stays readable.",
     {}, "", false, {O{200, "The experiment", "Experiment"}}, {404, 503}, true},
    {"POST", "/v1/backup", &HandleBackup, "backupDatabase", "operations", "Write a consistent copy of the database to a new file",
     "Copies the database, while jobs keep running, into a new file on the daemon's machine, in the daemon's backup folder (--backup-dir, by default the database's folder) or below it: `path` is refused with 422 when it is relative, not a new .db file, or outside that folder once symbolic links are resolved, and with 507 when its file system has less free space than the database's size plus --backup-reserve-mib.",
     {}, "BackupRequest", true, {O{200, "The backup written", "BackupResult"}}, {400, 409, 413, 422, 503, 507}, true, /*heavy=*/true},
    {"GET", "/healthz", &HandleHealth, "getHealth", "operations", "Liveness",
     "Always 200 while the daemon serves, with its version and uptime; `status` is `degraded` when the store is failing or an MPI evaluator rank is silent (the Docker image's health check fails then). Needs no token.",
     {}, "", false, {O{200, "The daemon's health", "Health"}}, {}, false},
    {"GET", "/metrics", &HandleMetrics, "getMetrics", "operations", "Prometheus metrics",
     "The build (tensegrity_build_info), the process (CPU, memory, start time, file descriptors), jobs by state, evaluations, requests by route and status, and request durations by route (http_request_duration_seconds), in the Prometheus text format.",
     {}, "", false, {O{200, "The metrics", "", "text/plain; version=0.0.4"}}, {}, true},
    {"GET", "/v1/openapi.json", &HandleOpenApi, "getOpenApi", "documentation", "This document",
     "The OpenAPI 3.1 document of the API. Needs no token.",
     {}, "", false, {O{200, "The document", "", kJson}}, {}, false},
    {"GET", "/docs", &HandleDocs, "getDocs", "documentation", "The API reference",
     "This document as a readable HTML page. Needs no token.",
     {}, "", false, {O{200, "The page", "", "text/html"}}, {}, false},
    {"GET", "/problems/{type}", &HandleProblemType, "getProblemType", "documentation", "A problem type",
     "The page describing a problem `type` of an error reply. Needs no token.",
     {}, "", false, {O{200, "The page", "", "text/html"}}, {404}, false},
    {"GET", "/v1/events", &HandleEvents, "streamEvents", "jobs", "Live job events (server-sent events)",
     "A text/event-stream that stays open: `event: job` when a job's state changes (created, started, paused, resumed, cancelled, completed, failed, extended; `deleted` when gone) and `event: generation` when a generation is committed, each with the job resource (id, state, progress, ...) as data; `event: resync` when this reader fell behind and lost events; a comment line every 15 s. At most 16 streams at once (then 503). With a token, a browser's EventSource may pass it as ?access_token= (this route only).",
     {{"access_token", {{"type", "string"}}, "the bearer token, for clients that cannot send headers (EventSource)"}},
     "", false, {O{200, "The event stream", "", "text/event-stream"}}, {503}, true},
    {"GET", "/", &HandleDashboard, "getDashboard", "dashboard", "The dashboard",
     "The web dashboard (docs/dashboard.md): one page that talks to this API. Holds no data, so it needs no token (the page asks for one).",
     {}, "", false, {O{200, "The page", "", "text/html"}, O{304, "Not modified (If-None-Match)", "", ""}}, {}, false},
    {"GET", "/assets/{name}", &HandleAsset, "getDashboardAsset", "dashboard", "A file of the dashboard",
     "The dashboard's scripts, styles and vendored libraries, embedded in the daemon at build time; with an ETag. Needs no token.",
     {}, "", false, {O{200, "The file", "", "text/javascript, text/css"}, O{304, "Not modified (If-None-Match)", "", ""}}, {404}, false},
  };
}
// clang-format on

// The path's segments after its leading '/', each percent-decoded; nullopt for a malformed escape.
std::optional<std::vector<std::string>> DecodedSegments(std::string_view path) {
  std::vector<std::string> segments;
  if (path.empty() || path.front() != '/') return std::nullopt;
  path.remove_prefix(1);
  for (;;) {
    const size_t slash = path.find('/');
    auto segment = PercentDecode(path.substr(0, slash), /*plus_is_space=*/false);
    if (!segment) return std::nullopt;
    segments.push_back(std::move(*segment));
    if (slash == std::string_view::npos) break;
    path.remove_prefix(slash + 1);
  }
  return segments;
}

// Whether `segments` fit the template `path`; its {…} values go to `params`.
bool Fits(std::string_view path, const std::vector<std::string>& segments, std::vector<std::string>& params) {
  params.clear();
  path.remove_prefix(1);
  size_t i = 0;
  for (;;) {
    const size_t slash = path.find('/');
    const std::string_view part = path.substr(0, slash);
    if (i >= segments.size()) return false;
    if (part.size() > 2 && part.front() == '{' && part.back() == '}') {
      if (segments[i].empty()) return false;
      params.push_back(segments[i]);
    } else if (part != segments[i]) {
      return false;
    }
    ++i;
    if (slash == std::string_view::npos) break;
    path.remove_prefix(slash + 1);
  }
  return i == segments.size();
}

}  // namespace

RouteMatch MatchRoute(std::span<const Route> routes, std::string_view method, std::string_view path) {
  RouteMatch match;
  const auto segments = DecodedSegments(path);
  if (!segments) return match;
  std::vector<std::string> params;
  for (const Route& route : routes) {
    if (!Fits(route.path, *segments, params)) continue;
    const std::string_view route_method = route.method;
    if (std::find(match.allowed.begin(), match.allowed.end(), route_method) == match.allowed.end())
      match.allowed.emplace_back(route_method);
    if (route_method == "GET" &&
        std::find(match.allowed.begin(), match.allowed.end(), "HEAD") == match.allowed.end())
      match.allowed.emplace_back("HEAD");
    if (!match.route && (route_method == method || (route_method == "GET" && method == "HEAD"))) {
      match.route = &route;
      match.params = params;
    }
  }
  if (match.route) match.allowed.clear();
  return match;
}

bool RequiresToken(std::span<const Route> routes, std::string_view path) {
  const auto segments = DecodedSegments(path);
  if (!segments) return true;
  std::vector<std::string> params;
  for (const Route& route : routes) {
    if (!route.auth && Fits(route.path, *segments, params)) return false;
  }
  return true;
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

namespace {

// The query parameters of `request` that `route` does not declare, each named with the ones it takes
// (a misspelt filter must not silently list everything).
std::vector<FieldError> UnknownQueryParams(const Route& route, const HttpRequest& request) {
  std::string known;
  for (const Param& param : route.query) known += (known.empty() ? "" : ", ") + std::string(param.name);
  std::vector<FieldError> errors;
  for (auto it = request.query.begin(); it != request.query.end();
       it = request.query.upper_bound(it->first)) {
    const std::string& name = it->first;
    const bool declared = std::any_of(route.query.begin(), route.query.end(),
                                      [&](const Param& param) { return name == param.name; });
    if (declared) continue;
    errors.push_back({name.substr(0, 100), std::string("is not a query parameter of ") + route.method + " " +
                                               route.path +
                                               (known.empty() ? "; it takes none" : "; it takes " + known)});
  }
  return errors;
}

}  // namespace

Reply Dispatch(const Route& route, Service& service, const HttpRequest& request) {
  try {
    if (std::vector<FieldError> unknown = UnknownQueryParams(route, request); !unknown.empty())
      return ProblemReply(Unprocessable(std::move(unknown)), request.path);
    // ?seeds=string (declared on the routes whose reply can hold a seed): a reply in one piece is
    // rewritten here, a streamed one by its handler.
    Expected<bool> seeds_as_strings = SeedsAsStrings(request);
    if (!seeds_as_strings) return ProblemReply(seeds_as_strings.error(), request.path);
    Expected<Reply> reply = route.handler(service, request);
    if (!reply) return ProblemReply(reply.error(), request.path);
    if (*seeds_as_strings && !reply->stream && reply->content_type == kJsonContentType)
      reply->body = SeedsAsStringsText(reply->body);
    return std::move(reply).value();
  } catch (...) {
    return ExceptionReply(std::current_exception(), request.path);
  }
}

}  // namespace server
