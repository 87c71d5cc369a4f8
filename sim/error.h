// Error values for sim/: expected failures (bad input, unreadable files) are returned, never thrown.
#pragma once

#include <string>
#include <utility>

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

}  // namespace sim
