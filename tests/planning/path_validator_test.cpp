// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_validator.hpp"
#include "aonav/planning/path_repairer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <random>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"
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
  // The floor the robot's centre must keep a radius from (the columns nearer than radius + one voxel,
  // 0.15 m) reaches the unobserved x >= 2.0 when its centre passes x = 1.85 (the body itself at 1.9).
  EXPECT_NEAR(v.first_hit->x(), 1.85, 0.02);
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

// A flat, fully observed room (floor voxels occupied below z = 0, free space above) over
// [0, 4] x [-1, 1], with `hole(x, y)` columns whose floor layer was seen through (free) and a
// lower floor 1 m down, and `unseen(x, y, z)` voxels never observed (floor layer included).
std::shared_ptr<octomap::OcTree> room(const std::function<bool(double, double)>& hole,
                                      const std::function<bool(double, double, double)>& unseen) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 4.0; x += 0.05) {
    for (double y = -0.975; y < 1.0; y += 0.05) {
      for (double z = -1.125; z < 1.7; z += 0.05) {
        if (hole(x, y)) {
          tree->updateNode(x, y, z, z < -1.0, false);  // seen through to the lower floor
        } else if (z < -0.1) {
          continue;  // under the floor: never seen
        } else if (unseen(x, y, z)) {
          continue;
        } else {
          tree->updateNode(x, y, z, z < 0.0, false);
        }
      }
    }
  }
  tree->updateInnerOccupancy();
  return tree;
}

// A validator reads the map through bricks of voxel states that each thread also remembers in a
// cache of its own: validators of two maps queried in turn on one thread, and validators made and
// destroyed one after another (a new one may reuse the last one's memory), each answer for their own
// map. The maps differ only in a stairwell across the segment's middle.
TEST(OctreePathValidator, ValidatorsOfTwoMapsQueriedInTurnOnOneThreadEachAnswerForItsOwnMap) {
  const auto with_hole = room([](double x, double y) { return x > 1.5 && x < 2.5 && std::fabs(y) < 0.5; },
                              [](double, double, double) { return false; });
  const auto without = room([](double, double) { return false; }, [](double, double, double) { return false; });
  const Path3 across{{0.5, 0.0, 0.0}, {3.5, 0.0, 0.0}};
  const OctreePathValidator a(with_hole, ValidatorParams{});
  const OctreePathValidator b(without, ValidatorParams{});
  for (int round = 0; round < 3; ++round) {
    EXPECT_EQ(a.validate(across).segments[0].status, SegmentStatus::kUnsupported) << "round " << round;
    EXPECT_TRUE(b.validate(across).collision_free) << "round " << round;
  }
  for (int round = 0; round < 6; ++round) {
    const bool hole = round % 2 == 0;
    const auto validator = std::make_unique<OctreePathValidator>(hole ? with_hole : without, ValidatorParams{});
    EXPECT_EQ(validator->validate(across).collision_free, !hole) << "round " << round;
  }
}

// Issue 10, defect 4: both ends of the segment stand on the floor, its middle crosses a stairwell
// the map has seen through. It is unsupported, first_hit at the gap's edge (where the footprint
// disc no longer covers floor), not free as when only end points were compared.
TEST(OctreePathValidator, ASegmentAcrossAStairwellIsUnsupportedAtItsEdge) {
  const auto tree = room([](double x, double y) { return x > 1.5 && x < 2.5 && std::fabs(y) < 0.5; },
                         [](double, double, double) { return false; });
  const OctreePathValidator validator(tree, ValidatorParams{});
  const Path3 path{{0.5, 0, 0}, {3.5, 0, 0}};
  const PathVerdict v = validator.validate(path);
  EXPECT_FALSE(v.collision_free);
  ASSERT_EQ(v.segments[0].status, SegmentStatus::kUnsupported);
  ASSERT_TRUE(v.segments[0].first_hit);
  // The disc (r = 0.1) holds no whole floor voxel once its centre is within r of the edge at 1.5.
  EXPECT_GT(v.segments[0].first_hit->x(), 1.5 - 0.1 - 0.05 - 1e-9);
  EXPECT_LT(v.segments[0].first_hit->x(), 1.5 + 0.1 + 0.01);
  EXPECT_FALSE(validator.isSegmentFree(path[0], path[1]));
  EXPECT_LT(validator.freeFraction(path[0], path[1]), (1.5 + 0.1 - 0.5) / 3.0);
  EXPECT_FALSE(validator.isPointFree({2.0, 0, 0})) << "standing over the opening";
  // Beside the opening the floor carries the robot.
  EXPECT_TRUE(validator.validate({{0.5, 0.75, 0}, {3.5, 0.75, 0}}).collision_free);
  // Only with the floor check switched off (a map that never sees the floor) does it pass.
  ValidatorParams off;
  off.floor_check = false;
  EXPECT_TRUE(OctreePathValidator(tree, off).validate(path).collision_free);
  EXPECT_NE(describePolicy(off).find("NOT checked"), std::string::npos);
}

