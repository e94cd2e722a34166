// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/common/observation.hpp"

namespace aonav::perception {

/// A numbered marker on a view (AO-Planner §3.2).
struct Marker {
  int id = 0;                      ///< 0 is the robot's foot point (not drawn), 1..n the grid
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< (u, v)
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();    ///< the ground point it marks (W)
};

struct MarkerGridParams {
  int spacing_at_512 = 50;  ///< grid step on a 512-pixel image, scaled with the width; in [4, 256]
  int count = 9;            ///< rows v = H-1-s*i and columns u = s*j for i, j in 1..count; in [1, 64]
  int max_markers = 40;     ///< more means the view faces a wall: skipped (AO-Planner); in [1, 1000]
  /// @throws InvalidArgument naming the bad field ("markers.<field>").
  void validate() const;
};

/// The markers of one view.
struct ViewMarkers {
  ViewDirection view = ViewDirection::kFront;
  std::vector<Marker> markers;  ///< markers[0] is the foot point; ids are indices
  bool skipped = false;         ///< too many or no grid markers: the view is not sent to the model
  std::string skip_reason;
  const Marker* find(int id) const;
};

/// Samples AO-Planner's marker grid where the mask is set; each marker's ground point comes from
/// its depth. Marker 0 is the agent's foot point at the bottom centre of the image.
ViewMarkers sampleMarkers(const ObservationView& view, const GroundMask& mask, const AgentPose& agent,
                          const MarkerGridParams& params = {});

}  // namespace aonav::perception
