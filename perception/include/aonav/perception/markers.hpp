// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/common/markers.hpp"
#include "aonav/common/observation.hpp"

namespace aonav::perception {

struct MarkerGridParams {
  int spacing_at_512 = 50;  ///< grid step on a 512-pixel image, scaled with the width; in [4, 256]
  int count = 9;            ///< rows v = H-1-s*i and columns u = s*j for i, j in 1..count; in [1, 64]
  int max_markers = 40;     ///< more means the view faces a wall: skipped (AO-Planner); in [1, 1000]
  /// @throws InvalidArgument naming the bad field ("markers.<field>").
  void validate() const;
};

/// Samples AO-Planner's marker grid where the mask is set; each marker's ground point comes from
/// its depth. Marker 0 is the agent's foot point at the bottom centre of the image.
ViewMarkers sampleMarkers(const ObservationView& view, const GroundMask& mask, const AgentPose& agent,
                          const MarkerGridParams& params = {});

}  // namespace aonav::perception