// Issue 22, item 3: support as Habitat's navmesh erosion defines it. The footprint's centre keeps at
// least a radius from a floor gap: on the stairwell's edge, and half a radius from it, the robot is
// refused (the old rule took one floor voxel inside the footprint as support, so a robot half over
// the 1 m drop was free); a radius and a half from it, it is free. A path along the edge is
// unsupported; its repair keeps the centre a radius from the hole everywhere (the old repair's
// detour passed 2 cm inside it).
TEST(OctreePathValidator, TheFootprintsCentreKeepsARadiusFromAFloorGap) {
  const auto tree = room([](double x, double y) { return x > 1.5 && x < 2.5 && std::fabs(y) < 0.5; },
                         [](double, double, double) { return false; });
  ValidatorParams p;
  p.unknown = UnknownSpace::kOccupied;  // the room is observed whole
  const OctreePathValidator validator(tree, p);
  const double r = p.robot.radius;
  EXPECT_FALSE(validator.isPointFree({1.5, 0, 0})) << "centre on the edge";
  EXPECT_FALSE(validator.isPointFree({1.5 - 0.5 * r, 0, 0})) << "half a radius from it";
  EXPECT_TRUE(validator.isPointFree({1.5 - 1.5 * r, 0, 0})) << "a radius and a half from it";
  EXPECT_TRUE(validator.isPointFree({2.0, 0.5 + 1.5 * r, 0})) << "beside its side";
  const Path3 along{{1.0, 0.5, 0}, {3.0, 0.5, 0}};
  const PathVerdict v = validator.validate(along);
  ASSERT_FALSE(v.collision_free);
  EXPECT_EQ(v.segments[0].status, SegmentStatus::kUnsupported);
  // Across the stairwell: the repair goes round it, its centre a radius from the hole all along.
  const Path3 across{{0.5, 0.1, 0}, {3.5, -0.1, 0}};
  const OmplPathRepairer repairer(validator, RepairParams{});
  const RepairResult repaired = repairer.repair(across, validator.validate(across));
  ASSERT_EQ(repaired.status, RepairStatus::kRepaired) << repaired.message;
  const Eigen::Vector2d hole_lo(1.5, -0.5), hole_hi(2.5, 0.5);
  double closest = 1e9;
  for (size_t i = 0; i + 1 < repaired.points.size(); ++i) {
    closest = std::min(closest, segmentRectangleDistance(repaired.points[i].head<2>(), repaired.points[i + 1].head<2>(),
                                                         hole_lo, hole_hi));
  }
  EXPECT_GE(closest, r) << "the detour's centre comes within a radius of the stairwell";
}

