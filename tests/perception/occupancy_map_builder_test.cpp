// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/occupancy_map_builder.hpp"

#include <bitset>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/sim/box_scene.hpp"
#include "support/depth_views.hpp"
#include "support/octree_voxels.hpp"

namespace aonav::perception {
namespace {

using aonav::testing::cloudOf;
using aonav::testing::compareVoxels;
using aonav::testing::innerOccupancyConsistent;
using aonav::testing::renderFourViews;

std::vector<Eigen::Vector3f> pointsOf(const octomap::Pointcloud& cloud) {
  std::vector<Eigen::Vector3f> points;
  for (const auto& p : cloud) points.emplace_back(p.x(), p.y(), p.z());
  return points;
}

struct Scenario {
  unsigned seed;
  double resolution;
  double max_range;
};

void PrintTo(const Scenario& s, std::ostream* os) {
  *os << "seed " << s.seed << ", resolution " << s.resolution << " m, max range " << s.max_range
      << " m";
}

class MatchesOctomap : public ::testing::TestWithParam<Scenario> {};

TEST_P(MatchesOctomap, SameOccupiedAndNearlyAllFreeVoxelsAsDiscretizedInsert) {
  const Scenario s = GetParam();
  sim::DemoRoomParams room;
  room.seed = s.seed;
  const sim::BoxScene scene = sim::generateDemoRoom(room);
  std::mt19937 rng(s.seed);
  AgentPose agent;
  agent.p_WB = Eigen::Vector3d(std::uniform_real_distribution<double>(1.5, 2.5)(rng),
                               std::uniform_real_distribution<double>(1.0, 1.8)(rng), 0.0);
  agent.yaw = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
  const auto views = renderFourViews(scene, agent, 96);
  const octomap::Pointcloud cloud = cloudOf(views);
  const Eigen::Vector3d origin = views[0].X_WC.translation();

  octomap::OcTree reference(s.resolution);
  reference.insertPointCloud(cloud, octomap::point3d(origin.x(), origin.y(), origin.z()),
                             s.max_range, false, true);

  OccupancyMapParams params;
  params.resolution = s.resolution;
  params.max_range = s.max_range;
  for (bool from_views : {false, true}) {
    OccupancyMapBuilder builder(params);
    const InsertStats stats =
        from_views ? builder.insertViews(views) : builder.insertPointCloud(pointsOf(cloud), origin);
    const auto agreement = compareVoxels(reference, builder.tree());
    SCOPED_TRACE(from_views ? "insertViews" : "insertPointCloud");
    EXPECT_GT(agreement.occupied_a, 100u);
    EXPECT_EQ(agreement.occupied_a, agreement.occupied_b);
    EXPECT_EQ(agreement.occupied_both, agreement.occupied_a);
    EXPECT_GE(agreement.free_both, 0.99 * agreement.free_a);
    EXPECT_GE(agreement.free_both, 0.99 * agreement.free_b);
    EXPECT_TRUE(innerOccupancyConsistent(builder.tree()));
    EXPECT_GT(stats.rays, 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(Rooms, MatchesOctomap,
                         ::testing::Values(Scenario{1, 0.05, 10.0}, Scenario{2, 0.1, 10.0},
                                           Scenario{3, 0.05, 2.5}, Scenario{4, 0.08, 4.0}));

TEST(OccupancyMapBuilder, RepeatedInsertsMatchOctomapIncludingClampedVoxels) {
  const sim::BoxScene scene = sim::generateDemoRoom({});
  octomap::OcTree reference(0.1);
  OccupancyMapParams params;
  params.resolution = 0.1;
  params.max_range = 6.0;
  OccupancyMapBuilder builder(params);
  size_t skipped = 0;
  for (int step = 0; step < 8; ++step) {
    AgentPose agent;
    agent.p_WB = Eigen::Vector3d(1.5 + 0.05 * step, 1.2, 0.0);
    agent.yaw = 0.2 * step;
    const auto views = renderFourViews(scene, agent, 64);
    const octomap::Pointcloud cloud = cloudOf(views);
    const Eigen::Vector3d o = views[0].X_WC.translation();
    reference.insertPointCloud(cloud, octomap::point3d(o.x(), o.y(), o.z()), 6.0, false, true);
    skipped += builder.insertViews(views).skipped_clamped;
  }
  EXPECT_GT(skipped, 0u) << "later steps should find clamped voxels";
  const auto agreement = compareVoxels(reference, builder.tree());
  EXPECT_GE(agreement.occupied_both, 0.99 * agreement.occupied_a);
  EXPECT_GE(agreement.occupied_both, 0.99 * agreement.occupied_b);
  EXPECT_GE(agreement.free_both, 0.99 * agreement.free_a);
  EXPECT_TRUE(innerOccupancyConsistent(builder.tree()));
}

TEST(OccupancyMapBuilder, ClassifiesEverySpecialDepthValue) {
  OccupancyMapParams params;
  params.resolution = 0.1;
  params.max_range = 3.0;
  params.min_range = 0.2;
  DepthView view;
  view.camera = CameraModel(CameraIntrinsics::fromHfov(8, 1, kPi / 2));
  view.X_WC = levelCameraPose({0, 0, 1}, 0.0);
  view.depth = DepthImage(8, 1, 1, 1.0f);
  view.depth.at(0, 0) = std::numeric_limits<float>::quiet_NaN();
  view.depth.at(1, 0) = std::numeric_limits<float>::infinity();
  view.depth.at(2, 0) = 0.0f;
  view.depth.at(3, 0) = -1.0f;
  view.depth.at(4, 0) = 50.0f;  // beyond max range
  view.depth.at(5, 0) = 0.05f;  // below min range
  view.depth.at(6, 0) = -std::numeric_limits<float>::infinity();
  OccupancyMapBuilder builder(params);
  const InsertStats stats = builder.insertViews({view});
  EXPECT_EQ(stats.depth.pixels, 8u);
  EXPECT_EQ(stats.depth.nan, 1u);
  EXPECT_EQ(stats.depth.positive_infinity, 1u);
  EXPECT_EQ(stats.depth.zero, 1u);
  EXPECT_EQ(stats.depth.negative, 2u);
  EXPECT_EQ(stats.depth.beyond_max_range, 1u);
  EXPECT_EQ(stats.depth.below_min_range, 1u);
  EXPECT_EQ(stats.depth.hits, 1u);
  // Only the single valid return adds an obstacle; the far ray clears without one.
  size_t occupied = 0;
  for (auto it = builder.tree().begin_leafs(); it != builder.tree().end_leafs(); ++it) {
    if (builder.tree().isNodeOccupied(*it)) ++occupied;
  }
  EXPECT_EQ(occupied, 1u);
  const Eigen::Vector3d far_dir = view.X_WC.linear() * view.camera.rayDirection(4, 0);
  const Eigen::Vector3d cleared = Eigen::Vector3d(0, 0, 1) + far_dir * 2.5;
  const auto* node = builder.tree().search(cleared.x(), cleared.y(), cleared.z());
  ASSERT_NE(node, nullptr) << "beyond-range return must clear space up to max range";
  EXPECT_FALSE(builder.tree().isNodeOccupied(node));
  const Eigen::Vector3d past = Eigen::Vector3d(0, 0, 1) + far_dir * 3.3;
  EXPECT_EQ(builder.tree().search(past.x(), past.y(), past.z()), nullptr);
}

TEST(OccupancyMapBuilder, ZeroDepthCanMeanNoReturn) {
  OccupancyMapParams params;
  params.resolution = 0.1;
  params.max_range = 2.0;
  params.zero_depth = ZeroDepth::kNoReturn;
  DepthView view;
  view.camera = CameraModel(CameraIntrinsics::fromHfov(1, 1, kPi / 2));
  view.X_WC = levelCameraPose({0, 0, 1}, 0.0);
  view.depth = DepthImage(1, 1, 1, 0.0f);
  OccupancyMapBuilder builder(params);
  builder.insertViews({view});
  const auto* node = builder.tree().search(1.5, 0.0, 1.0);
  ASSERT_NE(node, nullptr);
  EXPECT_FALSE(builder.tree().isNodeOccupied(node));
}

TEST(OccupancyMapBuilder, MalformedImageIsANamedError) {
  OccupancyMapBuilder builder(OccupancyMapParams{});
  DepthView good;
  good.camera = CameraModel(CameraIntrinsics::fromHfov(4, 4, kPi / 2));
  good.depth = DepthImage(4, 4, 1, 1.0f);
  DepthView bad = good;
  bad.depth.data.pop_back();
  try {
    builder.insertViews({good, bad});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("views[1].depth"), std::string::npos) << e.what();
  }
  DepthView wrong_size = good;
  wrong_size.depth = DepthImage(5, 4, 1, 1.0f);
  EXPECT_THROW(builder.insertViews({wrong_size}), InvalidArgument);
  EXPECT_EQ(builder.tree().size(), 0u) << "nothing inserted from a rejected batch";
}

TEST(OccupancyMapParams, RejectsOutOfRangeValuesByName) {
  OccupancyMapParams p;
  p.resolution = 0.0;
  try {
    p.validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("map.resolution"), std::string::npos);
  }
  p = OccupancyMapParams{};
  p.prob_hit = 0.4;
  EXPECT_THROW(p.validate(), InvalidArgument);
  p = OccupancyMapParams{};
  p.min_range = 20.0;
  EXPECT_THROW(p.validate(), InvalidArgument);
}


}  // namespace
}  // namespace aonav::perception

namespace aonav::perception {
namespace {

// Footprint clearing: occupied voxels wholly inside the robot's cylinder become free, voxels
// that reach beyond it keep their state.
TEST(OccupancyMapBuilder, ClearCylinderFreesTheRobotsOwnFootprintOnly) {
  OccupancyMapBuilder builder(OccupancyMapParams{});
  std::vector<Eigen::Vector3f> wall;
  for (float y = -1.0f; y <= 1.0f; y += 0.01f) {
    for (float z = 0.0f; z <= 1.5f; z += 0.01f) wall.emplace_back(0.03f, y, z);  // voxels x in [0, 5] cm
  }
  builder.insertPointCloud(wall, Eigen::Vector3d(-1.0, 0, 1.0));
  const octomap::OcTree& tree = builder.tree();
  auto occupied = [&](double x, double y, double z) {
    const octomap::OcTreeNode* n = tree.search(x, y, z);
    return n != nullptr && tree.isNodeOccupied(n);
  };
  ASSERT_TRUE(occupied(0.03, 0.0, 0.5));
  ASSERT_TRUE(occupied(0.03, 0.5, 0.5));
  const size_t cleared = builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5);
  EXPECT_GT(cleared, 0u);
  EXPECT_FALSE(occupied(0.03, 0.0, 0.5)) << "inside the robot";
  EXPECT_FALSE(occupied(0.03, -0.02, 1.2));
  EXPECT_TRUE(occupied(0.03, 0.06, 1.2)) << "centre 7.9 cm from the axis, far corner 11.2 cm";
  EXPECT_TRUE(occupied(0.03, 0.5, 0.5)) << "beyond the radius";
  EXPECT_TRUE(occupied(0.03, 0.0, 0.02)) << "below the clearance";
  EXPECT_TRUE(innerOccupancyConsistent(tree));
  EXPECT_EQ(builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5), 0u) << "nothing left to clear";
  EXPECT_THROW(builder.clearCylinder(Eigen::Vector3d::Zero(), 0.0, 0.1, 1.5), InvalidArgument);
  EXPECT_THROW(builder.clearCylinder(Eigen::Vector3d(std::nan(""), 0, 0), 0.1, 0.1, 1.5), InvalidArgument) << "a NaN foot";
}

// A map to clear by hand: a builder on a tree the test can also write to.
struct ClearScene {
  std::shared_ptr<octomap::OcTree> tree = std::make_shared<octomap::OcTree>(0.05);
  OccupancyMapBuilder builder{OccupancyMapParams{}, tree};

