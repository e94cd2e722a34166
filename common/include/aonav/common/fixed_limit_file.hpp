// SPDX-License-Identifier: Apache-2.0
#pragma once

// Files read under a size limit fixed in code: a configuration, a behaviour tree, the files a
// configuration names. Their limit cannot be a setting (a limit cannot come from the file it
// limits), and their errors say so in the same words.

#include <cstdint>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav {

/// The limit's name in errors about a `what` ("config file", "prompt file") over its fixed limit.
inline std::string fixedLimitName(const std::string& what) {
  return "the " + what + " size limit (fixed: a limit cannot come from the file it limits)";
}

/// Reads a whole file of at most `max_bytes` bytes, a limit fixed in code.
/// @throws InvalidArgument "<what>: <filename>: ..." when it cannot be read or is larger (the
/// message names its size and the limit, see fixedLimitName), before reading it.
inline std::string readFixedLimitFile(const std::string& filename, std::uint64_t max_bytes, const std::string& what) {
  try {
    return readTextFile(filename, max_bytes, fixedLimitName(what));
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(what + ": " + e.what());
  }
}

}  // namespace aonav
