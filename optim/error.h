// Error values for optim/: expected failures (bad configuration, a corrupt or mismatching saved state,
// a cancelled batch) are returned, never thrown.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <variant>

// Aborts with file and line when a programmer invariant is broken. Never caught.
#define OPTIM_DEMAND(cond)                                                              \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

namespace optim {

// An expected failure. `code` is stable ("invalid_field", "invalid_state", "replay_mismatch",
// "cancelled", "objective_failed", "nlopt_failed"); `field` is the dotted path of the offending input
// value ("algorithm.samples", "state.records[5].x"), empty when none applies.
struct Error {
  std::string code;
  std::string field;
  std::string message;
};

// A value or an Error (std::expected once we reach C++23).
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT: implicit by design
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const T& value() const& {
    OPTIM_DEMAND(ok());
    return std::get<0>(v_);
  }
  T& value() & {
    OPTIM_DEMAND(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    OPTIM_DEMAND(ok());
    return std::get<0>(std::move(v_));
  }
  const Error& error() const {
    OPTIM_DEMAND(!ok());
    return std::get<1>(v_);
  }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Error> v_;
};

// An Error for an input value that is missing, of the wrong type or out of range.
inline Error InvalidField(std::string field, std::string message) {
  return Error{"invalid_field", std::move(field), std::move(message)};
}

// An Error for a saved optimiser state that cannot be loaded.
inline Error InvalidState(std::string field, std::string message) {
  return Error{"invalid_state", std::move(field), std::move(message)};
}

}  // namespace optim
