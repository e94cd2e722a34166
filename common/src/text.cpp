// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/text.hpp"

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/json_nesting.hpp"

namespace aonav {

std::vector<double> parseNumbers(const std::string& text, const std::string& where, size_t expected) {
  std::istringstream in(text);
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    double value = 0.0;
    try {
      size_t used = 0;
      value = std::stod(token, &used);
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::out_of_range&) {
      throw InvalidArgument(where + ": \"" + shortPrefix(token) + "\" is out of the range of a double");
    } catch (const std::exception&) {
      throw InvalidArgument(where + ": \"" + shortPrefix(token) + "\" is not a number");
    }
    // "nan" and "inf" parse as doubles, but no pose, point, size or matrix entry may be one.
    if (!std::isfinite(value)) {
      throw InvalidArgument(where + ": \"" + shortPrefix(token) + "\" is not a finite number");
    }
    values.push_back(value);
  }
  if (expected != 0 && values.size() != expected) {
    throw InvalidArgument(where + ": expected " + std::to_string(expected) + " numbers, found " +
                          std::to_string(values.size()));
  }
  return values;
}

namespace {

// A file to read whole must be a regular file: opening a FIFO blocks forever and a device
// (/dev/zero, /dev/urandom) never ends.
void requireRegularFile(const std::string& filename) {
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(filename, error);
  if (error || !std::filesystem::exists(status)) throw InvalidArgument(filename + ": cannot open file: no such file");
  if (!std::filesystem::is_regular_file(status)) {
    throw InvalidArgument(filename + ": not a regular file (a folder, FIFO or device)");
  }
}

// Text files aonav reads without a limit of their own (case files, prompts).
constexpr std::uint64_t kDefaultMaxTextFileBytes = 1ull << 30;

}  // namespace

std::string readTextFile(const std::string& filename) {
  return readTextFile(filename, kDefaultMaxTextFileBytes, "the text file size limit (1 GiB)");
}

std::string readTextFile(const std::string& filename, std::uint64_t max_bytes, const std::string& limit_name) {
  requireRegularFile(filename);
  std::ifstream in(filename, std::ios::binary);
  if (!in) throw InvalidArgument(filename + ": cannot open file");
  std::error_code error;
  const auto size = std::filesystem::file_size(filename, error);
  if (error) throw InvalidArgument(filename + ": cannot read file: " + error.message());
  if (size > max_bytes) {
    throw InvalidArgument(filename + ": " + std::to_string(size) + " bytes is more than " + limit_name + " = " +
                          std::to_string(max_bytes));
  }
  std::string text(static_cast<size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  if (in.bad() || static_cast<std::uint64_t>(in.gcount()) != size) {
    throw InvalidArgument(filename + ": cannot read file (it changed while being read)");
  }
  return text;
}

void requireJsonNesting(const std::string& text, const std::string& source, size_t max_depth) {
  if (const std::optional<size_t> at = jsonNestingExceeded(text, max_depth)) {
    throw InvalidArgument(source + ": JSON nests deeper than " + std::to_string(max_depth) + " levels (at byte " +
                          std::to_string(*at) + ")");
  }
}

std::string shortPrefix(const std::string& value, size_t max_chars) {
  size_t cut = value.size();
  if (cut > max_chars) {
    cut = max_chars;
    while (cut > 0 && (static_cast<unsigned char>(value[cut]) & 0xC0) == 0x80) --cut;  // whole UTF-8 characters
  }
  // Control bytes are shown as \xNN: a NUL would end the message for C callers, and a newline or an
  // escape sequence from a hostile file must not reach the terminal.
  std::string shown;
  shown.reserve(cut);
  for (size_t i = 0; i < cut; ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    if (c < 0x20 || c == 0x7f) {
      static const char kHex[] = "0123456789abcdef";
      shown += "\\x";
      shown += kHex[c >> 4];
      shown += kHex[c & 15];
    } else {
      shown += value[i];
    }
  }
  if (cut < value.size()) shown += "... (" + std::to_string(value.size()) + " bytes)";
  return shown;
}

namespace {

// The length of the well-formed UTF-8 sequence at `text[i]`, or 0 when there is none (RFC 3629,
// Unicode table 3-7: the second byte's range depends on the first).
size_t utf8SequenceLength(const std::string& text, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char c = byte(i);
  if (c < 0x80) return 1;
  size_t length = 0;
  unsigned char low = 0x80, high = 0xBF;  // the allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    length = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    length = 3;
    if (c == 0xE0) low = 0xA0;   // no overlong forms
    if (c == 0xED) high = 0x9F;  // no surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    length = 4;
    if (c == 0xF0) low = 0x90;
    if (c == 0xF4) high = 0x8F;  // nothing past U+10FFFF
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  if (byte(i + 1) < low || byte(i + 1) > high) return 0;
  for (size_t k = 2; k < length; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  }
  return length;
}

}  // namespace

std::string validUtf8(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size();) {
    const size_t length = utf8SequenceLength(text, i);
    if (length == 0) {
      out += "\xEF\xBF\xBD";  // U+FFFD REPLACEMENT CHARACTER
      ++i;
    } else {
      out.append(text, i, length);
      i += length;
    }
  }
  return out;
}

