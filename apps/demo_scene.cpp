// SPDX-License-Identifier: Apache-2.0
#include "demo_scene.hpp"

#include <cmath>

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
  // The approach: the first place on rings 1.6 to 2.4 m around the agent, from behind it round to
  // either side, whose 0.3 m surroundings touch no box between 5 cm and 2 m (walls and furniture).
  s.approach = s.agent;
  bool found = false;
  for (double radius = 1.6; radius <= 2.4 + 1e-9 && !found; radius += 0.4) {
    for (int k = 0; k <= 12 && !found; ++k) {
      const double turn = (k % 2 == 0 ? 1.0 : -1.0) * ((k + 1) / 2) * kPi / 12.0;
      const double heading = s.agent.yaw + kPi + turn;
      const Eigen::Vector3d p = s.agent.p_WB + radius * Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);
      bool clear = true;
      for (const auto& b : s.scene.boxes()) {
        if (b.box.max().z() < 0.05 || b.box.min().z() > 2.0) continue;
        const Eigen::Vector2d lo = b.box.min().head<2>().array() - 0.3;
        const Eigen::Vector2d hi = b.box.max().head<2>().array() + 0.3;
        if ((p.head<2>().array() >= lo.array()).all() && (p.head<2>().array() <= hi.array()).all()) clear = false;
      }
      if (clear) {
        s.approach = {p, heading - kPi};  // facing the agent's place
        found = true;
      }
    }
  }
  return s;
}

std::vector<perception::DepthView> renderDemoViews(const DemoScenario& scenario, int size) {
  return renderDemoViews(scenario, scenario.agent, size);
}

std::vector<perception::DepthView> renderDemoViews(const DemoScenario& scenario, const AgentPose& pose, int size) {
  std::vector<perception::DepthView> views;
  const CameraModel camera(CameraIntrinsics::fromHfov(size, size, kPi / 2));
  for (ViewDirection v : kAllViews) {
    perception::DepthView view;
    view.camera = camera;
    view.X_WC = cameraPoseForView(pose, scenario.camera_height, v);
    view.depth = scenario.scene.renderDepth(camera, view.X_WC);
    views.push_back(std::move(view));
  }
  return views;
}

}  // namespace aonav::apps
