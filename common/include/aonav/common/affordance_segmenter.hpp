// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <string>

#include "aonav/common/expected.hpp"
#include "aonav/common/image.hpp"
#include "aonav/common/observation.hpp"

namespace aonav {

/// A ground mask: 255 where the pixel shows ground the robot can stand on, 0 elsewhere.
using GroundMask = Image<std::uint8_t>;

/// Segments the visible ground of one view ("affordances", AO-Planner §3.1). A seam: geometry
/// from depth (perception), the simulator's semantic labels (ground truth), or an external
/// segmentation service (llm). Implementations are const and thread-safe.
class AffordanceSegmenter {
 public:
  virtual ~AffordanceSegmenter() = default;
  /// The mask for `view` seen by an agent at `agent` (its foot point is the floor height), or an
  /// Error (service down, view without depth...).
  virtual Expected<GroundMask> segment(const ObservationView& view, const AgentPose& agent) const = 0;
  /// "geometric", "semantic_ground_truth", "http:<url>".
  virtual std::string name() const = 0;
};

}  // namespace aonav
