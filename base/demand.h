// Programmer invariants: BASE_DEMAND aborts with file and line when one is broken. It is never caught and
// never used for input errors (those are returned as values, see base/result.h).
#pragma once

#include <cstdio>
#include <cstdlib>

#define BASE_DEMAND(cond)                                                               \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)