namespace {

std::string reason(int error) { return std::strerror(error); }

// Writes all of `size` bytes; returns 0 or the errno of the first failed write (a zero-byte write
// counts as ENOSPC: the kernel reports a full device that way on some file systems).
int writeAll(int fd, const char* data, size_t size) {
  size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd, data + written, size - written);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    if (n == 0) return ENOSPC;
    written += static_cast<size_t>(n);
  }
  return 0;
}

int syncFile(int fd) {
  while (::fsync(fd) != 0) {
    if (errno != EINTR) return errno;
  }
  return 0;
}

// Syncs the folder holding `filename`, so a rename or a new file survives a power cut. File systems
// that cannot sync a folder (EINVAL) make their own guarantees.
int syncParentFolder(const std::string& filename) {
  std::string folder = std::filesystem::path(filename).parent_path().string();
  if (folder.empty()) folder = ".";
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno;
  int error = syncFile(fd);
  if (error == EINVAL) error = 0;
  ::close(fd);
  return error;
}

std::atomic<unsigned> temporary_counter{0};

}  // namespace

void writeFileAtomic(const std::string& filename, const std::string& bytes) {
  // A unique temporary name: two writers of one file never share (and truncate) a temporary.
  std::string temporary;
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {
    temporary = filename + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(temporary_counter++);
    fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && (errno != EEXIST || attempt > 100)) {
      throw InvalidArgument(filename + ": cannot write file: " + reason(errno));
    }
  }
  int error = writeAll(fd, bytes.data(), bytes.size());
  if (error == 0) error = syncFile(fd);
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) {
    ::unlink(temporary.c_str());
    throw InvalidArgument(filename + ": cannot write file (" + std::to_string(bytes.size()) +
                          " bytes; nothing replaced): " + reason(error));
  }
  if (std::rename(temporary.c_str(), filename.c_str()) != 0) {
    error = errno;
    ::unlink(temporary.c_str());
    throw InvalidArgument(filename + ": cannot replace file: " + reason(error));
  }
  error = syncParentFolder(filename);
  if (error != 0) throw InvalidArgument(filename + ": written, but its folder cannot be synced: " + reason(error));
}

void writeTextFileAtomic(const std::string& filename, const std::string& text) { writeFileAtomic(filename, text); }

namespace {

// A record file aonav appends to or cuts is never reached through a symbolic link: a link planted in
// the output folder would make it write to a file anywhere (issue 27).
[[noreturn]] void refuseLink(const std::string& filename) {
  throw InvalidArgument(filename + ": is a symbolic link; aonav appends to and cuts only regular files in its "
                        "output folder (a link could write elsewhere): replace it with the file itself");
}

}  // namespace

