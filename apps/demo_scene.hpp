// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <vector>

#include "aonav/perception/depth_view.hpp"
#include "aonav/sim/box_scene.hpp"

namespace aonav::apps {

/// The built-in scenario of `aonav demo` and `aonav bench`: a generated furnished room, the agent
/// standing on one side of the table, and an LLM-like proposed path that cuts through it.
struct DemoScenario {
  sim::BoxScene scene;
  AgentPose agent;
  /// Where the robot looked from before it stood at `agent` (1.6 to 2.4 m away, clear of every
  /// box): its cameras cannot see the floor within about 1.25 m of their own foot point, so the
  /// floor around `agent` is observed only from there.
  AgentPose approach;
  double camera_height = 1.25;
  Path3 proposed;  ///< foot points: start, a marker past the table's corner, the goal
};

DemoScenario makeDemoScenario(unsigned seed);

/// The four views (front, left, back, right) at `size`² pixels, HFOV 90°, from `pose` (default
/// the agent's).
std::vector<perception::DepthView> renderDemoViews(const DemoScenario& scenario, int size);
std::vector<perception::DepthView> renderDemoViews(const DemoScenario& scenario, const AgentPose& pose, int size);

}  // namespace aonav::apps
