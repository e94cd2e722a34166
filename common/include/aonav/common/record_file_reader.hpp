// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace aonav {

/// The bounds of a record file (JSON lines: results.jsonl, predictions.jsonl, decisions.jsonl,
/// labels.jsonl, a cassette). The default caps are far above what aonav writes (a decision line is
/// a few kB, a results file of 10,000 episodes ~20 MB) and keep a hostile file (a link to
/// /dev/zero, a 1 GiB line) from taking the machine's memory.
struct RecordFileLimits {
  std::uint64_t max_file_bytes = 4ull
                                 << 30;  ///< a larger file is refused before it is read (4 GiB)
  std::uint64_t max_line_bytes = 64ull
                                 << 20;  ///< a longer line (without its '\n') is refused (64 MiB)
  /// What sets each cap, for the error message (a config key, or the fixed limit's name).
  std::string file_limit_name = "the record file limit (4 GiB)";
  std::string line_limit_name = "the record line limit (64 MiB)";
};

/// Reads a record file line by line within RecordFileLimits. Only a regular file is opened: a
/// folder, FIFO or device (also through a link) is refused at once, without blocking on a FIFO with
/// no writer. Each line is returned without its '\n'. Not thread-safe; one reader per file.
class RecordFileReader {
 public:
  /// Opens `filename`. @throws InvalidArgument naming the file when it is missing, cannot be
  /// opened, is not a regular file, or is larger than limits.max_file_bytes (naming the cap).
  explicit RecordFileReader(const std::string& filename, RecordFileLimits limits = {});
  ~RecordFileReader();
  RecordFileReader(const RecordFileReader&) = delete;
  RecordFileReader& operator=(const RecordFileReader&) = delete;

  /// The next line into `line`; false at the end of the file. @throws InvalidArgument naming the
  /// file, the line number and the cap when a line is longer than limits.max_line_bytes or the file
  /// grows past limits.max_file_bytes while read, and when a read fails.
  bool next(std::string& line);

  /// The number (from 1) of the line `next` returned last.
  size_t lineNumber() const { return line_number_; }

  /// Whether the line `next` returned last ended with '\n' (a writer killed mid-line leaves a last
  /// line without it).
  bool lineTerminated() const { return terminated_; }

  const std::string& filename() const { return filename_; }

 private:
  bool fill();

  std::string filename_;
  RecordFileLimits limits_;
  int fd_ = -1;
  std::string buffer_;
  size_t begin_ = 0;  // first unread byte of buffer_
  std::uint64_t bytes_read_ = 0;
  size_t line_number_ = 0;
  bool terminated_ = true;
  bool at_end_ = false;
};

/// Whether `filename` names anything (a file, a folder, a FIFO, a device; links followed): a
/// missing record file counts as empty, anything else present is opened by RecordFileReader and
/// refused there when it is not a regular file.
bool recordFileExists(const std::string& filename);

}  // namespace aonav
