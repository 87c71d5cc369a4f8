// Error values for store/: expected failures (unknown ids, wrong job states, disk errors, a busy or corrupt
// database) are returned, never thrown.
#pragma once

#include <string>
#include <utility>

#include "base/result.h"

// Aborts with file and line when a programmer invariant is broken (base/demand.h). Never caught.
#define STORE_DEMAND(cond) BASE_DEMAND(cond)

namespace store {

// An expected failure. `code` is stable:
//   "not_found"          no job, policy or experiment with that id;
//   "conflict"           the record is in the wrong state for the request (a job not in an allowed state,
//                        a generation that does not follow the last committed one or contradicts it);
//   "invalid_id"         an id or page token that is not of the documented form (see ParseId);
//   "invalid_argument"   any other input the store refuses (negative limit, non-object JSON, ...);
//   "io_error"           the disk failed: I/O error, disk or database full, read-only file, cannot open;
//   "busy"               another process held the database lock for longer than the busy timeout;
//   "corrupt"            the file is not a database, is damaged, or holds undecodable data;
//   "unsupported_schema" the database was written by a newer binary (its schema version is too high);
//   "internal"           any other SQLite failure (a bug: the message carries SQLite's text).
// `field` names the offending input value ("page_token", "stats.generation"), empty when none applies.
// The stable codes of store's errors; ToString gives the snake_case name used in logs and messages.
enum class ErrorCode {
  kNotFound,           // no job, policy or experiment with that id
  kConflict,           // the record is in the wrong state for the request
  kInvalidId,          // an id or page token that is not of the documented form
  kInvalidArgument,    // any other input the store refuses
  kIoError,            // the disk failed (I/O error, disk full, read-only, cannot open)
  kBusy,               // another process held the database lock past the busy timeout
  kCorrupt,            // the file is not a database, is damaged, or holds undecodable data
  kUnsupportedSchema,  // the database was written by a newer binary
  kInternal,           // any other SQLite failure (a bug)
};

inline const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kConflict:
      return "conflict";
    case ErrorCode::kInvalidId:
      return "invalid_id";
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kIoError:
      return "io_error";
    case ErrorCode::kBusy:
      return "busy";
    case ErrorCode::kCorrupt:
      return "corrupt";
    case ErrorCode::kUnsupportedSchema:
      return "unsupported_schema";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "unknown";
}

using Error = base::Error<ErrorCode>;

// A value or an Error (std::expected once we reach C++23).
template <class T>
using Result = base::Result<T, Error>;

// The value of a Result that carries nothing but success.
using base::Done;

// Success or an Error.
using Status = Result<Done>;

inline Error NotFound(std::string field, std::string message) {
  return Error{ErrorCode::kNotFound, std::move(field), std::move(message)};
}

inline Error Conflict(std::string field, std::string message) {
  return Error{ErrorCode::kConflict, std::move(field), std::move(message)};
}

inline Error InvalidId(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidId, std::move(field), std::move(message)};
}

inline Error InvalidArgument(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidArgument, std::move(field), std::move(message)};
}

}  // namespace store
