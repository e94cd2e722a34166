// SPDX-License-Identifier: Apache-2.0
#include "demo_scene.hpp"

namespace aonav::apps {

DemoScenario makeDemoScenario(unsigned seed) {
  DemoScenario s;
  sim::DemoRoomParams room;
  room.seed = seed;
  s.scene = sim::generateDemoRoom(room);
  // The table is the first box labelled "table" (its top).
  Eigen::AlignedBox3d table;
  for (const auto& b : s.scene.boxes()) {
    if (b.label == "table") {
      table = b.box;
      break;
    }
  }
  const Eigen::Vector3d c = table.center();
  s.agent.p_WB = Eigen::Vector3d(c.x() - 1.9, c.y() - 0.2, 0.0);
  s.agent.yaw = 0.0;  // facing the table
  // Like a model chaining markers: straight over the table's near half, then on past its far
  // corner to floor the views see (the floor behind the table is hidden from here, and the
  // fail-closed policy would refuse it).
  s.proposed = {s.agent.p_WB, Eigen::Vector3d(c.x() - 0.2, c.y() + 0.1, 0.0),
                Eigen::Vector3d(c.x() + 0.6, c.y() + 1.15, 0.0)};
  return s;
}

std::vector<perception::DepthView> renderDemoViews(const DemoScenario& scenario, int size) {
  std::vector<perception::DepthView> views;
  const CameraModel camera(CameraIntrinsics::fromHfov(size, size, kPi / 2));
  for (ViewDirection v : kAllViews) {
    perception::DepthView view;
    view.camera = camera;
    view.X_WC = cameraPoseForView(scenario.agent, scenario.camera_height, v);
    view.depth = scenario.scene.renderDepth(camera, view.X_WC);
    views.push_back(std::move(view));
  }
  return views;
}

}  // namespace aonav::apps
