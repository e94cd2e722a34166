// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

namespace aonav {

/// Splits whitespace-separated numbers ("1 2.5 -3e-2"). @throws InvalidArgument naming `where`
/// and the token that is not a number, or the count when `expected` is non-zero and differs.
std::vector<double> parseNumbers(const std::string& text, const std::string& where, size_t expected = 0);

/// Reads a whole text file. @throws InvalidArgument naming the file when it cannot be read.
std::string readTextFile(const std::string& filename);

/// Replaces `filename` with `text` atomically: written to a temporary file next to it, flushed to
/// disk, then renamed over it, so a crash leaves either the old or the new content, never a mix.
/// @throws InvalidArgument naming the file when it cannot be written.
void writeTextFileAtomic(const std::string& filename, const std::string& text);

}  // namespace aonav