// Issue 23: floor cameras look down into a stairwell and hit its walls' faces just under the rim;
// where a face lies on a voxel face those hits fall in the stairwell's own columns, occupied voxels
// within the floor band over the space seen through. Such a stack over two observed free voxels is
// no floor; an occupied voxel over unobserved space is (a floor seen from above), and so is one over
// a single free voxel then unobserved space (a floor's top on a voxel face, rounded).
TEST(OctreePathValidator, AWallsFaceOverSpaceSeenThroughIsNoFloor) {
  const auto slot = [](double x, double) { return x > 1.5 && x < 1.6; };  // 10 cm wide, seen through
  const Eigen::Vector3d centre(1.55, 0.0, 0.0);
  ValidatorParams p;
  p.unknown = UnknownSpace::kOccupied;
  EXPECT_FALSE(OctreePathValidator(room(slot, [](double, double, double) { return false; }), p).isPointFree(centre))
      << "control: the slot seen through is a gap";
  // The room of room() with the faces' hits at the slot's top voxel; under them `free_voxels_under`
  // voxels seen free, then nothing observed (-1: seen through down to the lower floor).
  auto withFaces = [&](int free_voxels_under) {
    auto tree = std::make_shared<octomap::OcTree>(0.05);
    for (double x = 0.025; x < 4.0; x += 0.05) {
      for (double y = -0.975; y < 1.0; y += 0.05) {
        for (int k = 0; k < 57; ++k) {
          const double z = -1.125 + 0.05 * k;
          if (!slot(x, y)) {
            if (z >= -0.1) tree->updateNode(x, y, z, z < 0.0, false);
          } else if (z > -0.05 && z < 0.0) {
            tree->updateNode(x, y, z, true, false);  // a face's hits, in the band
          } else if (z > 0.0 || free_voxels_under < 0 || z > -0.05 - 0.05 * free_voxels_under) {
            tree->updateNode(x, y, z, free_voxels_under < 0 && z < -1.0, false);
          }
        }
      }
    }
    tree->updateInnerOccupancy();
    return OctreePathValidator(tree, p).isPointFree(centre);
  };
  EXPECT_FALSE(withFaces(-1)) << "faces over the stairwell seen through to its floor";
  EXPECT_FALSE(withFaces(2)) << "over two voxels seen free";
  EXPECT_TRUE(withFaces(1)) << "over one free voxel, then unobserved: a floor on a voxel face";
  EXPECT_TRUE(withFaces(0)) << "over unobserved space: a floor seen from above";
}

// A stairwell seen through only near its mouth (its depths never observed) beside the robot. Under
// occupied it is a gap. Under blind_region the unobserved voxels below its mouth lie in the cameras'
// blind region, which the policy lets the robot assume as floor (a 15 cm step down looks the same
// there): that concession is the policy's, and the judge counts what it lets through apart
// (unobserved_misses). This test pins both answers so that a change to either is seen.
TEST(OctreePathValidator, AStairwellSeenThroughAtItsMouthIsAGapUnlessThePolicyAssumesItsDepths) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 4.0; x += 0.05) {
    for (double y = -0.975; y < 1.0; y += 0.05) {
      const bool hole = x > 1.0 && x < 2.0 && std::fabs(y) < 0.5;
      for (double z = -0.075; z < 1.7; z += 0.05) {
        if (hole && z < -0.05) continue;  // the stairwell's depths: never seen
        if (!hole && z < -0.05) continue;
        tree->updateNode(x, y, z, !hole && z < 0.0, false);
      }
    }
  }
  tree->updateInnerOccupancy();
  ValidatorParams p;
  p.viewpoint = Viewpoint{Eigen::Vector3d(0.9, 0, 0), 0.0};  // the stairwell's depths are below its views
  const OctreePathValidator validator(tree, p);
  ASSERT_TRUE(validator.voxelIsBlind({1.325, 0.025, -0.125})) << "the voxels under the mouth are blind";
  EXPECT_TRUE(validator.isPointFree({1.5, 0, 0})) << "blind_region assumes the unobserved floor below the mouth";
  const auto strict = validator.withUnknown(UnknownSpace::kOccupied);
  EXPECT_FALSE(strict->isPointFree({1.5, 0, 0})) << "standing over the stairwell";
  const PathVerdict v = strict->validate({{0.5, 0, 0}, {3.0, 0, 0}});
  ASSERT_FALSE(v.collision_free);
  EXPECT_NE(v.segments[0].status, SegmentStatus::kFree);
  EXPECT_TRUE(strict->isPointFree({0.5, 0, 0})) << "beside it the floor carries the robot";
}

