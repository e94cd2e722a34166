// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <random>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"
#include "aonav/sim/nav_mesh.hpp"
#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "support/shared_data.hpp"

namespace aonav::sim {
namespace {

TEST(MeshCollisionOracle, AgreesWithAnalyticCylinderBoxGeometry) {
  const BoxScene boxes = generateDemoRoom({});
  const MeshCollisionOracle oracle(toMesh(boxes));
  const OracleRobot robot;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> x(0.2, 6.8), y(0.2, 4.8), angle(-kPi, kPi), len(0.0, 2.0);
  int hits = 0, checked = 0;
  for (int i = 0; i < 800; ++i) {
    const Eigen::Vector3d a(x(rng), y(rng), 0.0);
    const double th = angle(rng);
    const Eigen::Vector3d b = a + len(rng) * Eigen::Vector3d(std::cos(th), std::sin(th), 0);
    // Analytic truth with a margin band so that GJK tolerance cannot flip the answer.
    double clearance = 1e9;
    for (const SceneBox& s : boxes.boxes()) {
      if (s.label == "floor") continue;
      if (s.box.max().z() < robot.bottom || s.box.min().z() > robot.top) continue;
      clearance = std::min(clearance, segmentRectangleDistance(a.head<2>(), b.head<2>(),
                                                               s.box.min().head<2>(),
                                                               s.box.max().head<2>()) -
                                          robot.radius);
    }
    if (std::fabs(clearance) < 1e-4) continue;
    ++checked;
    const bool truth = clearance < 0;
    hits += truth;
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), truth) << a.transpose() << " -> " << b.transpose();
    EXPECT_EQ(boxes.sweptCylinderCollides(a, b, robot.radius, robot.bottom, robot.top), truth);
  }
  EXPECT_GT(hits, 100);
  EXPECT_GT(checked - hits, 100);
}

TEST(MeshCollisionOracle, ObstaclesBelowTheClearanceDoNotCount) {
  TriangleMesh mesh;
  const auto rug = mesh.addObject({"rug", "", {1, 1, 1}, {}});
  mesh.addBox({-1, -1, 0}, {1, 1, 0.05}, rug, {1, 1, 1});
  const MeshCollisionOracle oracle(mesh);
  OracleRobot robot;
  EXPECT_FALSE(oracle.collidesAt({0, 0, 0}, robot));
  robot.bottom = 0.01;
  EXPECT_TRUE(oracle.collidesAt({0, 0, 0}, robot));
}

TEST(MeshLoader, LoadsTheRealHomeCollada) {
  AONAV_REQUIRE_SHARED_DATA(file, "omplapp/Home_env.dae");
  MeshLoadParams params;
  params.up = UpAxis::kZ;
  params.scale = 0.0254;  // SketchUp inches
  const TriangleMesh mesh = loadMesh(file, params);
  EXPECT_GT(mesh.triangles.size(), 600u);  // 696 triangles; its edge lines are dropped
  const Eigen::AlignedBox3d box = mesh.bounds();
  // OMPL's Home.cfg gives the volume in inches: about 18 x 18 x 3.6 m.
  EXPECT_NEAR(box.sizes().x(), (324.997 + 383.803) * 0.0254, 0.5);
  EXPECT_NEAR(box.sizes().z(), (142.33 + 0.197) * 0.0254, 0.3);
  // Walkable floor exists for the VLN-CE agent, and where it stands the mesh oracle sees no
  // collision for most sampled points (navmesh erosion and the oracle agree).
  const NavMesh nav(mesh, NavMeshParams{});
  EXPECT_GT(nav.polygonCount(), 10u);
  const MeshCollisionOracle oracle(mesh);
  std::mt19937 rng(3);
  int free = 0;
  for (int i = 0; i < 100; ++i) free += !oracle.collidesAt(nav.randomPoint(rng), OracleRobot{});
  EXPECT_GE(free, 90);
}

TEST(MeshLoader, MissingOrBadFilesAreNamedErrors) {
  EXPECT_THROW(loadMesh("/nonexistent/scene.glb", {}), InvalidArgument);
  MeshLoadParams bad;
  bad.scale = 0;
  EXPECT_THROW(bad.validate(), InvalidArgument);
  EXPECT_THROW(parseUpAxis("x"), InvalidArgument);
}

}  // namespace
}  // namespace aonav::sim
