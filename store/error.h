// Error values for store/: expected failures (unknown ids, wrong job states, disk errors, a busy or corrupt
// database) are returned, never thrown.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <variant>

// Aborts with file and line when a programmer invariant is broken. Never caught.
#define STORE_DEMAND(cond)                                                              \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

namespace store {

// An expected failure. `code` is stable:
//   "not_found"          no job, policy or experiment with that id;
//   "conflict"           the record is in the wrong state for the request (a job not in an allowed state,
//                        a generation that does not follow the last committed one or contradicts it);
//   "invalid_id"         an id or page token that is not of the documented form (see ParseId);
//   "invalid_argument"   any other input the store refuses (negative limit, non-object JSON, ...);
//   "io_error"           the disk failed: I/O error, disk or database full, read-only file, cannot open;
//   "busy"               another process held the database lock for longer than the busy timeout;
//   "corrupt"            the file is not a database, is damaged, or holds undecodable data;
//   "unsupported_schema" the database was written by a newer binary (its schema version is too high);
//   "internal"           any other SQLite failure (a bug: the message carries SQLite's text).
// `field` names the offending input value ("page_token", "stats.generation"), empty when none applies.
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
    STORE_DEMAND(ok());
    return std::get<0>(v_);
  }
  T& value() & {
    STORE_DEMAND(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    STORE_DEMAND(ok());
    return std::get<0>(std::move(v_));
  }
  const Error& error() const {
    STORE_DEMAND(!ok());
    return std::get<1>(v_);
  }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<T, Error> v_;
};

// The value of a Result that carries nothing but success.
struct Done {};

// Success or an Error.
using Status = Result<Done>;

inline Error NotFound(std::string field, std::string message) {
  return Error{"not_found", std::move(field), std::move(message)};
}

inline Error Conflict(std::string field, std::string message) {
  return Error{"conflict", std::move(field), std::move(message)};
}

inline Error InvalidId(std::string field, std::string message) {
  return Error{"invalid_id", std::move(field), std::move(message)};
}

inline Error InvalidArgument(std::string field, std::string message) {
  return Error{"invalid_argument", std::move(field), std::move(message)};
}

}  // namespace store
