#include "jobs/error.h"

#include <utility>

namespace jobs {

SpecError Invalid(const base::FieldErrors& errors) {
  return SpecError{SpecErrorCode::kInvalid, "", errors.list()};
}

SpecError InvalidField(std::string field, std::string message) {
  return SpecError{SpecErrorCode::kInvalid, "", {base::FieldError{std::move(field), std::move(message)}}};
}

SpecError Conflict(std::string detail) { return SpecError{SpecErrorCode::kConflict, std::move(detail), {}}; }

SpecError Corrupt(std::string detail) { return SpecError{SpecErrorCode::kCorrupt, std::move(detail), {}}; }

std::string ToString(const SpecError& error) {
  if (error.code != SpecErrorCode::kInvalid) return error.detail;
  std::string out;
  for (const base::FieldError& e : error.errors) {
    if (!out.empty()) out += "; ";
    out += e.field + ": " + e.message;
  }
  return out;
}

}  // namespace jobs
