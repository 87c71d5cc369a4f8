// Values or errors: every module returns expected failures (bad input, unreadable files, a busy disk) as
// values, never as exceptions. Result is std::expected with two conveniences the modules rely on: it
// converts implicitly from the error type (so `return InvalidField(...)` works in a function returning
// Result<T>), and reading the wrong alternative aborts (BASE_DEMAND) instead of throwing.
#pragma once

#include <string>
#include <utility>
#include <variant>
#if __has_include(<expected>)
#include <expected>
#endif

#include "base/demand.h"
#include "base/error.h"

namespace base {

#if defined(__cpp_lib_expected)
// A value of type T or an error of type E: base::Error (base/error.h), the one vocabulary of every
// module, except where an error is a format of its own (server's HTTP problem details, the JSON reader's
// syntax errors). Thread safety: that of T and E.
template <class T, class E = Error>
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
#else
// Only for a toolchain without std::expected: Debian 12's clang 14 cannot compile libstdc++ 12's
// <expected> (it needs C++20 concepts at level 202002), and clang builds only the libFuzzer harnesses
// (tests/fuzz/). The same interface as above on std::variant; g++ builds, which make every shipped
// binary and every result, use std::expected.
template <class T, class E = Error>
class Result {
 public:
  Result(T value) : v_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit by design
  Result(E error) : v_(std::in_place_index<1>, std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return v_.index() == 0; }
  bool has_value() const { return ok(); }
  explicit operator bool() const { return ok(); }
  const T& value() const& {
    BASE_DEMAND(ok());
    return std::get<0>(v_);
  }
  T& value() & {
    BASE_DEMAND(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    BASE_DEMAND(ok());
    return std::get<0>(std::move(v_));
  }
  const E& error() const {
    BASE_DEMAND(!ok());
    return std::get<1>(v_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<T, E> v_;
};
#endif

// The value of a Result that carries nothing but success.
struct Done {};

// Success or an Error.
using Status = Result<Done>;

}  // namespace base

// The one way to pass an error up: BASE_TRY(x, expr) declares `auto x = (expr)`, a Result, and returns
// its error from the enclosing function when it holds one (the function's own Result converts from that
// error type); after it, *x is the value.
#define BASE_TRY(name, ...)  \
  auto name = (__VA_ARGS__); \
  if (!name) return name.error()