// Issue 22, item 2: the body stands on the observed floor, not on the path's z. A path given 0.14 m
// above the floor passed over a 0.14 m box (the checked volume started at the path's own height
// plus the clearance); placed on the floor it hits the box, as the same path on the floor does.
// Beside the box, the raised path is free (it is placed on the floor there too).
TEST(OctreePathValidator, APathGivenAboveTheFloorIsCheckedStandingOnIt) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 4.0; x += 0.05) {
    for (double y = -0.975; y < 1.0; y += 0.05) {
      for (double z = -0.075; z < 1.7; z += 0.05) {
        const bool box = x > 1.5 && x < 1.7 && std::fabs(y) < 0.3 && z < 0.14;
        tree->updateNode(x, y, z, z < 0.0 || box, false);
      }
    }
  }
  tree->updateInnerOccupancy();
  ValidatorParams p;
  p.unknown = UnknownSpace::kOccupied;
  const OctreePathValidator validator(tree, p);
  for (const double dz : {0.14, 0.1, 0.06}) {
    const Path3 raised{{0.5, 0, dz}, {3.0, 0, dz}};
    EXPECT_EQ(validator.validate(raised).segments[0].status, SegmentStatus::kCollision) << "given " << dz << " m up";
    EXPECT_TRUE(validator.validate({{0.5, 0.8, dz}, {3.0, 0.8, dz}}).collision_free) << "beside the box, " << dz << " m up";
  }
  EXPECT_EQ(validator.validate({{0.5, 0, 0}, {3.0, 0, 0}}).segments[0].status, SegmentStatus::kCollision);
  EXPECT_NEAR(*validator.floorHeight({0.5, 0.8, 0.14}), 0.0, 1e-6) << "a raised foot stands on the floor";
  EXPECT_NEAR(*validator.floorHeight({0.5, 0.8, -0.02}), -0.02, 1e-6) << "a foot within its floor voxel keeps its height";
}

// Issue 10, defect 2: unobserved space is an obstacle by default, except inside the blind region
// of the cameras at the robot's pose; one policy for the volume and the floor.
TEST(OctreePathValidator, TheShippedPolicyBlocksUnknownSpaceOutsideTheBlindRegion) {
  const auto tree = room([](double, double) { return false; },
                         [](double x, double y, double z) {
                           return x > 2.5 && x < 3.0 && std::fabs(y) < 0.5 && (z < 0.3 || x < 2.8);
                         });
  const ValidatorParams shipped;
  ASSERT_EQ(shipped.unknown, UnknownSpace::kBlindRegion);
  const OctreePathValidator validator(tree, shipped);
  const Path3 into{{0.5, 0, 0}, {3.5, 0, 0}};
  const PathVerdict v = validator.withViewpoint(Viewpoint{into[0], std::nullopt})->validate(into);
  ASSERT_EQ(v.segments[0].status, SegmentStatus::kUnknown) << "never observed, far from the robot";
  // The unobserved floor at x >= 2.5 comes within radius + one voxel of the centre at x = 2.35.
  EXPECT_NEAR(v.segments[0].first_hit->x(), 2.35, 0.02);
  ValidatorParams lenient;
  lenient.unknown = UnknownSpace::kFree;
  EXPECT_TRUE(OctreePathValidator(tree, lenient).validate(into).collision_free);
  // Its low part (z < 0.3) right beside the robot is below its cameras' views: blind, allowed.
  const Path3 beside{{2.95, 0.8, 0}, {2.95, 0.45, 0}};
  const auto standing_there = validator.withViewpoint(Viewpoint{beside[0], std::nullopt});
  EXPECT_TRUE(standing_there->validate(beside).collision_free) << "the robot stands next to it";
  // Issue 22, item 5: without the cameras' viewpoint there is no blind region (it used to be assumed
  // at the path's first point): the shipped policy answers as under occupied.
  EXPECT_FALSE(validator.validate(beside).collision_free);
  EXPECT_EQ(effectiveUnknown(shipped), UnknownSpace::kOccupied);
  EXPECT_NE(describePolicy(shipped).find("as occupied"), std::string::npos);
  ValidatorParams strict;
  strict.unknown = UnknownSpace::kOccupied;
  EXPECT_FALSE(OctreePathValidator(tree, strict).validate(beside).collision_free);
  // Without a viewpoint the per-segment calls have no blind region at all.
  EXPECT_FALSE(validator.isSegmentFree(beside[0], beside[1]));
  const auto seen_from = validator.withViewpoint(Viewpoint{beside[0], std::nullopt});
  EXPECT_TRUE(seen_from->isSegmentFree(beside[0], beside[1]));
}

