// SPDX-License-Identifier: Apache-2.0
#pragma once

// A file-size cap on the test process for one scope: writes past it fail with EFBIG (SIGXFSZ is
// ignored meanwhile), the way they fail on a full disk, without needing one.

#include <signal.h>
#include <sys/resource.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "support/error_message.hpp"

namespace aonav::testing {

class FileSizeCap {
 public:
  explicit FileSizeCap(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &saved_);
    previous_handler_ = ::signal(SIGXFSZ, SIG_IGN);
    rlimit cap = saved_;
    cap.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &cap);
  }
  ~FileSizeCap() {
    ::setrlimit(RLIMIT_FSIZE, &saved_);
    ::signal(SIGXFSZ, previous_handler_);
  }
  FileSizeCap(const FileSizeCap&) = delete;
  FileSizeCap& operator=(const FileSizeCap&) = delete;

 private:
  rlimit saved_{};
  void (*previous_handler_)(int) = nullptr;
};

/// The message of the InvalidArgument `write` throws while writes past `cap` bytes fail, or ""
/// when it throws none.
inline std::string failureUnderCap(rlim_t cap, const std::function<void()>& write) {
  const FileSizeCap limit(cap);
  return message(write);
}

/// Files under `folder` whose name holds ".tmp" (temporaries a failed write left behind).
inline std::vector<std::string> temporariesUnder(const std::filesystem::path& folder) {
  std::vector<std::string> found;
  if (!std::filesystem::is_directory(folder)) return found;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(folder)) {
    if (entry.path().filename().string().find(".tmp") != std::string::npos) found.push_back(entry.path().string());
  }
  return found;
}

/// The bytes of `file` ("" when it cannot be read).
inline std::string contentOf(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace aonav::testing
