// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <filesystem>
#include <fstream>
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

namespace aonav::sim {
namespace {

// A y-up PLY (as Habitat/MP3D scenes are) with vertex colours: a red 2 x 1 x 4 block whose
// height (file y) is 1 m.
std::string writeYUpPly() {
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_block.ply").string();
  std::ofstream out(file);
  out << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 12\n"
         "property list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 8; ++i) {
    out << (i & 1 ? 2 : 0) << " " << (i & 2 ? 1 : 0) << " " << (i & 4 ? 4 : 0) << " 255 0 0\n";
  }
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (const auto& f : faces) out << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
  return file;
}

TEST(MeshLoader, YUpFilesTurnIntoZUpWithVertexColoursAndScale) {
  const std::string file = writeYUpPly();
  MeshLoadParams params;
  params.up = UpAxis::kY;
  params.scale = 0.5;
  const TriangleMesh mesh = loadMesh(file, params);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  const Eigen::AlignedBox3d box = mesh.bounds();
  // File (x, y_up, z) -> W (x, -z, y), then scaled by 0.5.
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3d(0, -2, 0), 1e-6)) << box.min().transpose();
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3d(1, 0, 0.5), 1e-6)) << box.max().transpose();
  for (const auto& c : mesh.colors) EXPECT_EQ(c, (Rgb{255, 0, 0}));
  // Faces stay counter-clockwise from outside after the rotation: the top's normal points up.
  int up = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f n = (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    const Eigen::Vector3f centre = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3;
    if (centre.z() > 0.49f) up += n.z() > 0;
  }
  EXPECT_EQ(up, 2);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace aonav::sim

namespace aonav::sim {
namespace {

// Writing a mesh and loading it back keeps its geometry, its objects and what the oracle sees.
TEST(MeshWriter, RoundTripsGeometryObjectsAndCollisions) {
  TriangleMesh mesh;
  const auto floor = mesh.addObject({"floor", "", {90, 90, 90}, {}});
  const auto table = mesh.addObject({"table", "kitchen", {200, 40, 40}, {}});
  mesh.addBox({-2, -2, -0.1}, {2, 2, 0}, floor, {90, 90, 90});
  mesh.addBox({0.5, -0.3, 0.7}, {1.3, 0.3, 0.75}, table, {200, 40, 40});
  mesh.addBox({0.5, -0.3, 0}, {0.54, -0.26, 0.7}, table, {200, 40, 40});
  const MeshCollisionOracle before(mesh);
  for (const std::string ext : {".obj"}) {
    const std::string file = (std::filesystem::temp_directory_path() / ("aonav_written" + ext)).string();
    writeMesh(mesh, file);
    const TriangleMesh back = loadMesh(file, {});
    EXPECT_EQ(back.triangles.size(), mesh.triangles.size()) << ext;
    EXPECT_TRUE(back.bounds().min().isApprox(mesh.bounds().min(), 1e-5)) << ext;
    EXPECT_TRUE(back.bounds().max().isApprox(mesh.bounds().max(), 1e-5)) << ext;
    const MeshCollisionOracle after(back);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d a(u(rng), u(rng), 0), b(u(rng), u(rng), 0);
      ASSERT_EQ(after.sweepCollides(a, b, OracleRobot{}), before.sweepCollides(a, b, OracleRobot{})) << ext;
    }
    ASSERT_EQ(back.objects.size(), 2u);  // objects and their colours survive through the .mtl
    EXPECT_EQ(back.objects[1].category, "table");
    EXPECT_EQ(back.objects[1].rgb, (Rgb{200, 40, 40}));
  }
  EXPECT_THROW(writeMesh(mesh, "/tmp/aonav_written.ply"), InvalidArgument);
  EXPECT_THROW(writeMesh(mesh, "/nonexistent/dir/scene.obj"), InvalidArgument);
}

TEST(MeshWriter, SceneSourcesAreBuiltinApartmentsOrFiles) {
  const TriangleMesh a = loadSceneMesh("builtin:2", {});
  const TriangleMesh b = loadSceneMesh("builtin:2", {});
  EXPECT_GT(a.triangles.size(), 100u);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_THROW(loadSceneMesh("builtin:x", {}), InvalidArgument);
  EXPECT_THROW(loadSceneMesh("/nonexistent.obj", {}), InvalidArgument);
}

}  // namespace
}  // namespace aonav::sim
