#include "server/problem.h"

#include <spdlog/spdlog.h>

namespace server {

ApiError BadRequest(std::string detail) { return ApiError{400, std::move(detail), {}}; }
ApiError Unauthorized(std::string detail) { return ApiError{401, std::move(detail), {}}; }
ApiError Forbidden(std::string detail) { return ApiError{403, std::move(detail), {}}; }
ApiError NotFound(std::string detail) { return ApiError{404, std::move(detail), {}}; }
ApiError Conflict(std::string detail) { return ApiError{409, std::move(detail), {}}; }
ApiError PayloadTooLarge(std::string detail) { return ApiError{413, std::move(detail), {}}; }
ApiError Unavailable(std::string detail) { return ApiError{503, std::move(detail), {}}; }
ApiError InsufficientStorage(std::string detail, std::vector<FieldError> errors) {
  return ApiError{507, std::move(detail), std::move(errors)};
}
ApiError Internal() { return ApiError{500, "The server failed to handle the request; see its log.", {}}; }

ApiError Unprocessable(std::vector<FieldError> errors) {
  std::string detail =
      "The request has " + std::to_string(errors.size()) + " invalid field" + (errors.size() == 1 ? "" : "s");
  for (size_t i = 0; i < errors.size() && i < 3; ++i) {
    detail += (i == 0 ? ": " : "; ") + errors[i].field + ": " + errors[i].message;
  }
  if (errors.size() > 3) detail += "; ...";
  return ApiError{422, std::move(detail), std::move(errors)};
}

ApiError InvalidField(std::string field, std::string message) {
  return Unprocessable({FieldError{std::move(field), std::move(message)}});
}

ApiError ProblemOf(const base::Error& error, const std::string& what) {
  using C = base::ErrorCode;
  switch (error.code) {
    case C::kInvalidField:
      if (error.field.empty() && error.errors.empty()) return InvalidField("body", error.message);
      return Unprocessable(base::FieldErrorsOf(error));
    case C::kInvalidId:
      if (error.field == "page_token") return InvalidField("page_token", error.message);
      return NotFound("No " + what + " with that id.");
    case C::kNotFound:
      return NotFound("No " + what + " with that id.");
    case C::kConflict:
      return Conflict(error.message);
    case C::kCancelled:
      return Unavailable("The work was stopped: the daemon is stopping.");
    case C::kIoError:
    case C::kBusy:
      spdlog::error("{} error ({}): {}", what, base::ToString(error.code), error.message);
      return Unavailable("The database is unavailable.");
    case C::kLimitReached:
      return Unavailable("Too many unfinished jobs: " + error.message + " (--max-unfinished-jobs).");
    case C::kInsufficientSpace:
      if (!error.field.empty()) return InsufficientStorage(error.message, {{error.field, error.message}});
      return InsufficientStorage("The store is full: " + error.message +
                                 " (--max-store-mib); delete jobs to make room. Running jobs go on.");
    case C::kUnsafe:
    case C::kInvalidState:
    case C::kReplayMismatch:
    case C::kCorrupt:
    case C::kUnsupportedSchema:
    case C::kObjectiveFailed:
    case C::kOptimizerFailed:
    case C::kInternal:
      break;
  }
  spdlog::error("{} error ({}): {}", what, base::ToString(error.code), base::Describe(error));
  return Internal();
}

std::string StatusTitle(int status) {
  switch (status) {
    case 100:
      return "Continue";
    case 200:
      return "OK";
    case 201:
      return "Created";
    case 202:
      return "Accepted";
    case 204:
      return "No Content";
    case 304:
      return "Not Modified";
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 408:
      return "Request Timeout";
    case 409:
      return "Conflict";
    case 411:
      return "Length Required";
    case 413:
      return "Content Too Large";
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 416:
      return "Range Not Satisfiable";
    case 417:
      return "Expectation Failed";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 501:
      return "Not Implemented";
    case 503:
      return "Service Unavailable";
    case 505:
      return "HTTP Version Not Supported";
    case 507:
      return "Insufficient Storage";
    default:
      return status >= 500 ? "Server Error" : "Client Error";
  }
}

namespace {

// A stable, lower-case slug of the title: "Unprocessable Content" -> "unprocessable-content".
std::string Slug(const std::string& title) {
  std::string slug;
  for (char c : title) {
    if (c >= 'A' && c <= 'Z') {
      slug += static_cast<char>(c - 'A' + 'a');
    } else if ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9')) {
      slug += c;
    } else if (!slug.empty() && slug.back() != '-') {
      slug += '-';
    }
  }
  return slug;
}

}  // namespace

nlohmann::json ProblemJson(const ApiError& error, const std::string& instance) {
  const std::string title = StatusTitle(error.status);
  nlohmann::json errors = nlohmann::json::array();
  for (size_t i = 0; i < error.errors.size() && i < kMaxProblemErrors; ++i) {
    errors.push_back({{"field", error.errors[i].field}, {"message", error.errors[i].message}});
  }
  if (error.errors.size() > kMaxProblemErrors) {
    errors.push_back({{"field", "errors"},
                      {"message", "and " + std::to_string(error.errors.size() - kMaxProblemErrors) +
                                      " more invalid fields not listed"}});
  }
  return {{"type", "/problems/" + Slug(title)},
          {"title", title},
          {"status", error.status},
          {"detail", error.detail.empty() ? title : error.detail},
          {"instance", instance},
          {"errors", std::move(errors)}};
}

std::string DumpJson(const nlohmann::json& value) {
  return value.dump(-1, ' ', /*ensure_ascii=*/false, nlohmann::json::error_handler_t::replace);
}

}  // namespace server
