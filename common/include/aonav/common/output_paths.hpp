// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <string>

namespace aonav {

/// Longest name accepted as one component of an output path (bytes).
inline constexpr size_t kMaxFileNameComponentBytes = 128;

/// Why `name` cannot be used as one component of a path aonav writes ("" when it can). A component
/// is 1 to kMaxFileNameComponentBytes bytes of printable ASCII (0x20-0x7e), holds no separator
/// ('/' or '\\') and is not made of dots only ("." and ".." name other folders).
std::string fileNameComponentProblem(const std::string& name);

/// Refuses a name from an input file (an id) that would be used as one component of an output path.
/// @throws InvalidArgument "<where> = \"<name>\": <problem>", the name cut and escaped (shortPrefix).
void requireFileNameComponent(const std::string& name, const std::string& where);

/// `folder`/`relative`, refused unless it stays under `folder`: `relative` must be relative, must
/// not climb out with "..", and the result, symbolic links of its existing part resolved, must lie
/// strictly inside `folder` (its links resolved too). A second net behind requireFileNameComponent
/// for every path built from input. @throws InvalidArgument naming the folder and the path.
std::string pathUnder(const std::string& folder, const std::string& relative);

}  // namespace aonav
