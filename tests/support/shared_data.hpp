// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

namespace aonav::testing {

/// The folder of the optional real data sets: $AONAV_SHARED_DATA_DIR when set (point it at a missing
/// folder to run a suite as a fresh clone without ../shared runs it), else the configured one
/// (CMake's AONAV_SHARED_DATA_DIR, ../shared/data beside the checkout by default).
inline std::filesystem::path sharedDataDir() {
  const char* from_environment = std::getenv("AONAV_SHARED_DATA_DIR");
  if (from_environment != nullptr && *from_environment != '\0') return from_environment;
  return AONAV_SHARED_DATA_DIR;
}

/// Path of a file under the real-data folder, or empty when the optional real data is absent.
inline std::string sharedDataPath(const std::string& relative) {
  const std::filesystem::path path = sharedDataDir() / relative;
  return std::filesystem::exists(path) ? path.string() : std::string();
}

}  // namespace aonav::testing

/// Skips the current test with a message when a real-data file is absent.
#define AONAV_REQUIRE_SHARED_DATA(var, relative)                                               \
  const std::string var = ::aonav::testing::sharedDataPath(relative);                         \
  if (var.empty()) {                                                                           \
    GTEST_SKIP() << "real data " << (::aonav::testing::sharedDataDir() / (relative)).string() \
                 << " is absent; this test runs only where it is installed";                   \
  }
