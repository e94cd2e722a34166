// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace aonav {

/// Splits whitespace-separated numbers ("1 2.5 -3e-2"). @throws InvalidArgument naming `where`
/// and the token that is not a number, is out of a double's range ("1e400") or not finite
/// ("nan", "inf"), or the count when `expected` is non-zero and differs.
std::vector<double> parseNumbers(const std::string& text, const std::string& where, size_t expected = 0);

/// Reads a whole text file. @throws InvalidArgument naming the file when it cannot be read.
std::string readTextFile(const std::string& filename);

/// Reads a whole file of at most `max_bytes` bytes. @throws InvalidArgument naming the file, its
/// size and `limit_name` (the config key or option that sets the limit) when it is larger, before
/// reading it, and when it cannot be read.
std::string readTextFile(const std::string& filename, std::uint64_t max_bytes, const std::string& limit_name);

/// Default nesting bound of JSON documents read by aonav (episodes, paths, cases, model answers).
inline constexpr size_t kMaxJsonNesting = 512;

/// Refuses JSON text whose arrays/objects nest deeper than `max_depth` (recursive readers and
/// writers of deep documents overflow the stack). Scans brackets outside strings; does not
/// otherwise validate. @throws InvalidArgument naming `source` and the depth reached.
void requireJsonNesting(const std::string& text, const std::string& source, size_t max_depth = kMaxJsonNesting);

/// At most `max_chars` characters of `value` for an error message, with "... (N bytes)" appended
/// when it was cut, so a huge or hostile value is never echoed whole.
std::string shortPrefix(const std::string& value, size_t max_chars = 80);

/// Replaces `filename` with `text` atomically: written to a temporary file next to it, flushed to
/// disk, then renamed over it, so a crash leaves either the old or the new content, never a mix.
/// @throws InvalidArgument naming the file when it cannot be written.
void writeTextFileAtomic(const std::string& filename, const std::string& text);

}  // namespace aonav