  octomap::OcTreeKey key(double x, double y, double z) const { return tree->coordToKey(x, y, z); }
  void setOccupied(double x, double y, double z) {
    tree->setNodeValue(key(x, y, z), tree->getClampingThresMaxLog());
  }
  bool occupied(double x, double y, double z) const {
    const octomap::OcTreeNode* n = tree->search(x, y, z);
    return n != nullptr && tree->isNodeOccupied(n);
  }
};

// A thin table leg whose voxel squares reach into the robot's cylinder but whose centres lie
// outside it (the diagonal column centred at (7.5, 7.5) cm, 10.6 cm from the axis, nearest corner
// 7.1 cm) is a real obstacle beside the robot: clearing must leave it exactly as it was.
TEST(OccupancyMapBuilder, ClearCylinderKeepsALegWhoseVoxelCentresAreOutside) {
  ClearScene s;
  for (double z = 0.125; z < 0.8; z += 0.05) s.setOccupied(0.075, 0.075, z);
  const octomap::OcTreeNode* before = s.tree->search(0.075, 0.075, 0.425);
  ASSERT_NE(before, nullptr);
  const float log_odds = before->getLogOdds();
  const size_t nodes = s.tree->size();
  EXPECT_EQ(s.builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5), 0u);
  for (double z = 0.125; z < 0.8; z += 0.05) EXPECT_TRUE(s.occupied(0.075, 0.075, z)) << "z " << z;
  EXPECT_FLOAT_EQ(s.tree->search(0.075, 0.075, 0.425)->getLogOdds(), log_odds);
  EXPECT_EQ(s.tree->size(), nodes);
}

