// The error value of server/'s handlers: an HTTP status plus the RFC 9457 problem details that describe
// it. It is not a second error vocabulary but HTTP's own: every failing handler returns an ApiError, and
// routes.cc turns it into application/problem+json. The modules' errors (base::Error) become ApiErrors
// in one place, ProblemOf.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "base/fields.h"
#include "base/result.h"

namespace server {

// One offending input value: `field` is its dotted path ("algorithm.samples"), `message` says why.
using base::FieldError;

// An expected failure of a request. `status` is the HTTP status (400, 401, 404, 409, 413, 422, 500, 501,
// 503, 507); `detail` is a sentence for humans that never contains internals (SQL, paths, exception text).
struct ApiError {
  int status = 500;
  std::string detail;
  std::vector<FieldError> errors;
};

// Common errors. Each names what the caller got wrong.
ApiError BadRequest(std::string detail);                        // 400, e.g. malformed JSON
ApiError Unauthorized(std::string detail);                      // 401
ApiError Forbidden(std::string detail);                         // 403, e.g. a foreign Origin
ApiError NotFound(std::string detail);                          // 404
ApiError Conflict(std::string detail);                          // 409, wrong state
ApiError PayloadTooLarge(std::string detail);                   // 413
ApiError Unprocessable(std::vector<FieldError> errors);         // 422, one entry per bad field
ApiError InvalidField(std::string field, std::string message);  // 422 with one field
ApiError Internal();                                            // 500, says nothing more
ApiError Unavailable(std::string detail);                       // 503
// 507: the store is past its size limit, or a backup's file system lacks the space; `errors` may name
// the field whose value needs the space ("path").
ApiError InsufficientStorage(std::string detail, std::vector<FieldError> errors = {});

// The problem details of a module's error (base/error.h): the one mapping of error codes to HTTP. A
// refused value is 422 naming every field, a malformed id 404 (a page token 422), an unknown id 404 ("No
// `what` with that id."), a wrong state 409, a stopped piece of work or an unavailable or busy store 503,
// the unfinished-jobs limit 503, a full store 507; anything else (a stored value this service did not
// write, a bug) is 500, which says nothing more. Store failures and 500s are logged with their message.
ApiError ProblemOf(const base::Error& error, const std::string& what = "record");

// The reason phrase of an HTTP status ("Unprocessable Content" for 422): the problem title and the
// status line's phrase.
std::string StatusTitle(int status);

// The most entries of a problem's `errors` list; past it one last entry (field "errors") says how many
// more there were, so that a body with 95,000 bad keys gets a small reply.
inline constexpr size_t kMaxProblemErrors = 100;

// The RFC 9457 body: {type, title, status, detail, instance, errors: [{field, message}]}. `type` is a
// stable URI-reference per status ("/problems/unprocessable"); `instance` is the request path. `errors`
// holds at most kMaxProblemErrors entries plus one that counts the rest.
nlohmann::json ProblemJson(const ApiError& error, const std::string& instance);

// The one serialisation of JSON that goes on the wire: compact, with invalid UTF-8 (from paths, query
// values, ids) replaced by U+FFFD instead of throwing. Never throws for a well-formed json value.
std::string DumpJson(const nlohmann::json& value);

inline constexpr const char* kProblemContentType = "application/problem+json";
inline constexpr const char* kJsonContentType = "application/json";

// A value or an ApiError.
template <class T>
using Expected = base::Result<T, ApiError>;

}  // namespace server
