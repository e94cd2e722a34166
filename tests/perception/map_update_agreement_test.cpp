// SPDX-License-Identifier: Apache-2.0
// The map update's claim against OctoMap itself (README "Map"): the same occupied voxels and at least
// 99.9 % of the same free voxels as insertPointCloud(cloud, origin, max_range, lazy=false,
// discretize=true) on the same points, at 1 and at 2 threads, on generated rooms and on real SUN3D
// frames; and the 1- and 2-thread maps are the same map.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/perception/frame_sequence.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/sim/box_scene.hpp"
#include "support/depth_views.hpp"
#include "support/octree_voxels.hpp"
#include "support/shared_data.hpp"

namespace aonav::perception {
namespace {

using aonav::testing::cloudOf;
using aonav::testing::compareVoxels;
using aonav::testing::innerOccupancyConsistent;
using aonav::testing::renderFourViews;
using aonav::testing::VoxelAgreement;

octomap::point3d pointOf(const Eigen::Vector3d& p) {
  return octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
}

void expectAgreement(const VoxelAgreement& a, size_t min_occupied) {
  EXPECT_GT(a.occupied_a, min_occupied);
  EXPECT_EQ(a.occupied_b, a.occupied_a) << "occupied voxels differ in number";
  EXPECT_EQ(a.occupied_both, a.occupied_a) << "occupied voxels differ";
  EXPECT_GE(static_cast<double>(a.free_both), 0.999 * static_cast<double>(a.free_a));
  EXPECT_GE(static_cast<double>(a.free_both), 0.999 * static_cast<double>(a.free_b));
}

// Several steps along a route (later ones meet clamped and pruned voxels), 0.05 m, views large
// enough that two threads really split the rays.
TEST(MapUpdateAgreement, RouteOfStepsMatchesOctomapAtOneAndTwoThreads) {
  const sim::BoxScene scene = sim::generateDemoRoom({});
  octomap::OcTree reference(0.05);
  OccupancyMapParams params;
  params.max_range = 6.0;
  params.threads = 1;
  OccupancyMapBuilder one(params);
  params.threads = 2;
  OccupancyMapBuilder two(params);
  for (int step = 0; step < 3; ++step) {
    AgentPose agent;
    agent.p_WB = Eigen::Vector3d(1.6 + 0.3 * step, 1.3 + 0.1 * step, 0.0);
    agent.yaw = 0.4 * step;
    const auto views = renderFourViews(scene, agent, 160);
    reference.insertPointCloud(cloudOf(views), pointOf(views[0].X_WC.translation()), params.max_range, false,
                               true);
    const InsertStats s1 = one.insertViews(views);
    const InsertStats s2 = two.insertViews(views);
    EXPECT_GT(s1.rays, 8192u) << "too few rays for two traversal threads";
    EXPECT_EQ(s1.occupied_updates, s2.occupied_updates);
    EXPECT_EQ(s1.free_updates, s2.free_updates);
  }
  for (const OccupancyMapBuilder* b : {&one, &two}) {
    SCOPED_TRACE(b == &one ? "1 thread" : "2 threads");
    expectAgreement(compareVoxels(reference, b->tree()), 1000);
    EXPECT_TRUE(innerOccupancyConsistent(b->tree()));
  }
  const VoxelAgreement same = compareVoxels(one.tree(), two.tree());
  EXPECT_EQ(same.occupied_both, same.occupied_a);
  EXPECT_EQ(same.occupied_b, same.occupied_a);
  EXPECT_EQ(same.free_both, same.free_a);
  EXPECT_EQ(same.free_b, same.free_a);
}

// A fresh map per room and pose, the bench's setting (four 90-degree views, one origin, 10 m).
TEST(MapUpdateAgreement, GeneratedRoomsMatchOctomapAtOneAndTwoThreads) {
  for (unsigned seed : {3u, 11u}) {
    sim::DemoRoomParams room;
    room.seed = seed;
    const sim::BoxScene scene = sim::generateDemoRoom(room);
    std::mt19937 rng(seed);
    AgentPose agent;
    agent.p_WB = Eigen::Vector3d(std::uniform_real_distribution<double>(1.5, 2.5)(rng),
                                 std::uniform_real_distribution<double>(1.0, 1.8)(rng), 0.0);
    agent.yaw = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
    const auto views = renderFourViews(scene, agent, 160);
    octomap::OcTree reference(0.05);
    reference.insertPointCloud(cloudOf(views), pointOf(views[0].X_WC.translation()), 10.0, false, true);
    for (int threads : {1, 2}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + ", " + std::to_string(threads) + " thread(s)");
      OccupancyMapParams params;
      params.threads = threads;
      OccupancyMapBuilder builder(params);
      builder.insertViews(views);
      expectAgreement(compareVoxels(reference, builder.tree()), 1000);
      EXPECT_TRUE(innerOccupancyConsistent(builder.tree()));
    }
  }
}

// Real Kinect-class depth (0 = invalid), one insertion per frame from that frame's own pose.
TEST(MapUpdateAgreement, RealSun3dFramesMatchOctomapAtOneAndTwoThreads) {
  AONAV_REQUIRE_SHARED_DATA(dir, "sun3d_3dmatch");
  const FrameSequence seq(dir);
  std::vector<DepthView> frames;
  for (size_t i = 0; i < seq.size(); ++i) frames.push_back(seq.load(i));
  octomap::OcTree reference(0.05);
  for (const DepthView& frame : frames) {
    reference.insertPointCloud(cloudOf({frame}), pointOf(frame.X_WC.translation()), 10.0, false, true);
  }
  for (int threads : {1, 2}) {
    SCOPED_TRACE(std::to_string(threads) + " thread(s)");
    OccupancyMapParams params;
    params.threads = threads;
    OccupancyMapBuilder builder(params);
    for (const DepthView& frame : frames) builder.insertViews({frame});
    expectAgreement(compareVoxels(reference, builder.tree()), 10000);
    EXPECT_TRUE(innerOccupancyConsistent(builder.tree()));
  }
}

}  // namespace
}  // namespace aonav::perception
