// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_validator.hpp"

#include <random>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/perception/map_io.hpp"
#include "support/shared_data.hpp"
#include "support/voxel_world.hpp"

namespace aonav::planning {
namespace {

using aonav::testing::generateVoxelWorld;
using aonav::testing::occupiedBoxes;
using aonav::testing::oracleClearance;

struct OracleTally {
  int checked = 0, hits = 0, misses = 0, false_alarms = 0;
};

// Compares the validator with brute-force geometry on random horizontal segments at floor z.
OracleTally compareWithOracle(const std::shared_ptr<const octomap::OcTree>& map,
                              const Eigen::AlignedBox3d& region, unsigned seed, int count,
                              double max_length) {
  // Collisions against the occupied voxels: what the brute-force geometry knows about.
  ValidatorParams params;
  params.unknown = UnknownSpace::kFree;
  params.floor_check = false;
  const OctreePathValidator validator(map, params);
  const auto boxes = occupiedBoxes(*map);
  const RobotShape& robot = params.robot;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(region.min().x(), region.max().x());
  std::uniform_real_distribution<double> y(region.min().y(), region.max().y());
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> length(0.0, max_length);
  OracleTally tally;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d a(x(rng), y(rng), 0.0);
    const double th = angle(rng);
    const Eigen::Vector3d b = a + length(rng) * Eigen::Vector3d(std::cos(th), std::sin(th), 0);
    const double clearance = oracleClearance(boxes, a, b, robot.checkedRadius(),
                                             robot.checkedBottom(), robot.checkedTop());
    const bool truth = clearance <= 0.0;
    const bool said = validator.checkSegment(a, b).status == SegmentStatus::kCollision;
    ++tally.checked;
    if (truth) ++tally.hits;
    if (truth && !said) {
      ++tally.misses;
      ADD_FAILURE() << "missed collision " << a.transpose() << " -> " << b.transpose()
                    << " penetration " << -clearance;
    }
    if (!truth && said) {
      ++tally.false_alarms;
      EXPECT_LT(clearance, 1.1e-3) << "false alarm farther than the 1 mm contact margin from any obstacle: " << a.transpose()
                                 << " -> " << b.transpose();
    }
  }
  return tally;
}

TEST(OctreePathValidator, AgreesWithBruteForceGeometryOnGeneratedMaps) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const auto world = generateVoxelWorld(seed);
    const OracleTally t = compareWithOracle(world.tree, world.known, seed, 600, 3.0);
    EXPECT_EQ(t.misses, 0) << "seed " << seed;
    EXPECT_GT(t.hits, 100) << "the sample must contain real collisions";
    EXPECT_LT(t.hits, t.checked - 50) << "and free segments";
    EXPECT_LE(t.false_alarms, 3);
  }
}

TEST(OctreePathValidator, AgreesWithBruteForceGeometryOnTheFreiburgMap) {
  AONAV_REQUIRE_SHARED_DATA(file, "octomap/geb079.bt");
  const std::shared_ptr<const octomap::OcTree> map = perception::readOcTree(file);
  const Eigen::AlignedBox3d region(Eigen::Vector3d(-7.5, -7.0, 0), Eigen::Vector3d(30.5, 7.0, 0));
  const OracleTally t = compareWithOracle(map, region, 42, 400, 4.0);
  EXPECT_EQ(t.misses, 0);
  EXPECT_GT(t.hits, 50);
  EXPECT_LE(t.false_alarms, 3);
}

TEST(OctreePathValidator, FirstHitIsWhereTheSweepStartsToCollide) {
  const auto world = generateVoxelWorld(5);
  ValidatorParams params;
  params.unknown = UnknownSpace::kFree;  // collisions only: what the brute-force geometry knows
  params.floor_check = false;
  const OctreePathValidator validator(world.tree, params);
  const auto boxes = occupiedBoxes(*world.tree);
  const RobotShape& robot = params.robot;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> coord(0.3, 5.7);
  int checked = 0;
  for (int i = 0; i < 400 && checked < 60; ++i) {
    const Eigen::Vector3d a(coord(rng), coord(rng), 0), b(coord(rng), coord(rng), 0);
    const SegmentVerdict v = validator.checkSegment(a, b);
    if (v.status != SegmentStatus::kCollision || !validator.isPointFree(a)) continue;
    ++checked;
    ASSERT_TRUE(v.first_hit.has_value());
    const Eigen::Vector3d hit = *v.first_hit;
    const Eigen::Vector3d dir = (b - a).normalized();
    EXPECT_GT(oracleClearance(boxes, a, hit, robot.checkedRadius() + kContactMargin, robot.checkedBottom(),
                              robot.checkedTop() + kContactMargin),
              -1e-6)
        << "the sweep up to first_hit must be free";
    const Eigen::Vector3d beyond = hit + dir * (params.first_hit_tolerance + 1e-3);
    EXPECT_LE(oracleClearance(boxes, a, beyond, robot.checkedRadius() + kContactMargin, robot.checkedBottom(),
                              robot.checkedTop() + kContactMargin),
              1e-6)
        << "and a tolerance further it collides";
  }
  EXPECT_GE(checked, 30);
}

