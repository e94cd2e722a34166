// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "aonav/planning/path_validator.hpp"
#include "sweep_piece.hpp"
#include "voxel_states.hpp"

namespace aonav::planning::internal {

// The unknown-space policy of one set of parameters (ValidatorParams::unknown, the viewpoint's blind
// region, BlindScope): which unobserved voxel it forbids, and whether a piece of a sweep enters one.
class UnknownSpacePolicy {
 public:
  // Reads unobserved voxels from `states` (of `map`); one instance per check, not thread-safe.
  UnknownSpacePolicy(const octomap::OcTree& map, const VoxelStates& states, const ValidatorParams& params);

  // True when some part of the voxel with centre c lies outside every view's frustum.
  // above_only: only the part above the cameras counts (the level views' upper frustum edges).
  bool voxelIsBlind(const Eigen::Vector3d& c, bool above_only = false) const;

  // An unobserved voxel with centre c that the policy forbids.
  bool forbidsUnknown(const Eigen::Vector3d& c) const {
    switch (params_.unknown) {
      case UnknownSpace::kFree: return false;
      case UnknownSpace::kOccupied: return true;
      case UnknownSpace::kBlindRegion:
        // Planning (kOwnColumn): below the cameras only the robot's own column; above them the
        // region as judged (see BlindScope).
        if (params_.blind_scope == BlindScope::kOwnColumn && !inOwnColumn(c)) return !voxelIsBlind(c, true);
        return !voxelIsBlind(c);
    }
    return true;
  }

  // True when a voxel the piece's volume overlaps is unobserved and the policy forbids it.
  bool pieceEntersForbidden(const SweepPiece& piece) const;

 private:
  // The voxel keys of one query and the sweep they must touch.
  struct UnknownQuery {
    Eigen::Vector2d a;
    Eigen::Vector2d b;
    double radius;
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
  };

  bool inOwnColumn(const Eigen::Vector3d& c) const;
  bool partEntersForbidden(const SweepPiece& part) const;
  bool rectTouchesSweep(const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi, const UnknownQuery& q) const;
  bool unknownCubeForbidden(const UnknownQuery& q, const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi) const;
  bool walkReaches(const UnknownQuery& q, unsigned kx, unsigned ky, unsigned missing_depth) const;

  const octomap::OcTree& map_;
  const ValidatorParams& params_;
  double res_;
  mutable VoxelBox voxels_;
  double tan_half_vfov_ = 1.0;
  std::optional<double> below_cone_;  // tan of the steepest depression any camera sees (+inf: 90 deg)
  std::optional<Eigen::Vector3d> camera_;
  std::optional<double> cos_yaw_;
  std::optional<double> sin_yaw_;
};

}  // namespace aonav::planning::internal
