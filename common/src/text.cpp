// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/text.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

#include "aonav/common/errors.hpp"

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

std::string readTextFile(const std::string& filename) {
  std::ifstream in(filename, std::ios::binary);
  if (!in) throw InvalidArgument(filename + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InvalidArgument(filename + ": cannot read file");
  return text.str();
}

std::string readTextFile(const std::string& filename, std::uint64_t max_bytes, const std::string& limit_name) {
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
  size_t depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        throw InvalidArgument(source + ": JSON nests deeper than " + std::to_string(max_depth) +
                              " levels (at byte " + std::to_string(i) + ")");
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

std::string shortPrefix(const std::string& value, size_t max_chars) {
  if (value.size() <= max_chars) return value;
  size_t cut = max_chars;
  while (cut > 0 && (static_cast<unsigned char>(value[cut]) & 0xC0) == 0x80) --cut;  // whole UTF-8 characters
  return value.substr(0, cut) + "... (" + std::to_string(value.size()) + " bytes)";
}

void writeTextFileAtomic(const std::string& filename, const std::string& text) {
  const std::string temporary = filename + ".tmp";
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InvalidArgument(filename + ": cannot write file: " + std::strerror(errno));
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = errno;
      ::close(fd);
      std::remove(temporary.c_str());
      throw InvalidArgument(filename + ": cannot write file: " + std::strerror(error));
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced || std::rename(temporary.c_str(), filename.c_str()) != 0) {
    const int error = errno;
    std::remove(temporary.c_str());
    throw InvalidArgument(filename + ": cannot replace file: " + std::strerror(error));
  }
}

}  // namespace aonav
