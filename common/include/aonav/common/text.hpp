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
/// when it was cut, so a huge or hostile value is never echoed whole. Control bytes (NUL, newline,
/// ESC, DEL) are written as \xNN.
std::string shortPrefix(const std::string& value, size_t max_chars = 80);

/// `text` with every byte that does not belong to a well-formed UTF-8 sequence (a stray
/// continuation byte, a truncated sequence, an overlong form, a surrogate, a code point past
/// U+10FFFF) replaced by U+FFFD. JSON output needs valid UTF-8 (nlohmann's dump throws on
/// anything else): apply it where text from outside (a server's body, a model's answer) enters.
std::string validUtf8(const std::string& text);

/// Replaces `filename` with `bytes` atomically: written to a temporary file of a unique name next to
/// it, every write checked, flushed to disk (fsync), renamed over it, then the folder synced, so a
/// crash or a full disk leaves either the old or the complete new content, never a mix. On failure
/// the temporary file is removed and `filename` is untouched. Thread-safe for distinct files.
/// @throws InvalidArgument naming the file and the system's reason (e.g. "No space left on device").
void writeFileAtomic(const std::string& filename, const std::string& bytes);

/// writeFileAtomic for text (the same bytes; kept for its callers).
void writeTextFileAtomic(const std::string& filename, const std::string& text);

/// Appends `bytes` to `filename` (created when missing) and forces them to disk (fsync) before it
/// returns, checking every write. On failure (a full disk, a file-size limit) the file is cut back to
/// the length it had, so no partial record stays behind. Not for concurrent appenders to one file.
/// @throws InvalidArgument naming the file and the system's reason.
void appendFileDurably(const std::string& filename, const std::string& bytes);

/// Creates `folder` and its parents when missing. @throws InvalidArgument naming the folder and the
/// reason when it cannot (a file in the way, no permission, a full disk).
void createFolders(const std::string& folder);

/// Cuts an unterminated last line (the bytes after the last '\n', left by a writer killed mid-line)
/// off `filename` and forces the new length to disk. Returns the number of bytes removed: 0 when the
/// file is missing, empty or ends with '\n'. @throws InvalidArgument naming the file when it cannot
/// be read or cut, or is not a regular file (a folder, FIFO or device).
std::uint64_t truncateTornLastLine(const std::string& filename);

}  // namespace aonav
