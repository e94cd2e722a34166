// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/embree_renderer.hpp"

#include <array>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "support/textured_scenes.hpp"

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

// ---- Textures. The quad of tests/support/textured_scenes.hpp (2 x 2 m, facing +z in its file, y up)
// is at W y = 0 facing -y; a 64 x 64 camera with a 90 degree field of view 2 m in front of it sees it
// over the central 32 x 32 pixels, upright: the image's top-left quadrant centred near pixel (24, 24).

const CameraShot& quadShot() {
  static const CameraShot shot = [] {
    CameraShot s;
    s.camera = CameraModel(CameraIntrinsics::fromHfov(64, 64, kPi / 2));
    s.X_WC = levelCameraPose({0, -2, 0}, kPi / 2);
    return s;
  }();
  return shot;
}

// Pixels at the centres of the quad's quadrants, in kQuadrantRgb order.
constexpr int kQuadrantPixel[4][2] = {{24, 24}, {40, 24}, {24, 40}, {40, 40}};

MeshLoadParams yUpCollecting(std::vector<std::string>& warnings) {
  MeshLoadParams params;
  params.up = UpAxis::kY;
  params.warn = [&warnings](const std::string& w) { warnings.push_back(w); };
  return params;
}

void expectQuadrants(const RenderedView& view, const std::array<double, 3>& factor, int tolerance) {
  for (int q = 0; q < 4; ++q) {
    const int u = kQuadrantPixel[q][0], v = kQuadrantPixel[q][1];
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(view.rgb.at(u, v, c), testing::kQuadrantRgb[q][c] * factor[c], tolerance)
          << "quadrant " << q << " channel " << c;
    }
    EXPECT_NEAR(view.depth.at(u, v), 2.0f, 1e-4f);
  }
  EXPECT_TRUE(std::isinf(view.depth.at(2, 2)));  // beside the quad: nothing
}

TEST(EmbreeRendererTextures, AGlbQuadShowsItsImageTimesTheBaseColourFactorUnlit) {
  const std::array<double, 3> factor{1, 0.5, 0.25};
  std::vector<std::string> warnings;
  const TriangleMesh mesh = loadMeshFromMemory(
      testing::texturedQuadGlb(testing::encodeImage(testing::quadrantImage()), factor), ".glb", "quad.glb",
      yUpCollecting(warnings));
  const RenderedView view = EmbreeRenderer(mesh).render(quadShot());
  expectQuadrants(view, factor, 0);
  EXPECT_TRUE(warnings.empty());
  EXPECT_NE(view.semantic.at(32, 32), 0);
}

TEST(EmbreeRendererTextures, AnObjMtlPngQuadShowsItsImage) {
  const auto dir = std::filesystem::temp_directory_path() / "aonav_render_obj";
  std::filesystem::remove_all(dir);
  const std::string obj = testing::writeTexturedQuadObj(dir, testing::encodeImage(testing::quadrantImage()));
  std::vector<std::string> warnings;
  const RenderedView view = EmbreeRenderer(loadMesh(obj, yUpCollecting(warnings))).render(quadShot());
  expectQuadrants(view, {1, 1, 1}, 0);
  EXPECT_TRUE(warnings.empty());
}

TEST(EmbreeRendererTextures, AMissingTextureRendersTheMaterialColourWithAWarning) {
  const auto dir = std::filesystem::temp_directory_path() / "aonav_render_missing";
  std::filesystem::remove_all(dir);
  const std::string obj = testing::writeTexturedQuadObj(dir, "", "gone.png", {0.2, 0.4, 0.6});
  std::vector<std::string> warnings;
  const RenderedView view = EmbreeRenderer(loadMesh(obj, yUpCollecting(warnings))).render(quadShot());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("gone.png"), std::string::npos) << warnings[0];
  // Kd 0.2 0.4 0.6 is (51, 102, 153); the centre ray meets the quad head on (headlight factor 1).
  EXPECT_NEAR(view.rgb.at(32, 32, 0), 51, 1);
  EXPECT_NEAR(view.rgb.at(32, 32, 1), 102, 1);
  EXPECT_NEAR(view.rgb.at(32, 32, 2), 153, 1);
}

