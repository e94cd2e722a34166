// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/output_paths.hpp"

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "support/error_message.hpp"

namespace aonav {
namespace {

namespace fs = std::filesystem;

using testing::message;

TEST(FileNameComponent, AcceptsIdsAsAonavWritesThem) {
  for (const std::string& name : std::vector<std::string>{"000017", "ep_3.a-b", "a..b", "x y", std::string(kMaxFileNameComponentBytes, 'a')}) {
    EXPECT_EQ(fileNameComponentProblem(name), "") << name;
  }
}

TEST(FileNameComponent, RefusesSeparatorsDotsEmptyLongAndUnprintableNames) {
  for (const std::string& name : std::vector<std::string>{"", ".", "..", "...", "../../etc", "/tmp/x", "a/b", "a\\b", "a\nb", std::string("a\0b", 3),
                                 "caf\xc3\xa9", "\x1b[31m", std::string(kMaxFileNameComponentBytes + 1, 'a')}) {
    EXPECT_NE(fileNameComponentProblem(name), "") << name;
  }
}

TEST(FileNameComponent, TheErrorNamesWhereAndTheValueEscaped) {
  const std::string why = message([] { requireFileNameComponent("../x\n", "labels.jsonl:3: location_id"); });
  EXPECT_NE(why.find("labels.jsonl:3: location_id = \"../x\\x0a\""), std::string::npos) << why;
  EXPECT_NE(why.find("separator"), std::string::npos) << why;
  EXPECT_EQ(why.find('\n'), std::string::npos) << why;
}

class PathUnder : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("aonav_path_under_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "out" / "views");
    fs::create_directories(root_ / "elsewhere");
  }
  void TearDown() override { fs::remove_all(root_); }
  std::string out() const { return (root_ / "out").string(); }
  fs::path root_;
};

TEST_F(PathUnder, JoinsAPathThatStaysInside) {
  EXPECT_EQ(pathUnder(out(), "views/000001"), (fs::path(out()) / "views/000001").string());
  EXPECT_EQ(pathUnder(out(), "views/new/deeper/x.npy"), (fs::path(out()) / "views/new/deeper/x.npy").string());
  EXPECT_EQ(pathUnder(out() + "/", "a"), (fs::path(out() + "/") / "a").string());
}

TEST_F(PathUnder, RefusesAbsoluteClimbingAndEmptyPaths) {
  for (const std::string rel : {"/tmp/x", "../x", "views/../../x", "views/../..", "", ".", "views/.."}) {
    const std::string why = message([&] { pathUnder(out(), rel); });
    EXPECT_NE(why.find("the output folder is " + out()), std::string::npos) << rel << ": " << why;
  }
}

TEST_F(PathUnder, RefusesAPathThatLeavesThroughALink) {
  fs::create_directory_symlink(root_ / "elsewhere", root_ / "out" / "views" / "link");
  const std::string why = message([&] { pathUnder(out(), "views/link/x.npy"); });
  EXPECT_NE(why.find("links resolved"), std::string::npos) << why;
  // A link to a folder inside is fine.
  fs::create_directories(root_ / "out" / "real");
  fs::create_directory_symlink(root_ / "out" / "real", root_ / "out" / "inner");
  EXPECT_NO_THROW(pathUnder(out(), "inner/x.npy"));
}

TEST_F(PathUnder, AnOutputFolderReachedThroughALinkStillWorks) {
  fs::create_directory_symlink(root_ / "out", root_ / "out_link");
  EXPECT_NO_THROW(pathUnder((root_ / "out_link").string(), "views/x"));
}

}  // namespace
}  // namespace aonav
