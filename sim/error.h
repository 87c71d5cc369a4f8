// The errors of sim/: expected failures (bad input) are returned as base::Error values, never thrown;
// broken invariants abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>

#include "base/fields.h"
#include "base/result.h"

namespace sim {

// sim's errors are base::Error (base/error.h); sim reads input only, so it returns kInvalidField alone.
using base::Error;
using base::ErrorCode;
using base::InvalidField;
using base::Result;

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
