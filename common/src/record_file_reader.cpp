// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/record_file_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "aonav/common/errors.hpp"

namespace aonav {

namespace {
constexpr size_t kChunkBytes = 1u << 20;
}  // namespace

RecordFileReader::RecordFileReader(const std::string& filename, RecordFileLimits limits)
    : filename_(filename), limits_(std::move(limits)) {
  // O_NONBLOCK: opening a FIFO without a writer would otherwise block forever; the descriptor's
  // own type is checked, so a file swapped after a path check cannot slip through.
  fd_ = ::open(filename.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int error = errno;
    throw InvalidArgument(filename + ": cannot open the record file: " + std::strerror(error));
  }
  struct stat status {};
  if (::fstat(fd_, &status) != 0) {
    const int error = errno;
    ::close(fd_);
    throw InvalidArgument(filename + ": cannot read the record file: " + std::strerror(error));
  }
  if (!S_ISREG(status.st_mode)) {
    ::close(fd_);
    throw InvalidArgument(
        filename + ": not a regular file (a folder, FIFO or device); a record file must be one");
  }
  if (static_cast<std::uint64_t>(status.st_size) > limits_.max_file_bytes) {
    ::close(fd_);
    throw InvalidArgument(filename + ": " + std::to_string(status.st_size) +
                          " bytes is more than " + limits_.file_limit_name + " = " +
                          std::to_string(limits_.max_file_bytes) + " bytes");
  }
  const int flags = ::fcntl(fd_, F_GETFL);
  if (flags >= 0) ::fcntl(fd_, F_SETFL, flags & ~O_NONBLOCK);
}

RecordFileReader::~RecordFileReader() {
  if (fd_ >= 0) ::close(fd_);
}

bool RecordFileReader::fill() {
  if (at_end_) return false;
  if (begin_ > 0) {
    buffer_.erase(0, begin_);
    begin_ = 0;
  }
  const size_t old_size = buffer_.size();
  buffer_.resize(old_size + kChunkBytes);
  ssize_t n = 0;
  do {
    n = ::read(fd_, buffer_.data() + old_size, kChunkBytes);
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    const int error = errno;
    buffer_.resize(old_size);
    throw InvalidArgument(filename_ + ": cannot read the record file: " + std::strerror(error));
  }
  buffer_.resize(old_size + static_cast<size_t>(n));
  if (n == 0) {
    at_end_ = true;
    return false;
  }
  bytes_read_ += static_cast<std::uint64_t>(n);
  if (bytes_read_ > limits_.max_file_bytes) {
    throw InvalidArgument(filename_ + ": grew past " + limits_.file_limit_name + " = " +
                          std::to_string(limits_.max_file_bytes) + " bytes while being read");
  }
  return true;
}

bool RecordFileReader::next(std::string& line) {
  size_t scanned = begin_;
  for (;;) {
    const size_t newline = buffer_.find('\n', scanned);
    const size_t end = newline == std::string::npos ? buffer_.size() : newline;
    if (end - begin_ > limits_.max_line_bytes) {
      throw InvalidArgument(filename_ + ": line " + std::to_string(line_number_ + 1) +
                            " is longer than " + limits_.line_limit_name + " = " +
                            std::to_string(limits_.max_line_bytes) + " bytes");
    }
    if (newline != std::string::npos) {
      line.assign(buffer_, begin_, newline - begin_);
      begin_ = newline + 1;
      ++line_number_;
      terminated_ = true;
      return true;
    }
    const size_t pending = buffer_.size() - begin_;
    if (!fill()) {
      if (pending == 0) return false;
      line.assign(buffer_, begin_, pending);
      begin_ = buffer_.size();
      ++line_number_;
      terminated_ = false;
      return true;
    }
    scanned = pending;  // fill() moved the unread bytes to the front
  }
}

bool recordFileExists(const std::string& filename) {
  struct stat status {};
  return ::stat(filename.c_str(), &status) == 0;
}

}  // namespace aonav