// Voxels inside the cylinder that were never observed stay unknown: clearing proves nothing
// about them, and the validator's unknown-space policy must still see them. Free voxels keep
// their own value.
TEST(OccupancyMapBuilder, ClearCylinderLeavesUnknownAndFreeVoxelsAlone) {
  ClearScene s;
  s.setOccupied(0.025, 0.025, 0.525);                                         // inside
  s.tree->setNodeValue(s.key(-0.025, 0.025, 0.725), octomap::logodds(0.4));  // free, inside
  s.setOccupied(2.0, 2.0, 0.5);                                               // far away
  const size_t nodes = s.tree->size();
  EXPECT_EQ(s.builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5), 1u);
  EXPECT_EQ(s.tree->size(), nodes) << "no node created";
  EXPECT_EQ(s.tree->search(0.025, 0.025, 0.475), nullptr);
  EXPECT_EQ(s.tree->search(0.025, 0.025, 0.575), nullptr);
  EXPECT_EQ(s.tree->search(-0.025, -0.025, 1.0), nullptr);
  EXPECT_EQ(s.tree->search(0.0, 0.0, 0.125), nullptr);
  const octomap::OcTreeNode* free_node = s.tree->search(-0.025, 0.025, 0.725);
  ASSERT_NE(free_node, nullptr);
  EXPECT_FLOAT_EQ(free_node->getLogOdds(), octomap::logodds(0.4)) << "free voxels are not touched";
  EXPECT_TRUE(s.occupied(2.0, 2.0, 0.5));
  // Nothing occupied: nothing at all happens, even on an empty map.
  ClearScene empty;
  EXPECT_EQ(empty.builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5), 0u);
  EXPECT_EQ(empty.tree->size(), 0u);
}

// A cleared obstacle is lowered just below the occupancy threshold, not to the clamping minimum:
// one fresh hit, by the builder's own insertion or by OctoMap's update, makes it occupied again.
TEST(OccupancyMapBuilder, ClearCylinderLowersJustBelowTheThresholdSoOneHitRestores) {
  ClearScene s;
  s.setOccupied(0.025, -0.025, 0.525);
  s.setOccupied(-0.025, 0.025, 0.975);
  ASSERT_EQ(s.builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5), 2u);
  for (const octomap::point3d& p : {octomap::point3d(0.025f, -0.025f, 0.525f),
                                    octomap::point3d(-0.025f, 0.025f, 0.975f)}) {
    const octomap::OcTreeNode* n = s.tree->search(p);
    ASSERT_NE(n, nullptr);
    EXPECT_FALSE(s.tree->isNodeOccupied(n));
    EXPECT_LT(n->getLogOdds(), s.tree->getOccupancyThresLog());
    EXPECT_GT(n->getLogOdds(), s.tree->getOccupancyThresLog() - 0.01f) << "just below the threshold";
    EXPECT_GE(n->getLogOdds(), s.tree->getClampingThresMinLog());
  }
  s.tree->updateNode(s.key(0.025, -0.025, 0.525), true);
  EXPECT_TRUE(s.occupied(0.025, -0.025, 0.525)) << "one hit from OctoMap's update";
  s.builder.insertPointCloud({Eigen::Vector3f(-0.025f, 0.025f, 0.975f)}, Eigen::Vector3d(-1.0, 0.025, 0.975));
  EXPECT_TRUE(s.occupied(-0.025, 0.025, 0.975)) << "one hit from the builder's insertion";
  EXPECT_TRUE(innerOccupancyConsistent(*s.tree));
}

// Inner nodes follow: a pruned block of eight occupied voxels is split only where voxels lie
// wholly inside, and the parent (read at a coarser depth, as FCL and the validator do) reflects the
// result: free when every child was lowered, still occupied when a child outside remains.
TEST(OccupancyMapBuilder, ClearCylinderKeepsInnerOccupancyConsistent) {
  auto block = [](ClearScene& s) {
    for (double x : {0.025, 0.075}) {
      for (double y : {0.025, 0.075}) {
        for (double z : {0.525, 0.575}) s.setOccupied(x, y, z);
      }
    }
    const unsigned parent_depth = s.tree->getTreeDepth() - 1;
    const octomap::OcTreeNode* parent = s.tree->search(0.05, 0.05, 0.55, parent_depth);
    EXPECT_NE(parent, nullptr);
    EXPECT_FALSE(parent != nullptr && s.tree->nodeHasChildren(parent)) << "the block is pruned";
    return parent_depth;
  };
  {
    // All eight centres within 3.6 cm of the axis.
    ClearScene s;
    const unsigned depth = block(s);
    EXPECT_EQ(s.builder.clearCylinder(Eigen::Vector3d(0.05, 0.05, 0.0), 0.1, 0.1, 1.5), 8u);
    EXPECT_TRUE(innerOccupancyConsistent(*s.tree));
    for (unsigned d : {depth, depth - 1, depth - 4, 1u}) {
      const octomap::OcTreeNode* n = s.tree->search(0.05, 0.05, 0.55, d);
      ASSERT_NE(n, nullptr) << "depth " << d;
      EXPECT_FALSE(s.tree->isNodeOccupied(n)) << "depth " << d;
    }
    s.tree->updateNode(s.key(0.075, 0.025, 0.575), true);
    const octomap::OcTreeNode* parent = s.tree->search(0.05, 0.05, 0.55, depth - 1);
    ASSERT_NE(parent, nullptr);
    EXPECT_TRUE(s.tree->isNodeOccupied(parent)) << "one hit below makes the parent occupied again";
  }
  {
    // Axis at the block's corner: only the two voxels of the column [0, 5] cm x [0, 5] cm lie
    // wholly inside; the other six reach beyond the radius (far corners 11.2 and 14.1 cm away).
    ClearScene s;
    const unsigned depth = block(s);
    EXPECT_EQ(s.builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.1, 1.5), 2u);
    EXPECT_TRUE(innerOccupancyConsistent(*s.tree));
    const octomap::OcTreeNode* parent = s.tree->search(0.05, 0.05, 0.55, depth);
    ASSERT_NE(parent, nullptr);
    EXPECT_TRUE(s.tree->nodeHasChildren(parent));
    EXPECT_TRUE(s.tree->isNodeOccupied(parent)) << "the children outside keep the parent occupied";
    EXPECT_TRUE(s.occupied(0.075, 0.075, 0.525));
    EXPECT_TRUE(s.occupied(0.075, 0.075, 0.575));
    EXPECT_TRUE(s.occupied(0.025, 0.075, 0.575)) << "centre inside, square reaching out";
    EXPECT_FALSE(s.occupied(0.025, 0.025, 0.575));
  }
}

