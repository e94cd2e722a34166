// SPDX-License-Identifier: Apache-2.0
// Depth views of a box scene for the map tests, and the world points they see, as a caller hands
// them to OctoMap.
#pragma once

#include <vector>

#include <octomap/Pointcloud.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/depth_returns.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/sim/box_scene.hpp"

namespace aonav::testing {

/// The four views (front, left, back, right; size x size px, 90 deg) of a camera 1.25 m above
/// `agent`, rendered from `scene`.
inline std::vector<perception::DepthView> renderFourViews(const sim::BoxScene& scene, const AgentPose& agent,
                                                          int size) {
  std::vector<perception::DepthView> views;
  const CameraModel camera(CameraIntrinsics::fromHfov(size, size, kPi / 2));
  for (ViewDirection v : kAllViews) {
    perception::DepthView view;
    view.camera = camera;
    view.X_WC = cameraPoseForView(agent, 1.25, v);
    view.depth = scene.renderDepth(camera, view.X_WC);
    views.push_back(view);
  }
  return views;
}

/// The world points of the views' finite positive returns: the points OccupancyMapBuilder derives.
inline octomap::Pointcloud cloudOf(const std::vector<perception::DepthView>& views) {
  octomap::Pointcloud cloud;
  for (const perception::DepthView& view : views) {
    forEachReturnPoint(view.depth, view.camera, view.X_WC, [&](const Eigen::Vector3d& p) {
      cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    });
  }
  return cloud;
}

}  // namespace aonav::testing
