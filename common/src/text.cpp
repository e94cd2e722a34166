// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/text.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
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
    try {
      size_t used = 0;
      values.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      throw InvalidArgument(where + ": \"" + token + "\" is not a number");
    }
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
