// Error values for sim/: expected failures (bad input, unreadable files) are returned, never thrown.
#pragma once

#include <string>
#include <utility>

#include "base/fields.h"
#include "base/result.h"

// Aborts with file and line when a programmer invariant is broken (base/demand.h). Never caught.
#define SIM_DEMAND(cond) BASE_DEMAND(cond)

namespace sim {

// An expected failure. `code` is stable ("invalid_field", "parse_error", "io_error"); `field` is the
// dotted path of the offending input value ("robot.stiffness_N_per_m"), empty when none applies.
using Error = base::Error<std::string>;

// A value or an error, by default sim's Error (std::expected once we reach C++23). server/ uses it with
// its own error type.
template <class T, class E = Error>
using Result = base::Result<T, E>;

inline Error InvalidField(std::string field, std::string message) {
  return Error{"invalid_field", std::move(field), std::move(message)};
}

// Reads `j` (at dotted path `prefix`) with `fields` (null as the defaults if `null_is_default`); the first
// error, if any.
template <class S>
Result<S> ReadFirstError(const base::Fields<S>& fields, const nlohmann::json& j, const std::string& prefix,
                         bool null_is_default) {
  if (null_is_default && j.is_null()) return S{};
  base::FieldErrors errors;
  S value = fields.Read(j, prefix, errors);
  if (!errors.empty()) return InvalidField(errors.front().field, errors.front().message);
  return value;
}

}  // namespace sim