// Issue 22: a voxel whose centre lies inside the cylinder but whose square or height range
// reaches beyond it may hold a real surface up to ~3.5 cm outside the robot (0.05 m voxels), so it
// is kept; only voxels wholly inside are cleared.
TEST(OccupancyMapBuilder, ClearCylinderKeepsAVoxelWhoseCentreIsInsideButWhichReachesOut) {
  ClearScene s;
  s.setOccupied(0.075, 0.025, 0.525);   // centre 7.9 cm from the axis, corner (10, 5) cm: 11.2 cm
  s.setOccupied(-0.025, -0.075, 0.725); // centre 7.9 cm, corner (-5, -10) cm
  s.setOccupied(0.025, 0.025, 0.125);   // square inside, heights [10, 15] cm: below z_lo 11 cm
  s.setOccupied(-0.025, 0.025, 1.475);  // square inside, heights [145, 150] cm: above z_hi 149 cm
  s.setOccupied(0.025, -0.025, 0.525);  // wholly inside: far corner 7.1 cm, heights [50, 55] cm
  s.setOccupied(-0.025, -0.025, 0.175); // wholly inside, the lowest layer above z_lo
  EXPECT_EQ(s.builder.clearCylinder(Eigen::Vector3d::Zero(), 0.1, 0.11, 1.49), 2u);
  EXPECT_TRUE(s.occupied(0.075, 0.025, 0.525));
  EXPECT_TRUE(s.occupied(-0.025, -0.075, 0.725));
  EXPECT_TRUE(s.occupied(0.025, 0.025, 0.125)) << "reaches below the cylinder";
  EXPECT_TRUE(s.occupied(-0.025, 0.025, 1.475)) << "reaches above the cylinder";
  EXPECT_FALSE(s.occupied(0.025, -0.025, 0.525));
  EXPECT_FALSE(s.occupied(-0.025, -0.025, 0.175));
  EXPECT_TRUE(innerOccupancyConsistent(*s.tree));
}

// Against an independent brute force, over seeded foot points at sub-voxel offsets (and random
// radii and height ranges): a voxel is cleared exactly when its whole box, the four corners of its
// square and both ends of its height range, lies inside the cylinder.
TEST(OccupancyMapBuilder, ClearCylinderClearsExactlyTheVoxelsWhollyInsideOnSeededFootPoints) {
  constexpr double kRes = 0.05;
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> cell(-40, 40);
  size_t total_cleared = 0, total_kept_centre_inside = 0;
  for (int trial = 0; trial < 30; ++trial) {
    ClearScene s;
    const Eigen::Vector3d foot((cell(rng) + unit(rng)) * kRes, (cell(rng) + unit(rng)) * kRes,
                               (cell(rng) / 4 + unit(rng)) * kRes);
    const double radius = 0.06 + 0.25 * unit(rng);
    const double z_lo = 0.3 * unit(rng);
    const double z_hi = z_lo + 0.1 + 0.6 * unit(rng);
    // Voxels (by the index of their lower corner on the grid) around the cylinder, most occupied,
    // some left unknown so that pruned blocks and gaps both occur.
    const int ix0 = static_cast<int>(std::floor((foot.x() - radius) / kRes)) - 2;
    const int ix1 = static_cast<int>(std::floor((foot.x() + radius) / kRes)) + 2;
    const int iy0 = static_cast<int>(std::floor((foot.y() - radius) / kRes)) - 2;
    const int iy1 = static_cast<int>(std::floor((foot.y() + radius) / kRes)) + 2;
    const int iz0 = static_cast<int>(std::floor((foot.z() + z_lo) / kRes)) - 2;
    const int iz1 = static_cast<int>(std::floor((foot.z() + z_hi) / kRes)) + 2;
    struct Voxel {
      Eigen::Vector3d centre;
      bool inside;
    };
    std::vector<Voxel> voxels;
    for (int ix = ix0; ix <= ix1; ++ix) {
      for (int iy = iy0; iy <= iy1; ++iy) {
        for (int iz = iz0; iz <= iz1; ++iz) {
          if (unit(rng) < 0.2) continue;
          const Eigen::Vector3d lo(ix * kRes, iy * kRes, iz * kRes);
          bool inside = lo.z() >= foot.z() + z_lo && lo.z() + kRes <= foot.z() + z_hi;
          for (double cx : {lo.x(), lo.x() + kRes}) {
            for (double cy : {lo.y(), lo.y() + kRes}) {
              inside = inside && std::hypot(cx - foot.x(), cy - foot.y()) <= radius;
            }
          }
          const Eigen::Vector3d centre = lo + Eigen::Vector3d::Constant(kRes / 2);
          s.setOccupied(centre.x(), centre.y(), centre.z());
          voxels.push_back({centre, inside});
        }
      }
    }
    size_t expected = 0;
    for (const Voxel& v : voxels) expected += v.inside ? 1 : 0;
    const size_t cleared = s.builder.clearCylinder(foot, radius, z_lo, z_hi);
    SCOPED_TRACE("trial " + std::to_string(trial));
    EXPECT_EQ(cleared, expected);
    for (const Voxel& v : voxels) {
      EXPECT_EQ(s.occupied(v.centre.x(), v.centre.y(), v.centre.z()), !v.inside)
          << "voxel centred at " << v.centre.transpose() << (v.inside ? " wholly inside" : " reaching out");
      const bool centre_inside = std::hypot(v.centre.x() - foot.x(), v.centre.y() - foot.y()) < radius &&
                                 v.centre.z() >= foot.z() + z_lo && v.centre.z() <= foot.z() + z_hi;
      total_kept_centre_inside += centre_inside && !v.inside ? 1 : 0;
    }
    EXPECT_TRUE(innerOccupancyConsistent(*s.tree));
    total_cleared += cleared;
  }
  // Positive controls: the sweep clears voxels, and keeps voxels the old centre rule cleared.
  EXPECT_GT(total_cleared, 100u);
  EXPECT_GT(total_kept_centre_inside, 100u);
}


}  // namespace
}  // namespace aonav::perception

