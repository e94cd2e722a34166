// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/frame_sequence.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "support/scratch_folder.hpp"
#include "support/shared_data.hpp"

namespace aonav::perception {
namespace {

namespace fs = std::filesystem;

// Writes a tiny sequence in the 3DMatch layout: a camera 2 m in front of a wall.
fs::path writeSyntheticSequence(const std::string& name) {
  const fs::path dir = testing::freshTempPath("aonav_frames_" + name);
  fs::create_directories(dir / "seq-01");
  std::ofstream(dir / "camera-intrinsics.txt") << "20 0 15.5\n0 20 11.5\n0 0 1\n";
  for (int f = 0; f < 2; ++f) {
    DepthImage depth(32, 24, 1, 2.0f);
    depth.at(0, 0) = 0.0f;  // invalid pixel
    char stem[64];
    std::snprintf(stem, sizeof(stem), "frame-%06d", f);
    writeDepthPng(depth, (dir / "seq-01" / (std::string(stem) + ".depth.png")).string(), 0.001);
    std::ofstream(dir / "seq-01" / (std::string(stem) + ".pose.txt"))
        << "1 0 0 " << 0.1 * f << "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  return dir;
}

TEST(FrameSequence, ReadsTheLayoutAndBuildsAMap) {
  const fs::path dir = writeSyntheticSequence("ok");
  const FrameSequence seq(dir.string());
  ASSERT_EQ(seq.size(), 2u);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fx, 20.0);
  EXPECT_EQ(seq.intrinsics().width, 32);
  const DepthView view = seq.load(1);
  EXPECT_FLOAT_EQ(view.depth.at(5, 5), 2.0f);
  EXPECT_FLOAT_EQ(view.depth.at(0, 0), 0.0f);
  EXPECT_NEAR(view.X_WC.translation().x(), 0.1, 1e-12);
  OccupancyMapParams params;
  params.resolution = 0.1;
  OccupancyMapBuilder builder(params);
  const InsertStats stats = builder.insertViews({seq.load(0), view});
  EXPECT_EQ(stats.depth.zero, 2u);
  const auto* wall = builder.tree().search(0.0, 0.0, 2.0);
  ASSERT_NE(wall, nullptr);
  EXPECT_TRUE(builder.tree().isNodeOccupied(wall));
  fs::remove_all(dir);
}

TEST(FrameSequence, MissingPoseIsANamedError) {
  const fs::path dir = writeSyntheticSequence("nopose");
  fs::remove(dir / "seq-01" / "frame-000001.pose.txt");
  try {
    FrameSequence seq(dir.string());
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("frame-000001.pose.txt"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(FrameSequence, NonRigidPoseIsRejected) {
  const fs::path dir = writeSyntheticSequence("badpose");
  std::ofstream(dir / "seq-01" / "frame-000000.pose.txt") << "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  const FrameSequence seq(dir.string());
  EXPECT_THROW(seq.load(0), InvalidArgument);
  fs::remove_all(dir);
}

TEST(FrameSequence, ReadsRealSun3dFrames) {
  AONAV_REQUIRE_SHARED_DATA(dir, "sun3d_3dmatch");
  const FrameSequence seq(dir);
  ASSERT_EQ(seq.size(), 5u);
  EXPECT_NEAR(seq.intrinsics().fx, 570.342, 1e-3);
  EXPECT_EQ(seq.intrinsics().width, 640);
  OccupancyMapParams params;
  params.resolution = 0.05;
  params.max_range = 12.0;
  OccupancyMapBuilder builder(params);
  std::vector<DepthView> views;
  for (size_t i = 0; i < seq.size(); ++i) views.push_back(seq.load(i));
  const InsertStats stats = builder.insertViews(views);
  EXPECT_GT(stats.depth.hits, 500000u);
  EXPECT_GT(stats.occupied_updates, 10000u);
  // Real depth is 1.4-7.8 m (planar): every return lies within 12 m of its camera.
  EXPECT_EQ(stats.depth.beyond_max_range, 0u);
}

}  // namespace
}  // namespace aonav::perception