void appendFileDurably(const std::string& filename, const std::string& bytes) {
  const bool existed = std::filesystem::exists(filename);
  const int fd = ::open(filename.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd < 0 && errno == ELOOP) refuseLink(filename);
  if (fd < 0) throw InvalidArgument(filename + ": cannot append to file: " + reason(errno));
  struct stat before {};
  if (::fstat(fd, &before) != 0) {
    const int error = errno;
    ::close(fd);
    throw InvalidArgument(filename + ": cannot append to file: " + reason(error));
  }
  int error = writeAll(fd, bytes.data(), bytes.size());
  if (error == 0) error = syncFile(fd);
  if (error != 0) {
    // Cut a partial record away (fails closed: if even that fails, the message says so).
    const bool cut = ::ftruncate(fd, before.st_size) == 0 && syncFile(fd) == 0;
    ::close(fd);
    throw InvalidArgument(filename + ": cannot append " + std::to_string(bytes.size()) + " bytes: " + reason(error) +
                          (cut ? " (the file keeps its previous " + std::to_string(before.st_size) + " bytes)"
                               : " (and the partial write could not be cut away)"));
  }
  if (::close(fd) != 0) throw InvalidArgument(filename + ": cannot append to file: " + reason(errno));
  if (!existed) {
    error = syncParentFolder(filename);
    if (error != 0) throw InvalidArgument(filename + ": created, but its folder cannot be synced: " + reason(error));
  }
}

void createFolders(const std::string& folder) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw InvalidArgument(folder + ": cannot create folder: " + error.message());
}

std::uint64_t truncateTornLastLine(const std::string& filename) {
  const int fd = ::open(filename.c_str(), O_RDWR | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    if (errno == ENOENT) return 0;
    if (errno == ELOOP) refuseLink(filename);
    if (errno == EISDIR) {
      throw InvalidArgument(filename + ": not a regular file (a folder, FIFO or device); a record file must be one");
    }
    throw InvalidArgument(filename + ": cannot open file: " + reason(errno));
  }
  struct stat info {};
  if (::fstat(fd, &info) != 0) {
    const int error = errno;
    ::close(fd);
    throw InvalidArgument(filename + ": cannot read file: " + reason(error));
  }
  if (!S_ISREG(info.st_mode)) {
    ::close(fd);
    throw InvalidArgument(filename + ": not a regular file (a folder, FIFO or device); a record file must be one");
  }
  // Scan backwards for the last newline, a block at a time.
  const off_t size = info.st_size;
  off_t keep = 0;
  bool found = false;
  char block[4096];
  for (off_t end = size; end > 0 && !found;) {
    const off_t begin = end > static_cast<off_t>(sizeof(block)) ? end - static_cast<off_t>(sizeof(block)) : 0;
    const size_t length = static_cast<size_t>(end - begin);
    size_t got = 0;
    while (got < length) {
      const ssize_t n = ::pread(fd, block + got, length - got, begin + static_cast<off_t>(got));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const int error = n < 0 ? errno : EIO;
        ::close(fd);
        throw InvalidArgument(filename + ": cannot read file: " + reason(error));
      }
      got += static_cast<size_t>(n);
    }
    for (size_t i = length; i > 0; --i) {
      if (block[i - 1] == '\n') {
        keep = begin + static_cast<off_t>(i);
        found = true;
        break;
      }
    }
    end = begin;
  }
  if (keep == size) {
    ::close(fd);
    return 0;
  }
  int error = ::ftruncate(fd, keep) == 0 ? syncFile(fd) : errno;
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) throw InvalidArgument(filename + ": cannot cut its torn last line: " + reason(error));
  return static_cast<std::uint64_t>(size - keep);
}

}  // namespace aonav
