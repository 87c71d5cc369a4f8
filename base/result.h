// Values or errors: every module returns expected failures (bad input, unreadable files, a busy disk) as
// values, never as exceptions. Result is std::expected with two conveniences the modules rely on: it
// converts implicitly from the error type (so `return InvalidField(...)` works in a function returning
// Result<T>), and reading the wrong alternative aborts (BASE_DEMAND) instead of throwing.
#pragma once

#include <expected>
#include <string>
#include <utility>

#include "base/demand.h"

namespace base {

// An expected failure of a module: `code` is the module's own enum (or, for modules that have not moved
// to one, a stable string), `field` the dotted path of the offending input value
// ("robot.stiffness_N_per_m"), empty when none applies, `message` what is wrong, for people.
template <class Code>
struct Error {
  Code code{};
  std::string field;
  std::string message;
};

// A value of type T or an error of type E. Thread safety: that of T and E.
template <class T, class E>
class Result : public std::expected<T, E> {
  using Base = std::expected<T, E>;

 public:
  using Base::Base;
  Result(T value) : Base(std::move(value)) {}                 // NOLINT: implicit by design
  Result(E error) : Base(std::unexpect, std::move(error)) {}  // NOLINT: implicit by design
  Result(Base base) : Base(std::move(base)) {}                // NOLINT: from std::expected

  bool ok() const { return this->has_value(); }

  const T& value() const& {
    BASE_DEMAND(ok());
    return **static_cast<const Base*>(this);
  }
  T& value() & {
    BASE_DEMAND(ok());
    return **static_cast<Base*>(this);
  }
  T&& value() && {
    BASE_DEMAND(ok());
    return std::move(**static_cast<Base*>(this));
  }
  const E& error() const {
    BASE_DEMAND(!ok());
    return static_cast<const Base*>(this)->error();
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
};

// The value of a Result that carries nothing but success.
struct Done {};

}  // namespace base
