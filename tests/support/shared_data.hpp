// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <filesystem>
#include <string>

namespace aonav::testing {

/// Path of a file under ../shared/data, or empty when the optional real data is absent.
inline std::string sharedDataPath(const std::string& relative) {
  const std::filesystem::path path = std::filesystem::path(AONAV_SHARED_DATA_DIR) / relative;
  return std::filesystem::exists(path) ? path.string() : std::string();
}

}  // namespace aonav::testing

/// Skips the current test with a message when a real-data file is absent.
#define AONAV_REQUIRE_SHARED_DATA(var, relative)                                      \
  const std::string var = ::aonav::testing::sharedDataPath(relative);                \
  if (var.empty()) {                                                                  \
    GTEST_SKIP() << "real data ../shared/data/" << (relative)                         \
                 << " is absent; this test runs only where it is installed";          \
  }
