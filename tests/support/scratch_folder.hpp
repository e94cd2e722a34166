// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <utility>

#include <gtest/gtest.h>

namespace aonav::testing {

/// `name` in the system's temporary folder, removed first (with all below it) when it exists.
inline std::filesystem::path freshTempPath(const std::string& name) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(path);
  return path;
}

/// A fixture with a fresh folder per test (`folder_`, named after `prefix`, the pid and the test),
/// removed afterwards.
class ScratchFolderTest : public ::testing::Test {
 protected:
  explicit ScratchFolderTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    folder_ = std::filesystem::temp_directory_path() /
              (prefix_ + "_" + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(folder_);
    std::filesystem::create_directories(folder_);
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }
  std::filesystem::path folder_;

 private:
  std::string prefix_;
};

}  // namespace aonav::testing
