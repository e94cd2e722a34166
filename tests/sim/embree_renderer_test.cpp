// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/embree_renderer.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/apartment_generator.hpp"

namespace aonav::sim {
namespace {

TEST(EmbreeRenderer, DepthMatchesAnalyticRayBoxDistances) {
  const BoxScene boxes = generateDemoRoom({});
  const TriangleMesh mesh = toMesh(boxes);
  const EmbreeRenderer renderer(mesh);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(0.5, 6.5), y(0.5, 4.5), yaw(-kPi, kPi);
  const CameraModel camera(CameraIntrinsics::fromHfov(64, 48, kPi / 2));
  int compared = 0;
  for (int i = 0; i < 10; ++i) {
    CameraShot shot;
    shot.camera = camera;
    shot.X_WC = levelCameraPose({x(rng), y(rng), 1.25}, yaw(rng));
    const RenderedView view = renderer.render(shot);
    const DepthImage analytic = boxes.renderDepth(camera, shot.X_WC);
    for (size_t p = 0; p < analytic.data.size(); ++p) {
      const float a = analytic.data[p];
      const float e = view.depth.data[p];
      ASSERT_EQ(std::isfinite(a), std::isfinite(e)) << "pixel " << p;
      if (!std::isfinite(a)) continue;
      // Pixels on an edge may see either face; compare the rest to 1 mm.
      if (std::fabs(a - e) > 1e-3f) {
        EXPECT_NEAR(a, e, 0.02 * a) << "pixel " << p % 64 << "," << p / 64;
        continue;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 25000);
}

TEST(EmbreeRenderer, SemanticIdsNameTheObjectHit) {
  const Apartment apt = generateApartment({});
  const TriangleMesh mesh = toMesh(apt.scene);
  const EmbreeRenderer renderer(mesh);
  // Straight down from 1 m above a room centre: the floor of that room.
  const Room& room = apt.rooms.front();
  const Eigen::Vector2d c = room.area.center();
  std::uint16_t id = 0;
  const double t = renderer.castRay({c.x(), c.y(), 1.0}, {0, 0, -1}, &id);
  ASSERT_TRUE(std::isfinite(t));
  const SceneObject* hit = mesh.object(id);
  ASSERT_NE(hit, nullptr);
  if (hit->category == "floor") {
    EXPECT_NEAR(t, 1.0, 1e-4);
    EXPECT_EQ(hit->room, room.name);
  } else {
    EXPECT_LT(t, 1.0) << "only furniture can be above the floor";
  }
  // Up: the ceiling.
  renderer.castRay({c.x(), c.y(), 1.0}, {0, 0, 1}, &id);
  ASSERT_NE(mesh.object(id), nullptr);
  EXPECT_EQ(mesh.object(id)->category, "ceiling");
}

TEST(EmbreeRenderer, RendersFourViewsWithColourAndMissesAsInfinity) {
  TriangleMesh mesh;
  const auto id = mesh.addObject({"wall", "", {255, 0, 0}, {}});
  mesh.addBox({2, -5, -5}, {3, 5, 5}, id, {255, 0, 0});
  const EmbreeRenderer renderer(mesh);
  std::vector<CameraShot> shots;
  for (ViewDirection v : kAllViews) {
    CameraShot s;
    s.camera = CameraModel(CameraIntrinsics::fromHfov(32, 32, kPi / 2));
    s.X_WC = cameraPoseForView(AgentPose{}, 0.0, v);
    shots.push_back(s);
  }
  const auto views = renderer.render(shots);
  ASSERT_EQ(views.size(), 4u);
  // Front sees the wall 2 m ahead everywhere (planar depth), with its colour and id.
  for (float d : views[0].depth.data) EXPECT_NEAR(d, 2.0f, 1e-4f);
  EXPECT_GT(views[0].rgb.at(16, 16, 0), 200);
  EXPECT_EQ(views[0].rgb.at(16, 16, 1), 0);
  EXPECT_EQ(views[0].semantic.at(16, 16), id);
  // Back sees nothing.
  for (float d : views[2].depth.data) EXPECT_TRUE(std::isinf(d));
  EXPECT_EQ(views[2].semantic.at(3, 3), 0);
}

TEST(EmbreeRenderer, RejectsAnInconsistentMesh) {
  TriangleMesh mesh;
  mesh.addBox({0, 0, 0}, {1, 1, 1}, 0, {1, 2, 3});
  mesh.triangles.push_back({0, 1, 99});
  mesh.triangle_object.push_back(0);
  EXPECT_THROW(EmbreeRenderer{mesh}, InvalidArgument);
}

}  // namespace
}  // namespace aonav::sim