TEST(OctreePathValidator, TheBlindRegionIsOutsideEveryViewsFrustum) {
  const auto tree = room([](double, double) { return false; }, [](double, double, double) { return false; });
  ValidatorParams p;
  p.viewpoint = Viewpoint{Eigen::Vector3d(1.0, 0, 0), 0.0};  // cameras at z = 1.25, facing +x, +y, -x, -y
  const OctreePathValidator v(tree, p);
  EXPECT_TRUE(v.voxelIsBlind({1.525, 0.025, 0.025})) << "floor 0.5 m ahead, 1.2 m below the camera";
  EXPECT_FALSE(v.voxelIsBlind({3.025, 0.025, 0.025})) << "floor 2 m ahead is in the front view";
  EXPECT_FALSE(v.voxelIsBlind({2.025, 0.025, 1.225})) << "level with the camera";
  EXPECT_TRUE(v.voxelIsBlind({1.025, 0.025, 1.575})) << "just above the camera";
  // Along the diagonal the four views' pyramid reaches further than the inscribed cone: the floor
  // 1.0 m ahead and 1.0 m to the side (1.41 m away) is below the front and left views' bottom edges.
  EXPECT_TRUE(v.voxelIsBlind({1.975, 0.975, 0.025}));
  ValidatorParams cone = p;
  cone.viewpoint->yaw.reset();
  EXPECT_FALSE(OctreePathValidator(tree, cone).voxelIsBlind({1.975, 0.975, 0.025}));
  ValidatorParams none;
  EXPECT_FALSE(OctreePathValidator(tree, none).voxelIsBlind({1.025, 0.025, 0.025})) << "no viewpoint, no region";
}

