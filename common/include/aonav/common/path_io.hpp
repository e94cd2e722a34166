// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include "aonav/common/frames.hpp"

namespace aonav {

/// Parses PATH.json text `{"points": [[x, y, z], ...]}` (foot points in W, metres).
/// @throws InvalidArgument naming `source` and the offending field.
Path3 parsePathJson(const std::string& text, const std::string& source);

/// Reads a PATH.json file. @throws InvalidArgument naming the file and the bad field.
Path3 readPathFile(const std::string& filename);

/// Formats a path as `{"points": [[x, y, z], ...]}`.
std::string pathToJson(const Path3& path);

}  // namespace aonav
