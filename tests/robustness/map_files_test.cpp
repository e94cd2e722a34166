// SPDX-License-Identifier: Apache-2.0
// Robustness: map files. Hostile OctoMap files (.bt, .ot) given to the commands that read them must
// be refused with exit 2 naming the file, within a time limit and a 2 GiB address-space cap.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "command_runner.hpp"
#include "support/shared_data.hpp"

namespace aonav::testing {
namespace {

CommandLimits mapLimits() { return CommandLimits{20.0, 2ull << 30, 0}; }

// A valid OcTree of 17 nodes written byte by byte in OctoMap's formats: a chain from the root down
// to one occupied voxel at the finest level (depth 16), the voxel just above the origin: child 7
// (+x +y +z) of the root, then child 0 at every level.
std::string chainBinaryData() {
  // Two bits per child, children 0-3 in the first byte, 4-7 in the second, low bits first:
  // 11 = inner node, 10 (bit 1 set) = occupied leaf.
  std::string data = {'\0', static_cast<char>(0xC0)};
  for (int depth = 1; depth < 16; ++depth) {
    data.push_back(static_cast<char>(depth < 15 ? 0x03 : 0x02));
    data.push_back('\0');
  }
  return data;
}

std::string binaryHeader(const std::string& size, const std::string& res) {
  return "# Octomap OcTree binary file\n# by the aonav robustness suite\nid OcTree\nsize " + size + "\nres " + res +
         "\ndata\n";
}

std::string chainBt() { return binaryHeader("17", "0.1") + chainBinaryData(); }

std::string chainOt() {
  std::string text = "# Octomap OcTree file\n# by the aonav robustness suite\nid OcTree\nsize 17\nres 0.1\ndata\n";
  for (int depth = 0; depth <= 16; ++depth) {
    const float log_odds = 2.0f;
    char value[sizeof(float)];
    std::memcpy(value, &log_odds, sizeof(float));
    text.append(value, sizeof(float));
    // One bit per existing child: child 7 of the root, then child 0.
    text.push_back(static_cast<char>(depth == 0 ? 0x80 : depth < 16 ? 0x01 : 0x00));
  }
  return text;
}

class MapFiles : public ::testing::Test {
 protected:
  void SetUp() override { writeWholeFile(path_file_, R"({"points": [[0, 0, 0], [1, 0, 0]]})"); }

  CommandResult check(const std::string& map) {
    return runAonav({"check", "--map", map, "--path", path_file_}, mapLimits());
  }
  CommandResult repair(const std::string& map) {
    return runAonav({"repair", "--map", map, "--path", path_file_}, mapLimits());
  }