namespace aonav::perception {
namespace {

// A room with a wall at x = 1.23 (between voxel faces) and a box whose corner is at (-0.62, 0.71):
// every return of the views lies on one of their faces or on the floor, the ceiling or the room's
// walls, so each voxel's evidence box must hold every surface point the mesh has in that voxel.
sim::BoxScene wallAndBoxRoom() {
  sim::BoxScene scene;
  scene.add({-3, -3, -0.1}, {3, 3, 0.0}, "floor");
  scene.add({-3, -3, 2.5}, {3, 3, 2.6}, "ceiling");
  scene.add({1.23, -3, 0}, {1.33, 3, 2.5}, "wall");
  scene.add({-3.1, -3, 0}, {-3, 3, 2.5}, "wall");
  scene.add({-3, -3.1, 0}, {3, -3, 2.5}, "wall");
  scene.add({-3, 3, 0}, {3, 3.1, 2.5}, "wall");
  scene.add({-1.2, 0.71, 0}, {-0.62, 1.4, 0.74}, "table");
  return scene;
}

// The shipped map with evidence on and no depth noise assumed: the boxes are what the returns show.
OccupancyMapParams exactEvidence() {
  OccupancyMapParams params;
  params.subvoxel_evidence = true;
  params.evidence_noise = 0.0;
  return params;
}

// Thin on the cameras' side: the box's face toward the cameras (all at x < 1.23) lies at the wall's
// face, where the robot passes; behind the face, the part of the voxel hidden from the cameras is
// in the box (a thin object's unseen back face).
TEST(SubVoxelEvidence, EachOccupiedVoxelsBoxHoldsTheSurfaceInItAndIsThinOnTheCamerasSideOfAFlatWall) {
  const sim::BoxScene scene = wallAndBoxRoom();
  OccupancyMapBuilder builder(exactEvidence());
  for (const AgentPose& pose : {AgentPose{{0.2, -0.3, 0}, 0.3}, AgentPose{{-0.2, -1.1, 0}, 1.9}}) {
    builder.insertViews(renderFourViews(scene, pose, 128));
  }
  ASSERT_NE(builder.evidence(), nullptr);
  const octomap::OcTree& tree = builder.tree();
  const double res = tree.getResolution();
  int wall_voxels = 0, thin = 0, behind = 0, checked = 0;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it) || it.getDepth() != tree.getTreeDepth()) continue;
    const octomap::OcTreeKey k = it.getKey();
    const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
    ASSERT_NE(box, nullptr) << "every occupied voxel of views has evidence";
    const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
    // The box lies within its voxel.
    EXPECT_TRUE((box->lo.cast<double>().array() >= (c.array() - 0.5 * res - 1e-6)).all());
    EXPECT_TRUE((box->hi.cast<double>().array() <= (c.array() + 0.5 * res + 1e-6)).all());
    // Points of the wall face x = 1.23 inside the voxel lie in its box.
    // (Voxels well inside the views' vertical field of view and away from the room's corners.)
    if (std::fabs(c.x() - 1.23) < 0.5 * res && c.z() > 0.8 && c.z() < 1.2 && std::fabs(c.y()) < 2.4) {
      ++wall_voxels;
      thin += box->lo.x() > 1.23f - 0.002f;
      behind += box->hi.x() > std::min(1.23f + 0.02f, static_cast<float>(c.x() + 0.5 * res) - 0.001f);
      for (int s = 0; s < 20; ++s) {
        const Eigen::Vector3d p(1.23, c.y() + (unit(rng) - 0.5) * res, c.z() + (unit(rng) - 0.5) * res);
        const bool inside = (p.array() >= box->lo.cast<double>().array() - 1e-4).all() &&
                            (p.array() <= box->hi.cast<double>().array() + 1e-4).all();
        ++checked;
        EXPECT_TRUE(inside) << "wall point " << p.transpose() << " outside its voxel's box [" << box->lo.transpose()
                            << "] - [" << box->hi.transpose() << "]";
      }
    }
  }
  EXPECT_GT(wall_voxels, 40);
  EXPECT_GT(checked, 1000);
  // (Voxels seen only beside an image's edge reach one ray further: most, not all, are thin.)
  EXPECT_GT(thin, wall_voxels * 8 / 10) << "a flat wall's boxes end at its face: the map keeps the face, not the voxel";
  EXPECT_EQ(behind, wall_voxels) << "the part of the voxel behind the face, hidden from the cameras, is in the box";
}

TEST(SubVoxelEvidence, TheBoxReachesAnEdgeTheRaysPassedBeside) {
  // The table top's corner (-0.62, 0.71, 0.74): the last returns on the top stop short of its edge
  // by up to a ray's spacing; the box must still reach the edge.
  const sim::BoxScene scene = wallAndBoxRoom();
  OccupancyMapBuilder builder(exactEvidence());
  builder.insertViews(renderFourViews(scene, AgentPose{{0.3, -0.2, 0}, 2.2}, 96));
  const octomap::OcTree& tree = builder.tree();
  int edge_voxels = 0;
  for (double y = 0.72; y < 1.38; y += 0.01) {
    const octomap::OcTreeKey k = tree.coordToKey(-0.6201, y, 0.7399);
    const octomap::OcTreeNode* node = tree.search(k);
    if (node == nullptr || !tree.isNodeOccupied(node)) continue;
    const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
    ASSERT_NE(box, nullptr);
    ++edge_voxels;
    EXPECT_GE(box->hi.x(), -0.6201f) << "the top's edge at y = " << y << " lies beyond its voxel's box";
    EXPECT_GE(box->hi.z(), 0.7399f);
  }
  EXPECT_GT(edge_voxels, 5);
}

// An occlusion edge: a pillar (front face x = 1.04, side y = 0.215, both inside the voxel
// [1.00, 1.05] x [0.20, 0.25]) seen from the origin with a wall 3 m behind it. The pillar's returns
// at its edge have neighbours on the far wall: the surface ends somewhere before the first ray that
// passed it, so the box reaches that ray (1.04 / 64 m beyond the edge for 128 px) and, behind the
// face, the rays' fan to the voxel's far face (1 cm deeper): not halfway to the wall's returns (the
// whole voxel, as before); toward the camera one ray's spacing (a corner may bulge between rays).
TEST(SubVoxelEvidence, AtAnOcclusionEdgeTheBoxReachesThePassingRayNotHalfwayToTheSurfaceBehind) {
  sim::BoxScene scene;
  scene.add({-3, -3, -0.1}, {5, 3, 0.0}, "floor");
  scene.add({4.0, -3, 0}, {4.1, 3, 2.5}, "wall");
  scene.add({1.04, -0.4, 0}, {1.3, 0.215, 2.5}, "pillar");
  OccupancyMapBuilder builder(exactEvidence());
  builder.insertViews(renderFourViews(scene, AgentPose{{0.0, 0.0, 0}, 0.0}, 128));
  const octomap::OcTree& tree = builder.tree();
  int edge_voxels = 0;
  for (double z = 1.025; z < 1.5; z += 0.05) {
    const octomap::OcTreeKey k = tree.coordToKey(1.041, 0.214, z);
    const octomap::OcTreeNode* node = tree.search(k);
    ASSERT_TRUE(node != nullptr && tree.isNodeOccupied(node)) << "the pillar's edge voxel at z = " << z;
    const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
    ASSERT_NE(box, nullptr);
    ++edge_voxels;
    EXPECT_GE(box->hi.y(), 0.215f) << "the box holds the edge (z = " << z << ")";
    // The passing ray at the face, 1.04 / 64 beyond the edge, fanning out by 0.21 per metre of depth
    // over the 1 cm to the voxel's far face.
    EXPECT_LE(box->hi.y(), 0.215f + 1.04f / 64.0f + 0.003f) << "about one ray beyond the edge (z = " << z << ")";
    // Toward the camera: one ray's spacing before the face (a corner between two rays may bulge
    // toward the camera), not the voxel's face at 1.00.
    EXPECT_GE(box->lo.x(), 1.04f - 1.04f / 64.0f - 0.002f) << "toward the camera (z = " << z << ")";
    EXPECT_GE(box->hi.x(), 1.05f - 1e-4f) << "the pillar's body behind its face is in the box (z = " << z << ")";
    EXPECT_FALSE(box->partial) << "the pillar is in front: nothing of it is hidden behind another surface";
  }
  EXPECT_EQ(edge_voxels, 10);
  // The wall's returns beside the pillar's silhouette (y = 0.215 / 1.04 * 4 = 0.827 on the wall) lie
  // beside a nearer surface: what is behind the pillar in their voxel is unseen, so its box is partial.
  const octomap::OcTreeKey w = tree.coordToKey(4.001, 0.835, 1.25);
  const SubVoxelEvidence::Box* wall_box = builder.evidence()->find(w[0], w[1], w[2]);
  ASSERT_NE(wall_box, nullptr);
  EXPECT_TRUE(wall_box->partial);
}

