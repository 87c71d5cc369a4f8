// Error values for store/: expected failures (unknown ids, wrong job states, disk errors, a busy or corrupt
// database) are returned, never thrown (an exception from a library call inside a transaction's body is
// caught there and returned as kInternal); broken invariants abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>

#include "base/result.h"

namespace store {

// The stable codes of store's errors; ToString gives the snake_case name used in logs and messages.
enum class ErrorCode {
  kNotFound,           // no job, policy or experiment with that id
  kConflict,           // the record is in the wrong state (a job not in an allowed state, a generation
                       // that does not follow the last committed one or contradicts it)
  kInvalidId,          // an id or page token that is not of the documented form
  kInvalidArgument,    // any other input the store refuses
  kIoError,            // the disk failed (I/O error, disk full, read-only, cannot open)
  kBusy,               // another process held the database lock past the busy timeout
  kCorrupt,            // the file is not a database, is damaged, or holds undecodable data
  kUnsupportedSchema,  // the database was written by a newer binary
  kInternal,           // any other SQLite failure (a bug)
  kLimitReached,       // creating the jobs would pass the limit of unfinished jobs (Admission)
  kInsufficientSpace,  // the store is past its size limit (Admission), or a backup's file system has too
                       // little free space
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
    case ErrorCode::kLimitReached:
      return "limit_reached";
    case ErrorCode::kInsufficientSpace:
      return "insufficient_space";
  }
  return "unknown";
}

// An expected failure: its code, the offending input value's name ("page_token", "stats.generation"),
// empty when none applies, and a message for people (for kInternal it carries SQLite's text).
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
