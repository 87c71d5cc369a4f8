// The one error vocabulary of the codebase (as absl::Status is Abseil's): every module returns its
// expected failures as a base::Error in a base::Result<T> (base/result.h), so that an error passes from
// one module to the next without being translated, and only the doors translate it: server/problem.cc to
// HTTP problem details, the CLI to a message and an exit code, the runner to a job's failure.
// Broken invariants are not errors: they abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "base/demand.h"

namespace base {

// One offending input value: `field` is its dotted path ("algorithm.samples"), `message` says why.
struct FieldError {
  std::string field;
  std::string message;
  friend bool operator==(const FieldError&, const FieldError&) = default;
};

// What kind of failure an Error is: a stable code, the same whichever module returns it. ToString gives
// its snake_case name, used in logs and messages. The modules that return each code are named beside it.
enum class ErrorCode {
  // The input.
  kInvalidField,  // an input value is missing, of the wrong type or out of range (`field` names it;
                  // `errors` lists every one when there are several): a request, a spec, an option, a
                  // policy or token file (every module)
  kInvalidId,     // an id or page token that is not of the documented form (store)
  kNotFound,      // no job, policy or experiment with that id (store)
  kConflict,      // the record is in the wrong state for the request, or the request contradicts what it
                  // applies to (store, jobs)
  kUnsafe,        // a file that must be private is a symlink, someone else's or open to others (server)
  // Stored data.
  kInvalidState,       // a saved optimiser state or checkpoint cannot be loaded (optim, jobs)
  kReplayMismatch,     // the evaluations replayed into NLopt do not match what it proposes (optim)
  kCorrupt,            // a file or stored value is not what this service writes (store, jobs)
  kUnsupportedSchema,  // the database was written by a newer binary (store)
  // The run.
  kCancelled,        // the batch, run or chunk was stopped: nothing of it is kept (optim, jobs)
  kObjectiveFailed,  // the objective (an evaluation) failed (optim, jobs)
  kOptimizerFailed,  // the optimiser stopped unexpectedly (NLopt) or had nothing to ask (optim, jobs)
  // The machine.
  kIoError,            // the disk or the network failed: I/O error, disk full, read-only, cannot open or
                       // bind (store, server)
  kBusy,               // another process held the database lock past the busy timeout (store)
  kLimitReached,       // creating the jobs would pass the limit of unfinished jobs (store)
  kInsufficientSpace,  // the store is past its size limit, or a file system has too little free space
                       // (store)
  kInternal,           // anything else (a bug; for the store, an unexpected SQLite failure)
};

inline const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidField:
      return "invalid_field";
    case ErrorCode::kInvalidId:
      return "invalid_id";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kConflict:
      return "conflict";
    case ErrorCode::kUnsafe:
      return "unsafe";
    case ErrorCode::kInvalidState:
      return "invalid_state";
    case ErrorCode::kReplayMismatch:
      return "replay_mismatch";
    case ErrorCode::kCorrupt:
      return "corrupt";
    case ErrorCode::kUnsupportedSchema:
      return "unsupported_schema";
    case ErrorCode::kCancelled:
      return "cancelled";
    case ErrorCode::kObjectiveFailed:
      return "objective_failed";
    case ErrorCode::kOptimizerFailed:
      return "optimizer_failed";
    case ErrorCode::kIoError:
      return "io_error";
    case ErrorCode::kBusy:
      return "busy";
    case ErrorCode::kLimitReached:
      return "limit_reached";
    case ErrorCode::kInsufficientSpace:
      return "insufficient_space";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "unknown";
}

// An expected failure: its code; `field`, the dotted path of the offending input value
// ("robot.stiffness_N_per_m", "state.records[5].x", "page_token"), empty when none applies; `message`,
// what is wrong, for people (naming the value, never a secret); and for kInvalidField made by
// InvalidField or InvalidFields, `errors`, every offending value in the order found (`field` and
// `message` are then the first's). Thread safety: that of a struct of strings.
struct Error {
  Error() = default;
  Error(ErrorCode code, std::string field, std::string message, std::vector<FieldError> errors = {})
      : code(code), field(std::move(field)), message(std::move(message)), errors(std::move(errors)) {}

  ErrorCode code = ErrorCode::kInternal;
  std::string field;
  std::string message;
  std::vector<FieldError> errors;
};

// Every offending field of an error: `errors` when it lists them, else the one of `field` and `message`
// (none when `field` is empty).
inline std::vector<FieldError> FieldErrorsOf(const Error& error) {
  if (!error.errors.empty()) return error.errors;
  if (error.field.empty()) return {};
  return {FieldError{error.field, error.message}};
}

// The error in one line for a person: "field: message; field: message" for offending fields, else the
// message.
inline std::string Describe(const Error& error) {
  const std::vector<FieldError> fields = FieldErrorsOf(error);
  if (fields.empty()) return error.message;
  std::string out;
  for (const FieldError& e : fields) {
    if (!out.empty()) out += "; ";
    out += e.field + ": " + e.message;
  }
  return out;
}

// The errors of the common codes, with their field (empty when none applies) and message.
// kInvalidField for one value: `errors` lists it too, as InvalidFields does every one.
inline Error InvalidField(std::string field, std::string message) {
  std::vector<FieldError> errors;
  if (!field.empty()) errors.push_back(FieldError{field, message});
  return Error{ErrorCode::kInvalidField, std::move(field), std::move(message), std::move(errors)};
}
// kInvalidField naming every one of `errors` (at least one).
inline Error InvalidFields(std::vector<FieldError> errors) {
  BASE_DEMAND(!errors.empty());
  Error error = InvalidField(errors[0].field, errors[0].message);
  error.errors = std::move(errors);
  return error;
}
inline Error InvalidId(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidId, std::move(field), std::move(message)};
}
inline Error NotFound(std::string field, std::string message) {
  return Error{ErrorCode::kNotFound, std::move(field), std::move(message)};
}
inline Error Conflict(std::string field, std::string message) {
  return Error{ErrorCode::kConflict, std::move(field), std::move(message)};
}
inline Error InvalidState(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidState, std::move(field), std::move(message)};
}
inline Error Corrupt(std::string field, std::string message) {
  return Error{ErrorCode::kCorrupt, std::move(field), std::move(message)};
}

}  // namespace base
