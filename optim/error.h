// Error values for optim/: expected failures (bad configuration, a corrupt or mismatching saved state,
// a cancelled batch) are returned, never thrown. optim throws nothing of its own: nlohmann::json's
// exceptions on a malformed saved state (a missing key, a value of the wrong type) stop at optim::Load,
// their one boundary, which returns them as invalid_state; nlopt::forced_stop, NLopt's one way to end its
// loop from the objective callback, is thrown and caught inside nlopt_optimizer.cc. Broken invariants
// abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>

#include "base/result.h"

namespace optim {

// The stable codes of optim's errors; ToString gives the snake_case name used in logs and messages.
enum class ErrorCode {
  kInvalidField,     // an input value is missing, of the wrong type or out of range
  kInvalidState,     // a saved optimiser state cannot be loaded
  kReplayMismatch,   // the evaluations replayed into NLopt do not match what it proposes
  kCancelled,        // the batch or run was stopped
  kObjectiveFailed,  // the objective threw
  kNloptFailed,      // NLopt stopped unexpectedly
};

inline const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidField:
      return "invalid_field";
    case ErrorCode::kInvalidState:
      return "invalid_state";
    case ErrorCode::kReplayMismatch:
      return "replay_mismatch";
    case ErrorCode::kCancelled:
      return "cancelled";
    case ErrorCode::kObjectiveFailed:
      return "objective_failed";
    case ErrorCode::kNloptFailed:
      return "nlopt_failed";
  }
  return "unknown";
}

// An expected failure: its code, the dotted path of the offending input value ("algorithm.samples",
// "state.records[5].x"), empty when none applies, and a message for people.
using Error = base::Error<ErrorCode>;

// A value or an Error (std::expected once we reach C++23).
template <class T>
using Result = base::Result<T, Error>;

// Success or an Error.
using Status = Result<base::Done>;

// An Error for an input value that is missing, of the wrong type or out of range.
inline Error InvalidField(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidField, std::move(field), std::move(message)};
}

// An Error for a saved optimiser state that cannot be loaded.
inline Error InvalidState(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidState, std::move(field), std::move(message)};
}

}  // namespace optim
