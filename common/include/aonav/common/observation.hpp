// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "aonav/common/action.hpp"
#include "aonav/common/camera_model.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/image.hpp"

namespace aonav {

/// One camera of an observation.
struct ObservationView {
  ViewDirection direction = ViewDirection::kFront;
  RgbImage rgb;                      ///< 8-bit RGB (may be empty)
  DepthImage depth;                  ///< planar z-depth (m); +inf or 0 where nothing was measured
  Image<std::uint16_t> semantic;     ///< optional object ids (0 = none); empty when unavailable
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  ///< camera pose, OpenCV axes
};

/// What the agent perceives at one step: the four views (front, left, back, right) and its pose.
struct Observation {
  std::vector<ObservationView> views;
  /// Depth views for the map alone, never shown to the proposer or the PathAgent: in the simulator
  /// the floor cameras (sim.floor_cameras), four views tilted toward the floor the level views
  /// cannot see (their blind region). Empty when the environment has none.
  std::vector<ObservationView> map_views;
  AgentPose agent;
  int step = 0;  ///< low-level actions taken so far in the episode
};

}  // namespace aonav