// A wall the camera stands beside (its face 0.11 m from the camera's centre, seen edge-on along the
// view) ends 2 m ahead, with a far wall behind: neighbouring returns on it differ in inverse depth by
// more than a plane 0.25 m from the camera allows (one surface only by the grazing rule), and its last
// return's three pixels are not on one plane. Every point of its face inside an occupied voxel must
// lie in that voxel's box (the union of the boxes of every return that reaches it).
TEST(SubVoxelEvidence, AWallBesideTheCameraSeenEdgeOnStaysInsideItsBoxesUpToItsEnd) {
  sim::BoxScene scene;
  scene.add({-3, -3, -0.1}, {6, 3, 0.0}, "floor");
  scene.add({5.0, -3, 0}, {5.1, 3, 2.5}, "far wall");
  scene.add({0.3, 0.11, 0}, {2.0, 0.3, 2.5}, "wall beside");
  OccupancyMapBuilder builder(exactEvidence());
  builder.insertViews(renderFourViews(scene, AgentPose{{0.0, 0.0, 0}, 0.0}, 128));
  const octomap::OcTree& tree = builder.tree();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(0.6, 2.0), z(1.0, 1.5);
  int inside = 0, checked = 0;
  for (int s = 0; s < 4000; ++s) {
    const Eigen::Vector3d p(x(rng), 0.11, z(rng));
    const octomap::OcTreeKey k = tree.coordToKey(p.x(), p.y() + 1e-6, p.z());
    const octomap::OcTreeNode* node = tree.search(k);
    if (node == nullptr || !tree.isNodeOccupied(node)) continue;
    const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
    ASSERT_NE(box, nullptr);
    ++checked;
    const bool in = (p.array() >= box->lo.cast<double>().array() - 1e-4).all() &&
                    (p.array() <= box->hi.cast<double>().array() + 1e-4).all();
    inside += in;
    EXPECT_TRUE(in) << "face point " << p.transpose() << " outside its voxel's box [" << box->lo.transpose()
                    << "] - [" << box->hi.transpose() << "]";
    if (!in) break;
  }
  EXPECT_GT(checked, 1000) << "control: the face is seen along its length";
  EXPECT_EQ(inside, checked);
}

// Issue 23: a voxel on the seam between two views (their shared image border) is partial in both:
// neither saw where its surface goes on. A later view that has it inside its image gives a whole
// account of it, so the voxel is no longer partial, and its box (the union of every view's) still
// holds the wall's points in it. Seen at the seam again (the same views twice) it stays partial: two
// partial accounts vouch for nothing.
TEST(SubVoxelEvidence, AVoxelIsPartialOnlyWhileNoViewHasSeenItWhole) {
  const sim::BoxScene scene = wallAndBoxRoom();
  // Voxels of the wall face x = 1.23 where the front and left views of a camera at the origin with
  // yaw 0 meet (bearing 45 degrees: y = 1.23), away from the floor and the ceiling.
  auto seamVoxels = [](const OccupancyMapBuilder& builder) {
    std::vector<octomap::OcTreeKey> keys;
    const octomap::OcTree& tree = builder.tree();
    for (double z = 0.825; z < 1.2; z += 0.05) {
      const octomap::OcTreeKey k = tree.coordToKey(1.2301, 1.23, z);
      const octomap::OcTreeNode* node = tree.search(k);
      if (node != nullptr && tree.isNodeOccupied(node)) keys.push_back(k);
    }
    return keys;
  };
  auto partialCount = [](const OccupancyMapBuilder& builder, const std::vector<octomap::OcTreeKey>& keys) {
    int partial = 0;
    for (const octomap::OcTreeKey& k : keys) {
      const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
      EXPECT_NE(box, nullptr);
      partial += box != nullptr && box->partial;
    }
    return partial;
  };
  const AgentPose at_seam{{0.0, 0.0, 0}, 0.0};
  OccupancyMapBuilder twice(exactEvidence());
  twice.insertViews(renderFourViews(scene, at_seam, 128));
  const std::vector<octomap::OcTreeKey> keys = seamVoxels(twice);
  ASSERT_GE(keys.size(), 5u) << "control: the seam's wall voxels are occupied";
  const int partial_at_seam = partialCount(twice, keys);
  EXPECT_GT(partial_at_seam, 0) << "control: the views' shared border leaves the seam's voxels partial";
  twice.insertViews(renderFourViews(scene, at_seam, 128));
  EXPECT_EQ(partialCount(twice, keys), partial_at_seam) << "the same partial accounts again vouch for nothing";

  OccupancyMapBuilder turned(exactEvidence());
  turned.insertViews(renderFourViews(scene, at_seam, 128));
  turned.insertViews(renderFourViews(scene, AgentPose{{0.0, 0.0, 0}, 0.4}, 128));  // the seam now at 22.9 deg in the front view
  EXPECT_EQ(partialCount(turned, keys), 0) << "a view with the voxels inside its image vouches for them";
  for (const octomap::OcTreeKey& k : keys) {
    const SubVoxelEvidence::Box* box = turned.evidence()->find(k[0], k[1], k[2]);
    ASSERT_NE(box, nullptr);
    const octomap::point3d c = turned.tree().keyToCoord(k);
    for (double dy : {-0.024, 0.0, 0.024}) {
      for (double dz : {-0.024, 0.0, 0.024}) {
        const Eigen::Vector3d p(1.23, c.y() + dy, c.z() + dz);
        EXPECT_TRUE((p.array() >= box->lo.cast<double>().array() - 1e-4).all() &&
                    (p.array() <= box->hi.cast<double>().array() + 1e-4).all())
            << "wall point " << p.transpose() << " outside its voxel's box [" << box->lo.transpose() << "] - ["
            << box->hi.transpose() << "]";
      }
    }
  }
}

