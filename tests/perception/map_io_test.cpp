// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/map_io.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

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

// Every strict prefix of a real written map is refused (not a smaller map), and the whole file
// reads back to the same tree: the reader never trusts bytes that are not there.
TEST(MapIo, EveryTruncationOfAWrittenMapIsRefused) {
  octomap::OcTree tree(0.1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int i = 0; i < 40; ++i) tree.updateNode(u(rng), u(rng), u(rng), i % 3 != 0);
  for (const auto& [ext, format] : {std::pair{".bt", MapFormat::kBinary}, std::pair{".ot", MapFormat::kFull}}) {
    const std::string file = tempPath(std::string("prefixes") + ext);
    writeOcTree(tree, file);
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::filesystem::remove(file);
    const auto whole = parseOcTree(bytes, format, "whole");
    octomap::OcTree binary(tree);  // what a .bt holds: the maximum-likelihood tree, pruned
    binary.toMaxLikelihood();
    binary.prune();
    EXPECT_EQ(whole->size(), format == MapFormat::kFull ? tree.size() : binary.size()) << ext;
    const size_t data = bytes.find("\ndata\n") + 6;
    for (size_t keep = data; keep < bytes.size(); ++keep) {
      EXPECT_THROW(parseOcTree(bytes.substr(0, keep), format, "prefix"), InvalidArgument) << ext << " " << keep;
    }
  }
}

// Random bytes after a valid header never crash, hang or grow without bound: each is refused or,
// rarely, a small valid tree whose node count is bounded by the bytes.
TEST(MapIo, RandomDataAfterAValidHeaderIsRefusedOrBounded) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 300; ++trial) {
    const bool binary = trial % 2 == 0;
    std::string bytes = binary ? "# Octomap OcTree binary file\nid OcTree\nsize 9\nres 0.1\ndata\n"
                               : "# Octomap OcTree file\nid OcTree\nsize 9\nres 0.1\ndata\n";
    const size_t n = 1 + rng() % 64;
    for (size_t i = 0; i < n; ++i) bytes.push_back(static_cast<char>(rng()));
    try {
      const auto tree = parseOcTree(bytes, binary ? MapFormat::kBinary : MapFormat::kFull, "random");
      EXPECT_EQ(tree->size(), 9u);
    } catch (const InvalidArgument&) {
    }
  }
}

TEST(MapIo, HeaderResolutionOutsideTheIndoorRangeIsRefused) {
  octomap::OcTree tree(0.1);
  tree.updateNode(0.5, 0.5, 0.5, true);
  const std::string file = tempPath("res.bt");
  writeOcTree(tree, file);
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(file);
  const size_t at = bytes.find("\nres 0.1\n");
  ASSERT_NE(at, std::string::npos);
  // Why `header_lines` in place of "res 0.1" is refused ("" when it is accepted).
  const auto refusalWith = [&](const std::string& header_lines) {
    std::string bad = bytes;
    bad.replace(at, 9, header_lines);
    try {
      parseOcTree(bad, MapFormat::kBinary, "map.bt");
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  for (const char* res : {"1e-9", "0.0009", "10.5", "-1", "nan", "1e999"}) {
    const std::string why = refusalWith(std::string("\nres ") + res + "\n");
    EXPECT_NE(why.find("header res"), std::string::npos) << res << ": \"" << why << "\"";
  }
  // Found by the hostile-input campaign: "res 0.1" then "res 5" read the map at 5 m voxels.
  for (const char* twice : {"\nres 0.1\nres 5\n", "\nres 0.1\nsize 1\n", "\nres 0.1\nid OcTree\n"}) {
    const std::string why = refusalWith(twice);
    EXPECT_NE(why.find("appears twice"), std::string::npos) << twice << ": \"" << why << "\"";
  }
  for (const char* res : {"0.001", "10", "0.05"}) {
    std::string good = bytes;
    good.replace(at, 9, std::string("\nres ") + res + "\n");
    EXPECT_NEAR(parseOcTree(good, MapFormat::kBinary, "map.bt")->getResolution(), std::stod(res), 1e-12);
  }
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
