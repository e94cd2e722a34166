// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>

#include "aonav/executive/proposal_step.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::evaluation {

/// The oracle arm's validator (SafetyMode::kOracle, simulator only): the scene mesh's exact judge,
/// the same one ground truth uses (sim::MeshCollisionOracle, evaluation::trulyUnsafe), behind the
/// PathValidator seam, so that the proposal step, the OMPL repairer and the execution guard run
/// unchanged on it. The bare robot (evaluation::groundTruthRobot) grown by robot.padding (0 when
/// judging; the repairer's detour clearance when it plans) standing on the mesh
/// floor within floor_band; a segment is kCollision where the body touches the mesh and
/// kUnsupported where the footprint's centre comes within a radius of a floor gap (the judge's
/// support rule). Nothing is unknown to it, so the unknown-space policy, the viewpoint and
/// max_floor_deviation play no part: free means truly free. It is the upper bound of what any
/// safety layer could offer the PathAgent, never a result of the safety layer.
///
/// first_hit and freeFraction are located by bisection to first_hit_tolerance. Thread-safe.
class MeshPathValidator final : public planning::PathValidator {
 public:
  /// Shares `scene` (its oracle). @throws InvalidArgument for a null scene or bad params.
  MeshPathValidator(std::shared_ptr<const sim::Scene> scene, const planning::ValidatorParams& params);

  planning::PathVerdict validate(const Path3& path) const override;
  planning::SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  bool isPointFree(const Eigen::Vector3d& p) const override;
  /// The mesh floor's height under p within floor_band (nullopt where there is none).
  std::optional<double> floorHeight(const Eigen::Vector3d& p) const override;
  const planning::ValidatorParams& params() const override { return params_; }
  std::unique_ptr<planning::PathValidator> withParams(const planning::ValidatorParams& params) const override;

 private:
  bool collides(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  bool unsupported(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  /// Largest t in [0, 1] with a -> a + t (b - a) free of `blocked` (bisection), given a -> b is not.
  template <typename Blocked>
  double lastFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Blocked&& blocked) const;

  std::shared_ptr<const sim::Scene> scene_;
  planning::ValidatorParams params_;
};

/// The oracle arm's ValidatorFactory: a MeshPathValidator of `scene` whatever the map.
executive::ValidatorFactory meshValidatorFactory(std::shared_ptr<const sim::Scene> scene);

}  // namespace aonav::evaluation