// Issue 23: a wall seen at a grazing angle 8 m away, where neighbouring rays meet it far more than
// kMaxSpill voxels apart: that view's box bounds nothing and its voxel counts whole, an account that
// vouches for nothing (partial). A view of the same wall head-on from 1 m gives a whole account: the
// voxel is no longer partial, in either order, and its box keeps what the grazing view put there.
TEST(SubVoxelEvidence, AViewThatBoundsNothingInAVoxelDoesNotVouchForIt) {
  sim::BoxScene scene;
  scene.add({-1, -3, -0.1}, {12, 3, 0.0}, "floor");
  scene.add({-1, 1.02, 0}, {12, 1.12, 2.5}, "wall");
  const std::vector<DepthView> grazing = renderFourViews(scene, AgentPose{{0.0, 0.0, 0}, 0.0}, 128);
  const std::vector<DepthView> head_on = renderFourViews(scene, AgentPose{{8.0, 0.0, 0}, kPi / 2}, 128);
  OccupancyMapBuilder far_only(exactEvidence());
  far_only.insertViews(grazing);
  // A voxel of the wall's face 7-9 m away that a grazing return fell in (they lie far apart there).
  std::optional<Eigen::Vector3d> p;
  for (double x = 7.025; x < 9.0 && !p; x += 0.05) {
    for (double z = 1.025; z < 1.25 && !p; z += 0.05) {
      const octomap::OcTreeNode* node = far_only.tree().search(x, 1.0201, z);
      if (node != nullptr && far_only.tree().isNodeOccupied(node)) p = Eigen::Vector3d(x, 1.02, z);
    }
  }
  ASSERT_TRUE(p.has_value()) << "control: grazing returns fall on the wall 7-9 m away";
  auto boxAt = [&p](const OccupancyMapBuilder& builder) {
    const octomap::OcTreeKey k = builder.tree().coordToKey(p->x(), p->y() + 1e-4, p->z());
    const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
    EXPECT_NE(box, nullptr);
    return box == nullptr ? SubVoxelEvidence::Box{} : *box;
  };
  const SubVoxelEvidence::Box far_box = boxAt(far_only);
  EXPECT_TRUE(far_box.partial) << "the grazing view bounds nothing in the voxel";
  EXPECT_LT(far_box.lo.y(), 1.0f + 1e-4f) << "control: alone it is the whole voxel";
  for (const bool far_first : {true, false}) {
    OccupancyMapBuilder both(exactEvidence());
    both.insertViews(far_first ? grazing : head_on);
    both.insertViews(far_first ? head_on : grazing);
    const SubVoxelEvidence::Box box = boxAt(both);
    SCOPED_TRACE(far_first ? "grazing view first" : "head-on view first");
    EXPECT_FALSE(box.partial) << "the head-on view vouches for the voxel";
    EXPECT_LT(box.lo.y(), 1.0f + 1e-4f) << "what the grazing view put in the box stays";
    EXPECT_TRUE((p->array() >= box.lo.cast<double>().array() - 1e-4).all() &&
                (p->array() <= box.hi.cast<double>().array() + 1e-4).all());
  }
}

// Issue 23 (review of 68585ed): a 1.5 cm post 1-2.5 cm in front of a wall, in the wall's voxels. View
// A stands 0.42 m from it (the post on its views' seam), view B 3 m away at 64 px, whose rays pass
// beside the post. B alone misses the post (nothing thinner than the rays' spacing is promised: the
// control), but whatever A measured must stay in the boxes whichever view comes first: a whole
// account from B may not drop A's returns. Post positions swept across the voxel.
TEST(SubVoxelEvidence, AViewThatMissesAThinPostDoesNotDropWhatAnotherViewMeasuredOfIt) {
  int positions = 0, missed_by_b_alone = 0;
  for (int i = 0; i < 40; i += 5) {
    const double y0 = 0.003 + 0.0123 * i;
    sim::BoxScene scene;
    scene.add({-4, -3, -0.1}, {3, 3, 0.0}, "floor");
    scene.add({-4, -3, 2.5}, {3, 3, 2.6}, "ceiling");
    scene.add({1.23, -3, 0}, {1.33, 3, 2.5}, "wall");
    scene.add({1.205, y0, 0}, {1.22, y0 + 0.015, 1.0}, "post");
    const auto a = renderFourViews(scene, AgentPose{{0.9125, y0 - 0.2925, 0}, 0.0}, 128);
    const auto b = renderFourViews(scene, AgentPose{{-1.7875, y0 + 0.4075, 0}, 0.0}, 64);
    // Points of the post's front face in occupied voxels whose box is whole but leaves them out.
    auto outside = [&](const std::vector<const std::vector<DepthView>*>& sequence, bool& occupied) {
      OccupancyMapBuilder builder(exactEvidence());
      for (const auto* views : sequence) builder.insertViews(*views);
      const octomap::OcTree& tree = builder.tree();
      int n = 0;
      occupied = false;
      for (double z = 0.855; z < 1.0; z += 0.01) {
        for (double y = y0; y <= y0 + 0.015 + 1e-9; y += 0.005) {
          for (double x : {1.205, 1.2125, 1.22}) {
            const octomap::OcTreeKey k = tree.coordToKey(x, y, z);
            const octomap::OcTreeNode* node = tree.search(k);
            if (node == nullptr || !tree.isNodeOccupied(node)) continue;
            occupied = true;
            const SubVoxelEvidence::Box* e = builder.evidence()->find(k[0], k[1], k[2]);
            if (e == nullptr || e->partial) continue;  // the whole voxel counts where unknown is forbidden
            const Eigen::Vector3d p(x, y, z);
            n += !((p.array() >= e->lo.cast<double>().array() - 1e-4).all() &&
                   (p.array() <= e->hi.cast<double>().array() + 1e-4).all());
          }
        }
      }
      return n;
    };
    bool occupied = false;
    if (outside({&a}, occupied) > 0 || !occupied) continue;  // A's own account holds the post here
    ++positions;
    bool ignored = false;
    missed_by_b_alone += outside({&b}, ignored) > 0;
    SCOPED_TRACE("post at y = " + std::to_string(y0));
    EXPECT_EQ(outside({&a, &b}, ignored), 0) << "A, then B";
    EXPECT_EQ(outside({&b, &a}, ignored), 0) << "B, then A";
  }
  EXPECT_GE(positions, 4) << "control: A's views hold the post at most positions";
  EXPECT_GT(missed_by_b_alone, 0) << "control: B alone leaves the post out of its boxes";
}

TEST(SubVoxelEvidence, NoneForAContinuedMapOrWhenOffAndACloudsVoxelIsWhole) {
  OccupancyMapParams params;
  params.subvoxel_evidence = true;
  EXPECT_EQ(OccupancyMapBuilder(params, std::make_shared<octomap::OcTree>(params.resolution)).evidence(), nullptr)
      << "a map continued from elsewhere holds returns nobody recorded";
  params.subvoxel_evidence = false;
  EXPECT_EQ(OccupancyMapBuilder(params).evidence(), nullptr);
  params.subvoxel_evidence = true;
  OccupancyMapBuilder builder(params);
  builder.insertPointCloud({Eigen::Vector3f(1.01f, 0.02f, 0.53f)}, Eigen::Vector3d(0, 0, 0.5));
  const octomap::OcTreeKey k = builder.tree().coordToKey(1.01, 0.02, 0.53);
  const SubVoxelEvidence::Box* box = builder.evidence()->find(k[0], k[1], k[2]);
  ASSERT_NE(box, nullptr);
  const octomap::point3d c = builder.tree().keyToCoord(k);
  const float half = static_cast<float>(0.5 * params.resolution);
  EXPECT_NEAR(box->lo.x(), c.x() - half, 1e-5);
  EXPECT_NEAR(box->hi.z(), c.z() + half, 1e-5);
  builder.clear();
  EXPECT_EQ(builder.evidence()->size(), 0u);
  params.evidence_noise = 0.2;  // more than a voxel
  EXPECT_THROW(OccupancyMapBuilder{params}, InvalidArgument);
}


