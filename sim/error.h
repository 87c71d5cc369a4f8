// Error values for sim/: expected failures (bad input, unreadable files) are returned, never thrown.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <variant>

// Aborts with file and line when a programmer invariant is broken. Never caught.
#define SIM_DEMAND(cond)                                                                \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

namespace sim {

// An expected failure. `code` is stable ("invalid_field", "parse_error", "io_error"); `field` is the
// dotted path of the offending input value ("robot.stiffness_N_per_m"), empty when none applies.
struct Error {
  std::string code;
  std::string field;
  std::string message;
};

// A value or an error, by default sim's Error (std::expected once we reach C++23). server/ uses it with
// its own error type.
template <class T, class E = Error>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
  Result(E error) : v_(std::move(error)) {}  // NOLINT: implicit by design
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const T& value() const& {
    SIM_DEMAND(ok());
    return std::get<0>(v_);
  }
  T& value() & {
    SIM_DEMAND(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    SIM_DEMAND(ok());
    return std::get<0>(std::move(v_));
  }
  const E& error() const {
    SIM_DEMAND(!ok());
    return std::get<1>(v_);
  }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, E> v_;
};

inline Error InvalidField(std::string field, std::string message) {
  return Error{"invalid_field", std::move(field), std::move(message)};
}

}  // namespace sim
