// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

namespace aonav::fuzz {

// True when `text` may name a device or kernel file (/dev, /proc, /sys, also relative to /):
// config entries (prompt files, the tree file) are paths the loader reads, and reading
// /dev/zero or /dev/stdin would hang the fuzzer on input that is not a parser bug.
inline bool namesSystemFile(const std::string& text) {
  for (const char* dir : {"dev/", "proc/", "sys/"}) {
    if (text.find(dir) != std::string::npos) return true;
  }
  return false;
}

}  // namespace aonav::fuzz
