// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/existence_oracle.hpp"

#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"

namespace aonav::benchmarks {
namespace {

// A hand-made room: 3 m x 3 m of observed space (a one-voxel floor under z = 0, free air up to
// 2 m), everything else unobserved, and solid boxes (walls) standing on the floor.
std::shared_ptr<octomap::OcTree> room(const std::vector<Eigen::AlignedBox3d>& solids) {
  const double res = 0.05;
  auto tree = std::make_shared<octomap::OcTree>(res);
  for (double x = res / 2; x < 3.0; x += res) {
    for (double y = res / 2; y < 3.0; y += res) {
      for (double z = -res / 2; z < 2.0; z += res) {
        bool occupied = z < 0.0;
        for (const auto& s : solids) occupied = occupied || s.contains(Eigen::Vector3d(x, y, z));
        tree->updateNode(x, y, z, occupied, true);
      }
    }
  }
  tree->updateInnerOccupancy();
  return tree;
}

// A wall across the room at x in [1.4, 1.6], 2 m high, open for y in [door_lo, door_hi] (no door
// when door_hi <= door_lo).
std::vector<Eigen::AlignedBox3d> wallWithDoor(double door_lo, double door_hi) {
  const Eigen::Vector3d lo(1.4, 0.0, 0.0), hi(1.6, 3.0, 2.0);
  if (door_hi <= door_lo) return {Eigen::AlignedBox3d(lo, hi)};
  return {Eigen::AlignedBox3d(lo, Eigen::Vector3d(1.6, door_lo, 2.0)),
          Eigen::AlignedBox3d(Eigen::Vector3d(1.4, door_hi, 0.0), hi)};
}

// Unobserved space is an obstacle: the search cannot leave the room.
planning::ValidatorParams closedPolicy() {
  planning::ValidatorParams vp;
  vp.unknown = planning::UnknownSpace::kOccupied;
  return vp;
}

const Eigen::Vector3d kLeft(0.5, 1.5, 0.0), kRight(2.5, 1.5, 0.0);

TEST(GridExistenceOracle, FindsAPathTheValidatorAcceptsAcrossAnOpenRoom) {
  const planning::OctreePathValidator validator(room({}), closedPolicy());
  const GridExistenceOracle oracle(validator, {});
  const auto path = oracle.findPath(kLeft, kRight);
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(path->front(), kLeft);
  EXPECT_EQ(path->back(), kRight);
  EXPECT_TRUE(validator.validate(*path).collision_free);
}

TEST(GridExistenceOracle, FindsNoPathThroughAWallAcrossTheWholeRoom) {
  const planning::OctreePathValidator validator(room(wallWithDoor(0.0, 0.0)), closedPolicy());
  const GridExistenceOracle oracle(validator, {});
  EXPECT_FALSE(oracle.pathExists(kLeft, kRight));
  EXPECT_FALSE(oracle.pathExists(kRight, kLeft));
}

TEST(GridExistenceOracle, GoesThroughADoorWiderThanTheRobot) {
  const planning::OctreePathValidator validator(room(wallWithDoor(2.0, 2.6)), closedPolicy());
  const GridExistenceOracle oracle(validator, {});
  const auto path = oracle.findPath(kLeft, kRight);
  ASSERT_TRUE(path.has_value());
  EXPECT_TRUE(validator.validate(*path).collision_free);
  // It crosses the wall's plane inside the door, 0.1 m (the robot radius) clear of its jambs.
  bool through_door = false;
  for (const Eigen::Vector3d& p : *path) {
    if (p.x() > 1.35 && p.x() < 1.65) {
      EXPECT_GT(p.y(), 2.1);
      EXPECT_LT(p.y(), 2.5);
      through_door = true;
    }
  }
  EXPECT_TRUE(through_door);
}

TEST(GridExistenceOracle, FindsNoPathThroughADoorNarrowerThanTheRobot) {
  // 0.15 m of opening for a robot 0.2 m across.
  const planning::OctreePathValidator validator(room(wallWithDoor(2.0, 2.15)), closedPolicy());
  const GridExistenceOracle oracle(validator, {});
  EXPECT_FALSE(oracle.pathExists(kLeft, kRight));
}

TEST(GridExistenceOracle, SearchesOnlyTheSpansBoxGrownByTheMargin) {
  // The door is 0.75-1.25 m from the straight line between the ends (y = 1.5).
  const planning::OctreePathValidator validator(room(wallWithDoor(2.25, 2.75)), closedPolicy());
  ExistenceOracleParams narrow;
  narrow.search_margin = 0.5;
  EXPECT_FALSE(GridExistenceOracle(validator, narrow).pathExists(kLeft, kRight));
  ExistenceOracleParams wide;
  wide.search_margin = 1.5;
  EXPECT_TRUE(GridExistenceOracle(validator, wide).pathExists(kLeft, kRight));
}

TEST(GridExistenceOracle, FindsNoPathToAnEndInsideAnObstacleOrInUnobservedSpace) {
  const std::vector<Eigen::AlignedBox3d> block = {
      Eigen::AlignedBox3d(Eigen::Vector3d(2.3, 1.3, 0.0), Eigen::Vector3d(2.7, 1.7, 1.0))};
  const planning::OctreePathValidator validator(room(block), closedPolicy());
  const GridExistenceOracle oracle(validator, {});
  EXPECT_FALSE(oracle.pathExists(kLeft, kRight));                      // inside the block
  EXPECT_FALSE(oracle.pathExists(kLeft, Eigen::Vector3d(3.5, 1.5, 0)));  // beyond the room
  EXPECT_TRUE(oracle.pathExists(kLeft, Eigen::Vector3d(2.0, 2.5, 0)));
  // 5 cm from the block's face: the disc cannot stand there, though a free lattice node (x = 2.15,
  // 15 cm from the face) lies within one cell of it.
  ExistenceOracleParams coarse;
  coarse.cell = 0.15;
  EXPECT_FALSE(GridExistenceOracle(validator, coarse).pathExists(kLeft, Eigen::Vector3d(2.25, 1.5, 0)));
  EXPECT_TRUE(GridExistenceOracle(validator, coarse).pathExists(kLeft, Eigen::Vector3d(2.15, 1.5, 0)));
}

TEST(GridExistenceOracle, FollowsTheValidatorsUnknownSpacePolicy) {
  // Beyond the wall's end (y > 3) there is no map: only a policy that calls unknown space free
  // (and no floor check, as there is no floor there) lets the search walk around it.
  const std::vector<Eigen::AlignedBox3d> wall = {
      Eigen::AlignedBox3d(Eigen::Vector3d(1.4, 0.0, 0.0), Eigen::Vector3d(1.6, 3.0, 2.0))};
  const auto map = room(wall);
  planning::ValidatorParams open;
  open.unknown = planning::UnknownSpace::kFree;
  open.floor_check = false;
  ExistenceOracleParams params;
  params.search_margin = 2.0;
  EXPECT_TRUE(GridExistenceOracle(planning::OctreePathValidator(map, open), params).pathExists(kLeft, kRight));
  EXPECT_FALSE(GridExistenceOracle(planning::OctreePathValidator(map, closedPolicy()), params).pathExists(kLeft, kRight));
}

TEST(ExistenceOracleParams, RejectsBadValuesByName) {
  ExistenceOracleParams p;
  p.cell = 0.0;
  try {
    p.validate();
    FAIL() << "cell 0 accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("oracle.cell"), std::string::npos) << e.what();
  }
  p = {};
  p.search_margin = -1.0;
  EXPECT_THROW(p.validate(), InvalidArgument);
}

}  // namespace
}  // namespace aonav::benchmarks