// The two halves share the vertices of their middle edge by position, not by colour: each half keeps
// its own colour up to the seam.
TEST(EmbreeRendererTextures, AVertexColouredPlyShowsItsColoursUnderTheHeadlight) {
  const std::array<int, 3> left{230, 120, 10}, right{20, 90, 250};
  MeshLoadParams params;
  params.up = UpAxis::kY;
  const TriangleMesh mesh = loadMeshFromMemory(testing::twoColourPly(left, right), ".ply", "halves.ply", params);
  const CameraShot& shot = quadShot();
  const RenderedView view = EmbreeRenderer(mesh).render(shot);
  for (const auto& [u, colour] : {std::pair<int, std::array<int, 3>>{24, left}, {40, right}}) {
    for (int v : {20, 32, 44}) {
      // The headlight, by its definition: 0.35 + 0.65 cos of the angle between the ray and the normal (-y).
      const Eigen::Vector3d ray = shot.X_WC.linear() * shot.camera.unproject(u, v, 1.0);
      const double light = 0.35 + 0.65 * std::fabs(ray.y()) / ray.norm();
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(view.rgb.at(u, v, c), colour[c] * light, 1.0) << "pixel " << u << "," << v << " channel " << c;
      }
    }
  }
}

TEST(EmbreeRendererTextures, SamplingIsBilinearBetweenTexelCentresAndRepeats) {
  Texture t;
  t.width = 2;
  t.height = 2;
  t.rgb = {0, 0, 0, 100, 0, 0,      // top row: (0, 0) black, (1, 0) red 100
           0, 200, 0, 100, 200, 40};  // bottom row
  auto expectSample = [&t](float u, float v, const Eigen::Vector3f& expected) {
    const Eigen::Vector3f got = t.sample(u, v);
    EXPECT_TRUE(got.isApprox(expected, 1e-5f) || (got - expected).norm() < 1e-4f)
        << "(" << u << ", " << v << "): " << got.transpose() << " expected " << expected.transpose();
  };
  expectSample(0.25f, 0.25f, {0, 0, 0});        // the centre of texel (0, 0)
  expectSample(0.75f, 0.75f, {100, 200, 40});   // of texel (1, 1)
  expectSample(0.5f, 0.25f, {50, 0, 0});        // halfway between (0, 0) and (1, 0)
  expectSample(0.5f, 0.5f, {50, 100, 10});      // the mean of all four
  expectSample(0.0f, 0.25f, {50, 0, 0});        // the left edge: halfway between texel 1 (wrapped) and 0
  expectSample(1.25f, 0.25f, {0, 0, 0});        // repeats beyond 1
  expectSample(-0.75f, 0.25f, {0, 0, 0});       // and below 0
  expectSample(0.25f, -0.25f, {0, 200, 0});     // v = -0.25 is v = 0.75: texel (0, 1)
  expectSample(0.375f, 0.25f, {25, 0, 0});      // a quarter of the way from texel 0 to texel 1
  expectSample(std::nanf(""), 0.25f, t.sample(0.0f, 0.25f));  // not finite: read as 0
  expectSample(1e30f, 0.25f, t.sample(0.0f, 0.25f));
}

TEST(EmbreeRendererTextures, AppendKeepsTexturesOnTheirTriangles) {
  std::vector<std::string> warnings;
  const TriangleMesh quad = loadMeshFromMemory(
      testing::texturedQuadGlb(testing::encodeImage(testing::quadrantImage())), ".glb", "quad.glb",
      yUpCollecting(warnings));
  TriangleMesh scene;
  const auto id = scene.addObject({"wall", "", {255, 0, 0}, {}});
  scene.addBox({-5, 3, -5}, {5, 4, 5}, id, {255, 0, 0});  // a wall behind the quad
  scene.append(quad);
  scene.append(quad);  // a second copy shares the first one's texture
  ASSERT_NO_THROW(scene.validate("appended"));
  EXPECT_EQ(scene.materials.size(), 2u);
  EXPECT_EQ(scene.textureBytes(), 3u * 64 * 64);
  EXPECT_EQ(scene.uvs.size(), scene.vertices.size());
  EXPECT_EQ(scene.triangle_material.size(), scene.triangles.size());
  const RenderedView view = EmbreeRenderer(scene).render(quadShot());
  for (int q = 0; q < 4; ++q) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(view.rgb.at(kQuadrantPixel[q][0], kQuadrantPixel[q][1], c), testing::kQuadrantRgb[q][c]);
    }
  }
  EXPECT_GT(view.rgb.at(2, 2, 0), 150);  // the untextured wall around it keeps its colour
  EXPECT_EQ(view.rgb.at(2, 2, 1), 0);
}

}  // namespace
}  // namespace aonav::sim