// Issue 23: the repairer's planning policy (BlindScope::kOwnColumn) keeps the blind region above the
// cameras (nothing sees the band up to the robot's top near them, and every move from the viewpoint
// passes the robot's head through it) but, below them, only the robot's own column. Before, a detour
// could not leave the robot at all: at an episode's first observation every motion of more than a
// few centimetres met the unseen band above the cameras outside the own column.
TEST(OctreePathValidator, PlanningKeepsTheBlindRegionAboveTheCamerasAndBelowThemOnlyTheOwnColumn) {
  const Eigen::Vector3d foot(1.0, 0, 0);
  // What the level views (90 deg vertical field of view, at 1.25 m) cannot see near their centre:
  // voxels wholly above their upper edges, which rise at 45 deg (a voxel's corner reaches 0.036 m
  // further than its centre).
  const auto head = room([](double, double) { return false; }, [&](double x, double y, double z) {
    return z - 0.025 - 1.25 > std::hypot(x - foot.x(), y - foot.y()) + 0.036;
  });
  // A low patch of floor-level space 0.3-0.6 m ahead, below the level views' frustums (no floor cameras).
  const auto low = room([](double, double) { return false; }, [&](double x, double y, double z) {
    return z > 0.0 && z < 0.3 && x > 1.3 && x < 1.6 && std::fabs(y) < 0.3;
  });
  ValidatorParams judging;
  judging.viewpoint = Viewpoint{foot, 0.0};
  ValidatorParams planning = judging;
  planning.blind_scope = BlindScope::kOwnColumn;
  ValidatorParams strict = judging;
  strict.unknown = UnknownSpace::kOccupied;
  const Eigen::Vector3d ahead(1.8, 0.0, 0.0);
  for (const double dy : {0.0, 0.4, -0.4}) {
    const Eigen::Vector3d to(ahead.x(), dy, 0.0);
    EXPECT_FALSE(OctreePathValidator(head, strict).isSegmentFree(foot, to)) << "positive control: unobserved";
    EXPECT_TRUE(OctreePathValidator(head, judging).isSegmentFree(foot, to)) << dy;
    EXPECT_TRUE(OctreePathValidator(head, planning).isSegmentFree(foot, to)) << "a detour may leave the robot " << dy;
  }
  EXPECT_TRUE(OctreePathValidator(low, judging).isSegmentFree(foot, ahead)) << "blind below the views: judged free";
  const SegmentVerdict v = OctreePathValidator(low, planning).checkSegment(foot, ahead);
  EXPECT_EQ(v.status, SegmentStatus::kUnknown) << "but never room for a detour";
  // Above the cameras beyond the pyramid's reach, unobserved space blocks under every policy but free.
  const auto far_head = room([](double, double) { return false; }, [&](double x, double y, double z) {
    return z > 1.3 && x > 2.4 && x < 2.8 && std::fabs(y) < 0.3;
  });
  const Eigen::Vector3d far(3.2, 0.0, 0.0);
  EXPECT_FALSE(OctreePathValidator(far_head, judging).isSegmentFree(foot, far));
  EXPECT_FALSE(OctreePathValidator(far_head, planning).isSegmentFree(foot, far));
}

// Issue 23: with floor cameras the blind region below the cameras shrinks to the cone steeper than
// any camera sees (validator.camera_steepest_deg), to nothing when they see straight down; above
// the cameras it stays the level views' pyramid.
TEST(OctreePathValidator, FloorCamerasLeaveBlindOnlyWhatIsSteeperThanAnyCameraSees) {
  const auto tree = room([](double, double) { return false; }, [](double, double, double) { return false; });
  ValidatorParams level;
  level.viewpoint = Viewpoint{Eigen::Vector3d(1.0, 0, 0), 0.0};
  ValidatorParams down = level;
  down.camera_steepest_deg = 90.0;
  ValidatorParams cone = level;
  cone.camera_steepest_deg = 60.0;  // the cone's floor radius: 1.25 / tan 60 = 0.72 m
  const OctreePathValidator l(tree, level), d(tree, down), c(tree, cone);
  const Eigen::Vector3d ahead_half(1.525, 0.025, 0.025), ahead_09(1.925, 0.025, 0.025), under(1.025, 0.025, 0.025);
  const Eigen::Vector3d above(1.025, 0.025, 1.575);
  EXPECT_TRUE(l.voxelIsBlind(ahead_half) && l.voxelIsBlind(ahead_09) && l.voxelIsBlind(under)) << "positive control";
  EXPECT_FALSE(d.voxelIsBlind(ahead_half) || d.voxelIsBlind(ahead_09) || d.voxelIsBlind(under));
  EXPECT_TRUE(c.voxelIsBlind(ahead_half) && c.voxelIsBlind(under));
  EXPECT_FALSE(c.voxelIsBlind(ahead_09)) << "beyond the cone, inside the level views' pyramid";
  EXPECT_TRUE(l.voxelIsBlind(above) && d.voxelIsBlind(above) && c.voxelIsBlind(above)) << "above the cameras";
  ValidatorParams steep = level;
  steep.camera_steepest_deg = 89.9;  // 256 px floor cameras at 45 deg: straight down lies just outside
  EXPECT_TRUE(OctreePathValidator(tree, steep).voxelIsBlind(under)) << "the column under the cameras";
  EXPECT_FALSE(OctreePathValidator(tree, steep).voxelIsBlind({1.125, 0.025, 0.025}));
  EXPECT_NE(describePolicy(down).find("nothing below them"), std::string::npos) << describePolicy(down);
  for (const double bad : {0.0, 90.5, std::numeric_limits<double>::quiet_NaN()}) {
    ValidatorParams wrong = level;
    wrong.camera_steepest_deg = bad;
    EXPECT_THROW(wrong.validate(), InvalidArgument) << bad;
  }
}

