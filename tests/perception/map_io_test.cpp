// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/map_io.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "support/octree_voxels.hpp"
#include "support/shared_data.hpp"

namespace aonav::perception {
namespace {

std::string tempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("aonav_map_io_" + name)).string();
}

TEST(MapIo, BinaryRoundTripKeepsOccupancy) {
  octomap::OcTree tree(0.1);
  for (int i = 0; i < 20; ++i) tree.updateNode(0.1 * i, 0.0, 0.5, true);
  for (int i = 0; i < 20; ++i) tree.updateNode(0.1 * i, 1.0, 0.5, false);
  const std::string file = tempPath("roundtrip.bt");
  writeOcTree(tree, file);
  const auto back = readOcTree(file);
  const auto agreement = aonav::testing::compareVoxels(tree, *back);
  EXPECT_EQ(agreement.occupied_both, 20u);
  EXPECT_EQ(agreement.free_both, 20u);
  std::filesystem::remove(file);
}

TEST(MapIo, FullProbabilityRoundTrip) {
  octomap::OcTree tree(0.05);
  tree.updateNode(1.0, 2.0, 0.3, true);
  const std::string file = tempPath("roundtrip.ot");
  writeOcTree(tree, file);
  const auto back = readOcTree(file);
  const auto* node = back->search(1.0, 2.0, 0.3);
  ASSERT_NE(node, nullptr);
  EXPECT_NEAR(node->getLogOdds(), tree.search(1.0, 2.0, 0.3)->getLogOdds(), 1e-6);
  std::filesystem::remove(file);
}

TEST(MapIo, BadFilesAreNamedErrors) {
  EXPECT_THROW(readOcTree("/nonexistent/map.bt"), InvalidArgument);
  const std::string garbage = tempPath("garbage.bt");
  std::ofstream(garbage) << "hello";
  try {
    readOcTree(garbage);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(garbage), std::string::npos);
  }
  std::filesystem::remove(garbage);
  const std::string wrong_ext = tempPath("map.png");
  std::ofstream(wrong_ext) << "x";
  EXPECT_THROW(readOcTree(wrong_ext), InvalidArgument);
  std::filesystem::remove(wrong_ext);
}

TEST(MapIo, ReadsTheRealFreiburgMap) {
  AONAV_REQUIRE_SHARED_DATA(file, "octomap/geb079.bt");
  const auto tree = readOcTree(file);
  EXPECT_NEAR(tree->getResolution(), 0.08, 1e-9);
  EXPECT_GT(tree->getNumLeafNodes(), 100000u);
  EXPECT_TRUE(aonav::testing::innerOccupancyConsistent(*tree));
}

}  // namespace
}  // namespace aonav::perception
