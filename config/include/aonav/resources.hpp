// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

namespace aonav::resources {

/// The text of a file shipped in config/ and built into the binary ("default.yaml",
/// "prompts/low_level_system.txt", ...), or nullptr.
const std::string* find(const std::string& name);

}  // namespace aonav::resources