// The depth proof: none for a continued map or when off; a cloud's return proves nothing in its
// voxel; views are kept within the budget; clear() forgets them.
TEST(DepthProof, NoneForAContinuedMapOrWhenOffACloudsVoxelProvesNothingAndViewsAreKept) {
  OccupancyMapParams params;
  params.depth_proof = true;
  EXPECT_EQ(OccupancyMapBuilder(params, std::make_shared<octomap::OcTree>(params.resolution)).proof(), nullptr)
      << "a map continued from elsewhere holds returns nobody recorded";
  params.depth_proof = false;
  EXPECT_EQ(OccupancyMapBuilder(params).proof(), nullptr);
  params.depth_proof = true;
  OccupancyMapBuilder builder(params);
  builder.insertPointCloud({Eigen::Vector3f(1.01f, 0.02f, 0.53f)}, Eigen::Vector3d(0, 0, 0.5));
  const octomap::OcTreeKey k = builder.tree().coordToKey(1.01, 0.02, 0.53);
  ASSERT_NE(builder.proof(), nullptr);
  EXPECT_EQ(builder.proof()->markedVoxels(), 1u);
  // Views that see through everything around it (50 m) prove nothing in a cloud's voxel.
  std::vector<DepthView> views = testing::renderFourViews(wallAndBoxRoom(), AgentPose{{0.2, -0.3, 0}, 0.3}, 64);
  for (DepthView& v : views) std::fill(v.depth.data.begin(), v.depth.data.end(), 50.0f);
  builder.insertViews(views);
  EXPECT_EQ(builder.proof()->views(), 4u);
  for (std::uint64_t w : builder.proof()->proven({k[0], k[1], k[2]})) EXPECT_EQ(w, 0u);
  builder.clear();
  EXPECT_EQ(builder.proof()->views(), 0u);
  EXPECT_EQ(builder.proof()->markedVoxels(), 0u);
  params.depth_proof_mb = 0.5;
  EXPECT_THROW(OccupancyMapBuilder{params}, InvalidArgument);
  params.depth_proof_mb = 256.0;
  params.depth_proof_mb = std::nan("");
  EXPECT_THROW(OccupancyMapBuilder{params}, InvalidArgument);
}

// The proof changes nothing of the map (the same voxels with it on and off, bit for bit), and the
// views it keeps prove part of the wall's occupied voxels (the positive control of the test above):
// at 512 px, whose rays lie within the proof's sub-cell (6.25 mm) up to 1.6 m; at 128 px (1.6 cm at
// 1 m) they prove nothing.
TEST(DepthProof, TheMapIsTheSameWithTheProofAndItsViewsProveTheWallsVoxelsInPart) {
  OccupancyMapParams off;
  OccupancyMapParams on = off;
  on.depth_proof = true;
  OccupancyMapBuilder a(off), b(on), sparse(on);
  for (const AgentPose& pose : {AgentPose{{0.2, -0.3, 0}, 0.3}, AgentPose{{-0.2, -1.1, 0}, 1.9}}) {
    const auto views = testing::renderFourViews(wallAndBoxRoom(), pose, 512);
    a.insertViews(views);
    b.insertViews(views);
    sparse.insertViews(testing::renderFourViews(wallAndBoxRoom(), pose, 128));
  }
  const testing::VoxelAgreement agree = testing::compareVoxels(a.tree(), b.tree());
  EXPECT_EQ(agree.occupied_a, agree.occupied_both);
  EXPECT_EQ(agree.occupied_b, agree.occupied_both);
  EXPECT_EQ(agree.free_a, agree.free_both);
  EXPECT_EQ(agree.free_b, agree.free_both);
  EXPECT_GT(agree.occupied_both, 100u);
  // The wall's face x = 1.23 in voxels [1.20, 1.25): the sub-cells before it proven, in most voxels.
  const octomap::OcTree& tree = b.tree();
  int wall = 0, proven = 0, proven_sparse = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it) || std::fabs(it.getX() - 1.225) > 1e-3 || it.getZ() < 0.6 || it.getZ() > 1.2 ||
        std::fabs(it.getY()) > 2.0) {
      continue;
    }
    ++wall;
    const octomap::OcTreeKey k = it.getKey();
    int n = 0;
    for (std::uint64_t w : b.proof()->proven({k[0], k[1], k[2]})) n += static_cast<int>(std::bitset<64>(w).count());
    proven += n > 0 && n < 512;
    for (std::uint64_t w : sparse.proof()->proven({k[0], k[1], k[2]})) proven_sparse += w != 0u;
  }
  EXPECT_GT(wall, 20);
  EXPECT_GT(proven, wall / 2) << "of " << wall << " wall voxels";
  EXPECT_EQ(proven_sparse, 0) << "rays farther apart than a sub-cell prove nothing";
}

// Issue 23: the map is built from the level views and then the map-only views (floor cameras),
// and an observation folder keeps the map views (its own list, floor_*.depth.png), so a captured
// case rebuilds the same map.
TEST(OccupancyMapBuilder, MapViewsAreMappedAfterTheLevelViewsAndSurviveAnObservationFolder) {
  Observation obs;
  obs.agent = AgentPose{Eigen::Vector3d(0.5, -0.25, 0.0), 0.3};
  const CameraIntrinsics k = CameraIntrinsics::fromHfov(6, 4, kPi / 2);
  for (ViewDirection v : kAllViews) {
    ObservationView level;
    level.direction = v;
    level.intrinsics = k;
    level.X_WC = cameraPoseForView(obs.agent, 1.25, v);
    level.depth = DepthImage(6, 4, 1, 2.0f);
    obs.views.push_back(level);
    ObservationView floor = level;
    floor.X_WC = floorCameraPoseForView(obs.agent, 1.25, v, kPi / 4);
    floor.depth = DepthImage(6, 4, 1, 1.5f);
    floor.depth.at(1, 2) = std::numeric_limits<float>::infinity();
    obs.map_views.push_back(floor);
  }
  const std::vector<DepthView> views = depthViewsOf(obs);
  ASSERT_EQ(views.size(), 8u);
  EXPECT_TRUE(views[5].X_WC.isApprox(obs.map_views[1].X_WC));
  const std::string folder = (std::filesystem::temp_directory_path() / "aonav_map_views_observation").string();
  std::filesystem::remove_all(folder);
  writeObservation(obs, folder);
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(folder) / "floor_back.depth.png"));
  const Observation read = readObservation(folder);
  ASSERT_EQ(read.views.size(), 4u);
  ASSERT_EQ(read.map_views.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(read.map_views[i].direction, obs.map_views[i].direction);
    EXPECT_TRUE(read.map_views[i].X_WC.isApprox(obs.map_views[i].X_WC, 1e-12));
    EXPECT_EQ(read.map_views[i].depth.data, obs.map_views[i].depth.data) << "millimetres round-trip exactly here";
    EXPECT_EQ(read.views[i].depth.data, obs.views[i].depth.data);
  }
  // Two map views of one direction would share one file name: refused, naming both.
  Observation twice = obs;
  twice.map_views[3].direction = ViewDirection::kLeft;
  std::filesystem::remove_all(folder);
  writeObservation(twice, folder);
  try {
    readObservation(folder);
    ADD_FAILURE() << "two left map views read";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("map_views[3].name"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("map_views[1]"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace aonav::perception
