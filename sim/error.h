// Error values for sim/: expected failures (bad input, unreadable files) are returned, never thrown;
// broken invariants abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>

#include "base/fields.h"
#include "base/result.h"

namespace sim {

// An expected failure: `code` is one of ErrorCode (sim reads input only, so it has one); `field` is the
// dotted path of the offending input value ("robot.stiffness_N_per_m"), empty when none applies.
// The stable codes of sim's errors; ToString gives the snake_case name used in logs and messages.
enum class ErrorCode {
  kInvalidField,  // an input value is missing, of the wrong type or out of range
};

inline const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidField:
      return "invalid_field";
  }
  return "unknown";
}

using Error = base::Error<ErrorCode>;

// A value or an error, by default sim's Error (std::expected once we reach C++23). server/ uses it with
// its own error type.
template <class T, class E = Error>
using Result = base::Result<T, E>;

inline Error InvalidField(std::string field, std::string message) {
  return Error{ErrorCode::kInvalidField, std::move(field), std::move(message)};
}

// Reads `j` (at dotted path `prefix`) with `fields` (null as the defaults if `null_is_default`), applying
// the declared limits or not (base::Limits); the first error, if any.
template <class S, class Tag>
Result<S> ReadFirstError(const base::Fields<S, Tag>& fields, const nlohmann::json& j,
                         const std::string& prefix, bool null_is_default,
                         base::Limits limits = base::Limits::kApply) {
  if (null_is_default && j.is_null()) return S{};
  base::FieldErrors errors(100, limits);
  S value = fields.Read(j, prefix, errors);
  if (!errors.empty()) return InvalidField(errors.front().field, errors.front().message);
  return value;
}

}  // namespace sim