// What the validator calls blind no camera sees: a voxel counts as blind when some part of it lies
// outside every camera's frustum, so over random viewpoints and floor-camera tilts, every voxel
// called blind has a point (its corners and its footprint's point nearest the cameras, at its
// bottom and top) that projects into no camera's image, level views and floor cameras at their
// real poses: judged by projecting, not by the validator's geometry.
TEST(OctreePathValidator, AVoxelCalledBlindHasAPartNoCameraSees) {
  const auto tree = room([](double, double) { return false; }, [](double, double, double) { return false; });
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> yaw(-kPi, kPi), tilt(0.2, kPi / 2), offset(-1.8, 1.8), height(-0.1, 1.9);
  const CameraModel camera(CameraIntrinsics::fromHfov(64, 64, kPi / 2));
  const double h = 0.025;
  int blind = 0, unseen_not_blind = 0;
  for (int seed = 0; seed < 20; ++seed) {
    AgentPose agent;
    agent.p_WB = Eigen::Vector3d(2.0, 0.0, 0.0);
    agent.yaw = yaw(rng);
    const double pitch = tilt(rng);
    std::vector<Eigen::Isometry3d> cameras;
    double steepest = 0.0;
    for (ViewDirection v : kAllViews) {
      cameras.push_back(cameraPoseForView(agent, 1.25, v));
      cameras.push_back(floorCameraPoseForView(agent, 1.25, v, pitch));
    }
    for (const auto& X_WC : cameras) steepest = std::max(steepest, steepestDepression(camera, X_WC));
    ValidatorParams p;
    p.viewpoint = Viewpoint{agent.p_WB, agent.yaw};
    p.camera_steepest_deg = std::min(90.0, steepest * 180 / kPi);
    const OctreePathValidator validator(tree, p);
    auto seen = [&](const Eigen::Vector3d& q) {
      for (const auto& X_WC : cameras) {
        const auto px = camera.project(X_WC.inverse() * q);
        if (px && px->x() >= 0 && px->x() <= 63 && px->y() >= 0 && px->y() <= 63) return true;
      }
      return false;
    };
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3d c(std::floor((2.0 + offset(rng)) / 0.05) * 0.05 + h, std::floor(offset(rng) / 0.05) * 0.05 + h,
                              std::floor(height(rng) / 0.05) * 0.05 + h);
      std::vector<Eigen::Vector2d> footprint = {{c.x() - h, c.y() - h}, {c.x() + h, c.y() - h}, {c.x() - h, c.y() + h},
                                                {c.x() + h, c.y() + h}};
      footprint.push_back(agent.p_WB.head<2>().cwiseMax(footprint[0]).cwiseMin(footprint[3]));
      bool some_part_unseen = false;
      for (const auto& xy : footprint) {
        for (const double z : {c.z() - h, c.z() + h}) some_part_unseen |= !seen({xy.x(), xy.y(), z});
      }
      if (validator.voxelIsBlind(c)) {
        ++blind;
        EXPECT_TRUE(some_part_unseen) << "seed " << seed << ": voxel " << c.transpose() << " called blind is seen";
      } else if (some_part_unseen && c.z() + h < 1.25) {
        ++unseen_not_blind;  // below the cameras the cone lies inside the true region (conservative)
      }
    }
  }
  EXPECT_GT(blind, 50) << "the property was exercised";
  EXPECT_GT(unseen_not_blind, 0) << "the cone is smaller than the true blind region somewhere";
}

