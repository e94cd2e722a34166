// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/camera_model.hpp"

namespace aonav {

/// A numbered marker on a view (AO-Planner §3.2).
struct Marker {
  int id = 0;                      ///< 0 is the robot's foot point (not drawn), 1..n the grid
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< (u, v)
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();    ///< the ground point it marks (W)
};

/// The markers of one view.
struct ViewMarkers {
  ViewDirection view = ViewDirection::kFront;
  std::vector<Marker> markers;  ///< markers[0] is the foot point; ids are indices
  bool skipped = false;         ///< too many or no grid markers: the view is not sent to the model
  std::string skip_reason;
  const Marker* find(int id) const;
};

}  // namespace aonav