  ScratchDirectory dir_;
  const std::string path_file_ = dir_ / "path.json";
};

// The control: the hand-written maps are valid, so a refusal below is about what was broken.
TEST_F(MapFiles, TheHandWrittenChainMapsAreAccepted) {
  for (const auto& [name, bytes] : {std::pair{"chain.bt", chainBt()}, std::pair{"chain.ot", chainOt()}}) {
    const std::string map = dir_ / name;
    writeWholeFile(map, bytes);
    const CommandResult r = check(map);
    EXPECT_FALSE(r.timed_out) << name << ": " << r.describe();
    EXPECT_EQ(r.signal, 0) << name << ": " << r.describe();
    EXPECT_NE(r.exit_code, 2) << name << ": " << r.describe();
    EXPECT_NE(r.out.find("collision_free"), std::string::npos) << name << ": " << r.out;
  }
}

TEST_F(MapFiles, ATruncatedOtIsRefused) {
  const std::string whole = chainOt();
  const size_t data_start = whole.find("data\n") + 5;
  for (size_t keep : {data_start, data_start + 3, data_start + 5, whole.size() - 1}) {
    const std::string map = dir_ / ("cut" + std::to_string(keep) + ".ot");
    writeWholeFile(map, whole.substr(0, keep));
    // Cut right after the header, the data holds no node at all; anywhere later, a node is cut.
    EXPECT_REFUSED(check(map), keep == data_start ? map + ": header size = 17 nodes, but the data holds 0"
                                                  : map + ": truncated");
  }
}

TEST_F(MapFiles, ATruncatedBtIsRefused) {
  const std::string whole = chainBt();
  const std::string map = dir_ / "cut.bt";
  writeWholeFile(map, whole.substr(0, whole.size() - 3));
  EXPECT_REFUSED(check(map), map + ": truncated");
}

TEST_F(MapFiles, FiftyKilobytesOfGarbageOtIsRefusedWithoutGrowing) {
  std::mt19937 random(11);
  std::string garbage(50 * 1024, '\0');
  for (char& c : garbage) c = static_cast<char>(random());
  const std::string map = dir_ / "garbage.ot";
  writeWholeFile(map, "# Octomap OcTree file\nid OcTree\nsize 1000\nres 0.1\ndata\n" + garbage);
  EXPECT_REFUSED(check(map), map);
}

TEST_F(MapFiles, ABtWithAValidHeaderAndFFDataIsRefused) {
  const std::string map = dir_ / "ff.bt";
  // 1 MB of 0xFF: every node has eight inner children, so OctoMap recurses 500,000 levels deep.
  writeWholeFile(map, binaryHeader("532566", "0.08") + std::string(1 << 20, '\xff'));
  EXPECT_REFUSED(check(map), map);
  EXPECT_REFUSED(repair(map), map);
}

TEST_F(MapFiles, ANodeCountThatDisagreesWithTheDataIsRefused) {
  const std::string map = dir_ / "size.bt";
  writeWholeFile(map, binaryHeader("1000", "0.1") + chainBinaryData());
  EXPECT_REFUSED(check(map), "header size = 1000");
  const std::string ot = dir_ / "size.ot";
  std::string text = chainOt();
  text.replace(text.find("size 17"), 7, "size 99");
  writeWholeFile(ot, text);
  EXPECT_REFUSED(check(ot), "header size = 99");
}

TEST_F(MapFiles, BytesAfterTheTreeAreRefused) {
  const std::string map = dir_ / "trailing.bt";
  writeWholeFile(map, chainBt() + "extra");
  EXPECT_REFUSED(check(map), map + ": 5 bytes after the end of the tree data");
}

TEST_F(MapFiles, AResolutionOutsideTheIndoorRangeIsRefused) {
  // A sample of the CLI path; tests/perception/map_io_test.cpp checks more values in-process.
  for (const char* res : {"1e-9", "nan", "1e6", "0.1x"}) {
    const std::string map = dir_ / (std::string("res_") + res + ".bt");
    writeWholeFile(map, binaryHeader("17", res) + chainBinaryData());
    const CommandResult r = check(map);
    EXPECT_REFUSED(r, map);
    EXPECT_REFUSED(r, "header res = ");
  }
}

TEST_F(MapFiles, AnOtOfAnotherTreeTypeOrWithANonFiniteValueIsRefused) {
  std::string color = chainOt();
  color.replace(color.find("id OcTree"), 9, "id ColorOcTree");
  const std::string color_map = dir_ / "color.ot";
  writeWholeFile(color_map, color);
  EXPECT_REFUSED(check(color_map), "header id = ColorOcTree");

  std::string nan_value = chainOt();
  const size_t leaf = nan_value.size() - 5;  // the last node: float then child byte
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan_value[leaf], &nan, sizeof(float));
  const std::string nan_map = dir_ / "nan.ot";
  writeWholeFile(nan_map, nan_value);
  EXPECT_REFUSED(check(nan_map), nan_map + ": corrupt tree data");
}

// geb079 with its header resolution replaced by 1e-9: the map shrinks to nanometres and a path
// through its walls came out collision free.
TEST_F(MapFiles, TheFreiburgMapWithANanometreResolutionIsRefused) {
  AONAV_REQUIRE_SHARED_DATA(real, "octomap/geb079.bt");
  std::string bytes = readWholeFile(real);
  const size_t at = bytes.find("\nres 0.08\n");
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at, 10, "\nres 1e-9\n");
  const std::string map = dir_ / "geb079_nano.bt";
  writeWholeFile(map, bytes);
  writeWholeFile(path_file_, R"({"points": [[0, 0, 0], [6, 0.5, 0], [12, -0.5, 0]]})");
  EXPECT_REFUSED(check(map), "header res = 1e-09");

  // The control: the original map still reads, and the same path collides there.
  const CommandResult original = check(real);
  EXPECT_EQ(original.signal, 0) << original.describe();
  EXPECT_NE(original.out.find("\"collision_free\": false"), std::string::npos) << original.out;
}

}  // namespace
}  // namespace aonav::testing
