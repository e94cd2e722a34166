// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdio>
#include <cstdlib>

namespace aonav::internal {
[[noreturn]] inline void demandFailed(const char* condition, const char* file, int line,
                                      const char* message) {
  std::fprintf(stderr, "aonav: internal invariant failed at %s:%d: %s (%s)\n", file, line, message,
               condition);
  std::abort();
}
}  // namespace aonav::internal

/// Checks a broken internal invariant, always on (also in release builds): aborts with file:line.
#define AONAV_DEMAND(condition, message)                                            \
  do {                                                                              \
    if (!(condition)) ::aonav::internal::demandFailed(#condition, __FILE__, __LINE__, \
                                                      message);                     \
  } while (false)