TEST(OctreePathValidator, CatchesAThinLegThatSampledChecksStepOver) {
  auto tree = std::make_shared<octomap::OcTree>(0.02);
  // Known free corridor with one 2 cm leg 7 cm beside the robot's centre line, and a floor.
  for (double x = 0.01; x < 2.0; x += 0.02) {
    for (double y = -0.29; y < 0.3; y += 0.02) {
      for (double z = -0.01; z < 1.6; z += 0.02) {
        const bool leg = std::fabs(x - 1.25) < 0.005 && std::fabs(y - 0.07) < 0.005;
        tree->updateNode(x, y, z, z < 0.0 || leg, false);
      }
    }
  }
  ValidatorParams params;
  const OctreePathValidator validator(tree, params);
  const Eigen::Vector3d a(0.1, 0.0, 0.0), b(1.9, 0.0, 0.0);
  EXPECT_EQ(validator.checkSegment(a, b).status, SegmentStatus::kCollision);
  const SampledCylinderChecker sampled(tree, params.robot, 0.5);
  EXPECT_FALSE(sampled.segmentCollides(a, b)) << "0.5 m samples fall either side of the leg";
  const SampledCylinderChecker dense(tree, params.robot, 0.02);
  EXPECT_TRUE(dense.segmentCollides(a, b));
}

TEST(OctreePathValidator, UnknownSpaceFollowsThePolicy) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 2.0; x += 0.05) {  // observed free only for x < 2
    for (double y = -0.5; y < 0.5; y += 0.05) {
      for (double z = -0.025; z < 1.7; z += 0.05) tree->updateNode(x, y, z, z < 0.0, false);
    }
  }
  ValidatorParams params;
  const Eigen::Vector3d a(0.5, 0, 0), inside(1.5, 0, 0), outside(3.0, 0, 0);
  params.unknown = UnknownSpace::kFree;
  const OctreePathValidator lenient(tree, params);
  EXPECT_EQ(lenient.checkSegment(a, outside).status, SegmentStatus::kFree);
  params.unknown = UnknownSpace::kOccupied;
  const OctreePathValidator strict(tree, params);
  EXPECT_EQ(strict.checkSegment(a, inside).status, SegmentStatus::kFree);
  const SegmentVerdict v = strict.checkSegment(a, outside);
  EXPECT_EQ(v.status, SegmentStatus::kUnknown);
  ASSERT_TRUE(v.first_hit.has_value());
  // The robot (radius 0.1) reaches the unobserved x >= 2.0 when its centre passes x = 1.9.
  EXPECT_NEAR(v.first_hit->x(), 1.9, 0.02);
}

TEST(OctreePathValidator, PointsOffTheFloorAreUnsupported) {
  const auto world = generateVoxelWorld(2);
  const OctreePathValidator validator(world.tree, ValidatorParams{});
  const Path3 path{{0.5, 0.5, 0.0}, {0.6, 0.5, 0.0}, {0.7, 0.5, 0.74}, {0.8, 0.5, 0.0}};
  const PathVerdict v = validator.validate(path);
  ASSERT_EQ(v.segments.size(), 3u);
  EXPECT_FALSE(v.collision_free);
  EXPECT_EQ(v.segments[1].status, SegmentStatus::kUnsupported);
  EXPECT_EQ(v.segments[2].status, SegmentStatus::kUnsupported);
  EXPECT_TRUE(v.segments[1].first_hit->isApprox(path[2]));
  EXPECT_EQ(v.firstBlocked(), std::optional<size_t>(1));
}

TEST(OctreePathValidator, FloorVoxelsNeverCountAndBadInputIsNamed) {
  const auto world = generateVoxelWorld(3);
  const OctreePathValidator validator(world.tree, ValidatorParams{});
  // Points standing on the occupied floor layer, clear of obstacles, are free.
  const auto boxes = occupiedBoxes(*world.tree);
  const RobotShape robot;
  int clear_points = 0;
  for (double x = 0.3; x < 5.7; x += 0.5) {
    for (double y = 0.3; y < 5.7; y += 0.5) {
      const Eigen::Vector3d p(x, y, 0.0);
      if (oracleClearance(boxes, p, p, robot.checkedRadius(), robot.checkedBottom(),
                          robot.checkedTop()) < 0.02) {
        continue;
      }
      ++clear_points;
      EXPECT_TRUE(validator.isPointFree(p)) << p.transpose();
    }
  }
  EXPECT_GT(clear_points, 20);
  ValidatorParams bad;
  bad.robot.ground_clearance = 2.0;
  EXPECT_THROW(OctreePathValidator(world.tree, bad), InvalidArgument);
  EXPECT_THROW(OctreePathValidator(nullptr, ValidatorParams{}), InvalidArgument);
  EXPECT_THROW(validator.validate({}), InvalidArgument);
}

}  // namespace
}  // namespace aonav::planning

namespace aonav::planning {
namespace {

TEST(OctreePathValidator, IsSegmentFreeAgreesWithCheckSegment) {
  const auto world = aonav::testing::generateVoxelWorld(8);
  for (UnknownSpace policy : {UnknownSpace::kFree, UnknownSpace::kOccupied}) {
    ValidatorParams params;
    params.unknown = policy;
    const OctreePathValidator validator(world.tree, params);
    std::mt19937 rng(8);
    std::uniform_real_distribution<double> coord(-0.5, 6.5);
    int blocked = 0;
    for (int i = 0; i < 300; ++i) {
      const Eigen::Vector3d a(coord(rng), coord(rng), 0), b(coord(rng), coord(rng), 0);
      const bool free = validator.isSegmentFree(a, b);
      EXPECT_EQ(free, validator.checkSegment(a, b).status == SegmentStatus::kFree);
      blocked += !free;
    }
    EXPECT_GT(blocked, 50);
  }
}

}  // namespace
}  // namespace aonav::planning
