// SPDX-License-Identifier: Apache-2.0
// Every file perception writes (maps, pictures, observation folders) fails as a named error when the
// disk is full, and a file already at the target stays whole (issue 11, item 1). The full disk is a
// file-size cap on this process: writes past it fail with EFBIG.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/frame_sequence.hpp"
#include "aonav/perception/map_io.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/perception/top_down_image.hpp"
#include "support/file_size_cap.hpp"
#include "support/scratch_folder.hpp"

namespace aonav::perception {
namespace {

namespace fs = std::filesystem;
using aonav::testing::failureUnderCap;
using aonav::testing::FileSizeCap;
using aonav::testing::temporariesUnder;
using aonav::testing::contentOf;

class PerceptionWrites : public aonav::testing::ScratchFolderTest {
 protected:
  PerceptionWrites() : ScratchFolderTest("aonav_perception_writes") {}

  // `write` under a cap of `cap` bytes fails naming `file`, which keeps its old content, and
  // leaves no temporary behind; without the cap it replaces the file.
  void expectFailsWhole(const std::string& file, std::uint64_t cap, const std::function<void()>& write) {
    const std::string old_content = "old content that must survive";
    std::ofstream(file, std::ios::binary) << old_content;
    const std::string why = failureUnderCap(cap, write);
    EXPECT_NE(why.find(file), std::string::npos) << "no error naming " << file << ": \"" << why << "\"";
    EXPECT_NE(why.find(std::strerror(EFBIG)), std::string::npos) << why;
    EXPECT_EQ(contentOf(file), old_content) << file << " was damaged";
    EXPECT_TRUE(temporariesUnder(folder_).empty());
    write();
    EXPECT_GT(fs::file_size(file), cap) << file;
  }
  std::string file(const std::string& name) const { return (folder_ / name).string(); }
};

octomap::OcTree noisyTree() {
  octomap::OcTree tree(0.05);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 20000; ++i) tree.updateNode(u(rng), u(rng), u(rng), i % 3 != 0);
  return tree;
}

RgbImage noisyImage(int size) {
  RgbImage image(size, size, 3);
  std::mt19937 rng(4);
  for (auto& v : image.data) v = static_cast<std::uint8_t>(rng());
  return image;
}

TEST_F(PerceptionWrites, AMapThatDoesNotFitIsANamedErrorAndTheOldMapStays) {
  const octomap::OcTree tree = noisyTree();
  for (const char* name : {"map.bt", "map.ot"}) {
    expectFailsWhole(file(name), 10000, [&] { writeOcTree(tree, file(name)); });
    EXPECT_NO_THROW(readOcTree(file(name))) << name;
  }
}

TEST_F(PerceptionWrites, APictureThatDoesNotFitIsANamedErrorAndTheOldPictureStays) {
  const RgbImage rgb = noisyImage(200);
  expectFailsWhole(file("rgb.png"), 10000, [&] { writeRgbPng(rgb, file("rgb.png")); });
  DepthImage depth(200, 200, 1);
  std::mt19937 rng(5);
  for (auto& d : depth.data) d = 0.5f + static_cast<float>(rng() % 4000) / 1000.0f;
  expectFailsWhole(file("depth.png"), 10000, [&] { writeDepthPng(depth, file("depth.png"), 0.001); });
  const octomap::OcTree tree = noisyTree();
  TopDownOptions options;
  options.title = "full disk";
  expectFailsWhole(file("topdown.png"), 5000, [&] { writeTopDownPng(tree, options, {}, file("topdown.png")); });
}

TEST_F(PerceptionWrites, AnObservationThatDoesNotFitIsANamedErrorAndItsOldIndexStays) {
  Observation observation;
  ObservationView view;
  view.direction = ViewDirection::kFront;
  view.intrinsics = CameraIntrinsics::fromHfov(64, 64, 1.5707963);
  observation.views.push_back(view);
  const std::string folder = file("views");
  fs::create_directories(folder);
  const std::string index = (fs::path(folder) / "observation.json").string();
  expectFailsWhole(index, 100, [&] { writeObservation(observation, folder); });
}

TEST_F(PerceptionWrites, AnObservationWhosePictureDoesNotFitNamesItAndWritesNoIndex) {
  Observation observation;
  ObservationView view;
  view.direction = ViewDirection::kFront;
  view.intrinsics = CameraIntrinsics::fromHfov(64, 64, 1.5707963);
  view.rgb = noisyImage(64);
  observation.views.push_back(view);
  const std::string folder = file("views");
  std::string why;
  {
    const FileSizeCap limit(2000);
    try {
      writeObservation(observation, folder);
    } catch (const InvalidArgument& e) {
      why = e.what();
    }
  }
  EXPECT_NE(why.find("front.rgb.png"), std::string::npos) << why;
  EXPECT_FALSE(fs::exists(fs::path(folder) / "observation.json"));
  EXPECT_TRUE(temporariesUnder(folder_).empty());
}

}  // namespace
}  // namespace aonav::perception