// Issue 10, defect 3: nothing the validator cannot decide is free. Non-finite points and points
// far outside the map are refused (the message names the point), quickly; verdicts start blocked.
TEST(OctreePathValidator, FailsClosedOnNonFiniteAndFarAwayPoints) {
  const auto tree = room([](double, double) { return false; }, [](double, double, double) { return false; });
  const OctreePathValidator validator(tree, ValidatorParams{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d ok(1, 0, 0), bad(nan, 0, 0), far(1e300, 0, 0), inf(0, std::numeric_limits<double>::infinity(), 0);
  for (const Eigen::Vector3d& p : {bad, far, inf}) {
    EXPECT_THROW(validator.checkSegment(ok, p), InvalidArgument);
    EXPECT_THROW(validator.checkSegment(p, ok), InvalidArgument);
    EXPECT_THROW(validator.isSegmentFree(ok, p), InvalidArgument);
    EXPECT_THROW(validator.freeFraction(ok, p), InvalidArgument);
    EXPECT_THROW(validator.isPointFree(p), InvalidArgument);
  }
  const auto start = std::chrono::steady_clock::now();
  try {
    validator.validate({ok, far});
    ADD_FAILURE() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("path.points[1]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the map"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  EXPECT_FALSE(PathVerdict{}.collision_free) << "a verdict nobody filled in is not free";
  EXPECT_NE(SegmentVerdict{}.status, SegmentStatus::kFree);
  // 9 m beyond the map is still judged (all unknown there: blocked), 11 m is refused.
  EXPECT_FALSE(validator.validate({ok, {12.9, 0, 0}}).collision_free);
  EXPECT_THROW(validator.validate({ok, {15.5, 0, 0}}), InvalidArgument);
}

// The octree walk that finds unobserved space agrees with asking every voxel the sweep touches.
TEST(OctreePathValidator, UnknownSpaceFoundByTheTreeWalkMatchesAVoxelByVoxelScan) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> coord(0.2, 3.8), size(0.05, 0.6);
  int blocked = 0, checked = 0;
  for (int world = 0; world < 6; ++world) {
    std::vector<Eigen::AlignedBox3d> pockets;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d c(coord(rng), coord(rng) - 2.0, 0.2 + size(rng));
      const Eigen::Vector3d h(size(rng) / 2, size(rng) / 2, size(rng) / 2);
      pockets.emplace_back(c - h, c + h);
    }
    auto tree = std::make_shared<octomap::OcTree>(0.05);
    for (double x = 0.025; x < 4.0; x += 0.05) {
      for (double y = -1.975; y < 2.0; y += 0.05) {
        for (double z = -0.025; z < 1.7; z += 0.05) {
          const Eigen::Vector3d p(x, y, z);
          if (std::any_of(pockets.begin(), pockets.end(), [&](const auto& b) { return b.contains(p); })) continue;
          tree->updateNode(x, y, z, z < 0.0, false);
        }
      }
    }
    tree->updateInnerOccupancy();
    tree->prune();
    ValidatorParams params;
    params.unknown = UnknownSpace::kOccupied;
    params.floor_check = false;
    const OctreePathValidator validator(tree, params);
    const double r = params.robot.checkedRadius() + kContactMargin;
    for (int i = 0; i < 150; ++i) {
      const Eigen::Vector3d a(coord(rng), coord(rng) - 2.0, 0), b(coord(rng), coord(rng) - 2.0, 0);
      bool unknown = false;
      for (double x = 0.025; x < 4.0 && !unknown; x += 0.05) {
        for (double y = -1.975; y < 2.0 && !unknown; y += 0.05) {
          if (segmentRectangleDistance(a.head<2>(), b.head<2>(), {x - 0.025, y - 0.025}, {x + 0.025, y + 0.025}) > r) {
            continue;
          }
          for (double z = 0.125; z < 1.5 + kContactMargin + 0.025 && !unknown; z += 0.05) {
            unknown = tree->search(x, y, z) == nullptr;
          }
        }
      }
      EXPECT_EQ(validator.isSegmentFree(a, b), !unknown) << a.transpose() << " -> " << b.transpose();
      blocked += unknown;
      ++checked;
    }
  }
  EXPECT_GT(blocked, 50);
  EXPECT_LT(blocked, checked - 50);
}

}  // namespace
}  // namespace aonav::planning
