// Programmer invariants: BASE_DEMAND aborts with file and line when one is broken, BASE_DEMAND_MSG also
// with a message (naming the offending declaration, say). They are the one assertion family of every
// module, never caught and never used for input errors (those are returned as values, see base/result.h).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace base::internal {

// Prints where and which invariant failed, with `message` when it is not empty, and aborts.
[[noreturn]] inline void DemandFailed(const char* file, int line, const char* cond,
                                      const std::string& message) {
  if (message.empty()) {
    std::fprintf(stderr, "%s:%d: invariant failed: %s\n", file, line, cond);
  } else {
    std::fprintf(stderr, "%s:%d: invariant failed: %s: %s\n", file, line, cond, message.c_str());
  }
  std::abort();
}

}  // namespace base::internal

#define BASE_DEMAND(cond)                                                     \
  do {                                                                        \
    if (!(cond)) base::internal::DemandFailed(__FILE__, __LINE__, #cond, ""); \
  } while (0)

// As BASE_DEMAND, printing `message` (a std::string or a C string, evaluated only when `cond` fails).
#define BASE_DEMAND_MSG(cond, message)                                               \
  do {                                                                               \
    if (!(cond)) base::internal::DemandFailed(__FILE__, __LINE__, #cond, (message)); \
  } while (0)
