// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/nav_mesh.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/apartment_generator.hpp"

namespace aonav::sim {
namespace {

// An L-shaped corridor 1 m wide: x in [0, 10] at y in [0, 1], then y in [0, 10] at x in [9, 10].
TriangleMesh lCorridor() {
  TriangleMesh mesh;
  const auto floor = mesh.addObject({"floor", "", {150, 120, 90}, {}});
  mesh.addBox({0, 0, -0.1}, {10, 1, 0}, floor, {150, 120, 90});
  mesh.addBox({9, 1, -0.1}, {10, 10, 0}, floor, {150, 120, 90});
  return mesh;
}

TEST(NavMesh, GeodesicRoundsTheCornerOfAnLCorridor) {
  const NavMesh nav(lCorridor(), NavMeshParams{});
  const Eigen::Vector3d a(0.5, 0.5, 0), b(9.5, 9.5, 0);
  // The walkable area is eroded by the agent radius (0.1 m): the inner corner is (9.1, 0.9).
  const Eigen::Vector2d corner(9.1, 0.9);
  const double expected = (corner - a.head<2>()).norm() + (b.head<2>() - corner).norm();
  const double geodesic = nav.geodesicDistance(a, b);
  EXPECT_NEAR(geodesic, expected, 0.15);
  EXPECT_GT(geodesic, (b - a).norm() + 4.0) << "far longer than the straight line";
  const auto path = nav.shortestPath(a, b);
  ASSERT_TRUE(path.has_value());
  EXPECT_GE(path->size(), 3u);
  EXPECT_NEAR(path->front().z(), 0.0, 0.21);
}

// A single wall (no horizontal extent) gave Recast a grid without cells and it wrote past it (a
// segfault, found rendering a vertical textured quad): refused by name instead.
TEST(NavMesh, ASceneWithoutHorizontalExtentIsRefused) {
  TriangleMesh wall;
  const auto id = wall.addObject({"wall", "", {200, 200, 200}, {}});
  wall.addBox({0, 0, 0}, {0, 5, 2.5}, id, {200, 200, 200});
  try {
    const NavMesh nav(wall, NavMeshParams{});
    FAIL() << "built a navmesh on a wall";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no horizontal extent"), std::string::npos) << e.what();
  }
}

TEST(NavMesh, UnreachableIsInfiniteAndRandomPointsAreNavigable) {
  TriangleMesh mesh = lCorridor();
  const auto island = mesh.addObject({"floor", "", {1, 2, 3}, {}});
  mesh.addBox({20, 20, -0.1}, {22, 22, 0}, island, {1, 2, 3});
  const NavMesh nav(mesh, NavMeshParams{});
  EXPECT_TRUE(std::isinf(nav.geodesicDistance({0.5, 0.5, 0}, {21, 21, 0})));
  std::mt19937 rng(1);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p = nav.randomPoint(rng);
    EXPECT_TRUE(nav.isNavigable(p)) << p.transpose();
  }
  EXPECT_FALSE(nav.isNavigable({5, 5, 0}));
}

TEST(NavMesh, ForwardIntoAWallSlidesAndCountsAsACollision) {
  TriangleMesh mesh;
  const auto floor = mesh.addObject({"floor", "", {150, 120, 90}, {}});
  const auto wall = mesh.addObject({"wall", "", {220, 220, 220}, {}});
  mesh.addBox({0, 0, -0.1}, {4, 4, 0}, floor, {150, 120, 90});
  mesh.addBox({2, 0, 0}, {2.1, 4, 2.5}, wall, {220, 220, 220});
  const NavMesh nav(mesh, NavMeshParams{});
  // Free move: no collision, full length.
  const MoveResult free = nav.tryStep({1.0, 1.0, 0}, {1.25, 1.0, 0});
  EXPECT_FALSE(free.collided);
  EXPECT_NEAR(free.position.x(), 1.25, 0.02);
  // Diagonal into the wall (x = 2 minus radius): slides along it in y.
  const Eigen::Vector3d from(1.8, 1.0, 0);
  const Eigen::Vector3d to = from + 0.25 * Eigen::Vector3d(std::cos(0.5), std::sin(0.5), 0);
  const MoveResult slide = nav.tryStep(from, to, true);
  EXPECT_TRUE(slide.collided);
  EXPECT_LT(slide.position.x(), 1.91);
  EXPECT_GT(slide.position.y(), from.y() + 0.05) << "slid along the wall";
  // Without sliding the agent stops at the contact point on the straight line.
  const MoveResult stop = nav.tryStep(from, to, false);
  EXPECT_TRUE(stop.collided);
  EXPECT_LT(stop.position.x(), 1.91);
  const Eigen::Vector2d dir = (to - from).head<2>().normalized();
  const Eigen::Vector2d moved = (stop.position - from).head<2>();
  EXPECT_NEAR(moved.normalized().dot(dir), 1.0, 1e-3) << "no sideways slide";
  EXPECT_LT(moved.norm(), 0.2);
}

TEST(NavMesh, GeneratedApartmentsAreConnected) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    ApartmentParams params;
    params.seed = seed;
    const Apartment apt = generateApartment(params);
    const NavMesh nav(toMesh(apt.scene), NavMeshParams{});
    // Every room's free floor reaches the hallway.
    const Room& hallway = apt.rooms.back();
    ASSERT_EQ(hallway.name, "hallway");
    const auto h = nav.snap({hallway.area.center().x(), hallway.area.center().y(), 0.0}, 1.0);
    ASSERT_TRUE(h.has_value());
    for (const Room& room : apt.rooms) {
      const Eigen::Vector3d door(room.doors.front().x(), room.doors.front().y(), 0.0);
      const auto d = nav.snap(door, 0.5);
      ASSERT_TRUE(d.has_value()) << room.name << " seed " << seed;
      EXPECT_TRUE(std::isfinite(nav.geodesicDistance(*d, *h))) << room.name << " seed " << seed;
    }
  }
}

TEST(NavMeshParams, RejectsBadValuesByName) {
  NavMeshParams p;
  p.agent_radius = 0;
  try {
    p.validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("navmesh.agent_radius"), std::string::npos);
  }
}

}  // namespace
}  // namespace aonav::sim
