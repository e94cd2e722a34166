// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <set>
#include <string>

#include "aonav/common/affordance_segmenter.hpp"

namespace aonav::perception {

struct GeometricGroundParams {
  double height_tolerance = 0.06;  ///< ground lies within this of the fitted floor plane (m), in (0, 1]
  double floor_search = 0.15;      ///< plane fit uses points within this of the foot height (m), in (0, 1]
  double max_slope_deg = 15.0;     ///< steeper surfaces are not ground (deg), in (0, 60]
  double max_range = 10.0;         ///< farther pixels are not ground (m), > 0
  int normal_step_px = 2;          ///< pixel offset of the finite-difference normals, in [1, 16]
  /// Error model (off by default): with this probability per view, horizontal surfaces up to 1.2 m
  /// above the floor (table tops, beds) are also marked ground, as open-set detectors do
  /// (AO-Planner's "tables taken as ground" failures). In [0, 1].
  double raised_surface_rate = 0.0;
  unsigned seed = 1;               ///< seeds the error model (with the view's pose)
  /// @throws InvalidArgument naming the bad field ("affordance.<field>").
  void validate() const;
};

/// The geometric default: a pixel is ground when its 3D point lies on the floor the robot stands
/// on — within height_tolerance of a plane fitted (PCL RANSAC, normal within 10 deg of z) to the
/// points near the foot height — and its surface normal points up. Table tops, beds and sofas are
/// therefore never ground, unlike the open-set detector AO-Planner uses.
class GeometricGroundSegmenter final : public AffordanceSegmenter {
 public:
  explicit GeometricGroundSegmenter(const GeometricGroundParams& params = {});
  Expected<GroundMask> segment(const ObservationView& view, const AgentPose& agent) const override;
  std::string name() const override { return "geometric"; }

 private:
  GeometricGroundParams params_;
};

/// Ground truth from the simulator: pixels whose semantic id is one of the scene's floor objects.
class SemanticGroundSegmenter final : public AffordanceSegmenter {
 public:
  explicit SemanticGroundSegmenter(std::set<std::uint16_t> floor_ids);
  Expected<GroundMask> segment(const ObservationView& view, const AgentPose& agent) const override;
  std::string name() const override { return "semantic_ground_truth"; }

 private:
  std::set<std::uint16_t> floor_ids_;
};

}  // namespace aonav::perception
