// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/ground_segmenters.hpp"

#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/markers.hpp"
#include "aonav/sim/environment.hpp"

namespace aonav::perception {
namespace {

std::set<std::uint16_t> idsOf(const sim::TriangleMesh& mesh, const std::string& category) {
  std::set<std::uint16_t> ids;
  for (size_t i = 0; i < mesh.objects.size(); ++i) {
    if (mesh.objects[i].category == category) ids.insert(static_cast<std::uint16_t>(i + 1));
  }
  return ids;
}

TEST(GeometricGroundSegmenter, MatchesTheFloorLabelsAndNeverMarksFurnitureTops) {
  const auto scene = sim::Scene::load("builtin:4");
  const SemanticGroundSegmenter truth(idsOf(scene->mesh(), "floor"));
  const GeometricGroundSegmenter geometric;
  std::set<std::uint16_t> tops;
  for (const char* c : {"table", "bed", "sofa", "counter", "cabinet", "desk"}) {
    for (auto id : idsOf(scene->mesh(), c)) tops.insert(id);
  }
  sim::SimParams params;
  params.view_size = 128;
  std::mt19937 rng(8);
  size_t intersection = 0, united = 0, furniture_pixels = 0;
  for (int i = 0; i < 6; ++i) {
    const AgentPose agent = scene->randomAgentPose(rng);
    const Observation obs = sim::renderObservation(*scene, agent, params);
    for (const ObservationView& view : obs.views) {
      const auto a = geometric.segment(view, agent);
      const auto b = truth.segment(view, agent);
      ASSERT_TRUE(a && b);
      for (size_t p = 0; p < a->data.size(); ++p) {
        const bool ga = a->data[p] != 0, gb = b->data[p] != 0;
        intersection += ga && gb;
        united += ga || gb;
        // A furniture pixel more than 10 cm up (a top, not the foot of a side) is never ground.
        if (ga && tops.count(view.semantic.data[p])) {
          const int u = static_cast<int>(p % static_cast<size_t>(view.depth.width));
          const int v = static_cast<int>(p / static_cast<size_t>(view.depth.width));
          const Eigen::Vector3d q = view.X_WC * CameraModel(view.intrinsics).unproject(u, v, view.depth.at(u, v));
          if (q.z() > 0.1) ++furniture_pixels;
        }
      }
    }
  }
  ASSERT_GT(united, 10000u);
  const double iou = static_cast<double>(intersection) / static_cast<double>(united);
  std::cout << "[ measured ] geometric ground IoU vs floor labels: " << iou << "\n";
  EXPECT_GT(iou, 0.9) << "IoU with the floor labels";
  EXPECT_EQ(furniture_pixels, 0u) << "furniture tops are not ground";
}

TEST(GeometricGroundSegmenter, TheErrorModelMarksTableTopsAsGroundRepeatably) {
  const auto scene = sim::Scene::load("builtin:4");
  std::set<std::uint16_t> tables = idsOf(scene->mesh(), "table");
  GeometricGroundParams noisy;
  noisy.raised_surface_rate = 1.0;
  const GeometricGroundSegmenter segmenter(noisy);
  sim::SimParams params;
  params.view_size = 128;
  // Look down at a table from beside it.
  const sim::SceneObject* table = scene->mesh().object(*tables.begin());
  ASSERT_NE(table, nullptr);
  AgentPose agent;
  const Eigen::Vector3d c = table->bounds.center();
  std::mt19937 rng(1);
  size_t table_ground = 0;
  for (int i = 0; i < 40 && table_ground == 0; ++i) {
    agent.p_WB = scene->randomNavigablePoint(rng);
    agent.yaw = std::atan2(c.y() - agent.p_WB.y(), c.x() - agent.p_WB.x());
    const Observation obs = sim::renderObservation(*scene, agent, params);
    const auto a = segmenter.segment(obs.views[0], agent);
    const auto b = segmenter.segment(obs.views[0], agent);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->data, b->data) << "same view, same draw";
    for (size_t p = 0; p < a->data.size(); ++p) {
      if (a->data[p] && tables.count(obs.views[0].semantic.data[p])) ++table_ground;
    }
  }
  EXPECT_GT(table_ground, 0u);
}

TEST(GeometricGroundSegmenter, AViewWithoutDepthIsAnError) {
  ObservationView view;
  view.intrinsics = CameraIntrinsics::fromHfov(8, 8, kPi / 2);
  const auto r = GeometricGroundSegmenter().segment(view, AgentPose{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_depth");
  GeometricGroundParams bad;
  bad.height_tolerance = 0;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

TEST(Markers, FollowAoPlannersGridAndLieOnTheFloor) {
  const auto scene = sim::Scene::load("builtin:4");
  sim::SimParams params;
  params.view_size = 512;
  std::mt19937 rng(2);
  const SemanticGroundSegmenter truth(idsOf(scene->mesh(), "floor"));
  int views_with_markers = 0;
  for (int i = 0; i < 4; ++i) {
    const AgentPose agent = scene->randomAgentPose(rng);
    const Observation obs = sim::renderObservation(*scene, agent, params);
    for (const ObservationView& view : obs.views) {
      const GroundMask mask = *truth.segment(view, agent);
      const ViewMarkers vm = sampleMarkers(view, mask, agent);
      ASSERT_GE(vm.markers.size(), 1u);
      EXPECT_TRUE(vm.markers[0].p_W.isApprox(agent.p_WB));
      for (size_t k = 1; k < vm.markers.size(); ++k) {
        const Marker& m = vm.markers[k];
        EXPECT_EQ(m.id, static_cast<int>(k));
        EXPECT_EQ(static_cast<int>(m.pixel.x()) % 50, 0);
        EXPECT_EQ((511 - static_cast<int>(m.pixel.y())) % 50, 0);
        EXPECT_NEAR(m.p_W.z(), 0.0, 0.01) << "a floor marker's 3D point is on the floor";
      }
      if (vm.markers.size() > 1 && !vm.skipped) ++views_with_markers;
    }
  }
  EXPECT_GT(views_with_markers, 4);
}

TEST(Markers, SkipViewsWithNoGroundOrTooManyMarkers) {
  ObservationView view;
  view.intrinsics = CameraIntrinsics::fromHfov(512, 512, kPi / 2);
  view.depth = DepthImage(512, 512, 1, 2.0f);
  view.X_WC = levelCameraPose({0, 0, 1.25}, 0.0);
  const ViewMarkers none = sampleMarkers(view, GroundMask(512, 512, 1, 0), AgentPose{});
  EXPECT_TRUE(none.skipped);
  const ViewMarkers all = sampleMarkers(view, GroundMask(512, 512, 1, 255), AgentPose{});
  EXPECT_EQ(all.markers.size(), 82u);  // 81 grid markers + the foot point
  EXPECT_TRUE(all.skipped);
  // At 256 px the grid scales to 25 px.
  ObservationView small = view;
  small.intrinsics = CameraIntrinsics::fromHfov(256, 256, kPi / 2);
  small.depth = DepthImage(256, 256, 1, 2.0f);
  GroundMask strip(256, 256, 1, 0);
  for (int u = 0; u < 256; ++u) strip.at(u, 230) = 255;
  const ViewMarkers row = sampleMarkers(small, strip, AgentPose{});
  ASSERT_EQ(row.markers.size(), 10u);  // v = 255 - 25 = 230, u = 25..225
  EXPECT_DOUBLE_EQ(row.markers[1].pixel.x(), 25.0);
  EXPECT_FALSE(row.skipped);
  EXPECT_THROW(sampleMarkers(small, GroundMask(10, 10, 1, 0), AgentPose{}), InvalidArgument);
}

TEST(Annotation, DrawsNumberedMarkersAndCandidatesButNotTheFootPoint) {
  RgbImage rgb(256, 256, 3, 100);
  ViewMarkers vm;
  vm.markers.push_back({0, {128, 255}, Eigen::Vector3d::Zero()});
  vm.markers.push_back({1, {50, 100}, Eigen::Vector3d::Zero()});
  const RgbImage drawn = drawMarkers(rgb, vm);
  int white = 0;
  for (int v = 93; v <= 107; ++v) {
    for (int u = 43; u <= 57; ++u) white += drawn.at(u, v, 0) == 255;
  }
  EXPECT_GT(white, 60) << "a white disc around marker 1";
  EXPECT_EQ(drawn.at(128, 250, 0), 100) << "the foot point is not drawn";
  const RgbImage paths = drawCandidates(rgb, {{3, {{10, 200}, {100, 100}}}});
  EXPECT_NE(paths.at(55, 150, 0), 100);
  const std::string png = encodePng(drawn);
  EXPECT_EQ(png.substr(1, 3), "PNG");
}

}  // namespace
}  // namespace aonav::perception
