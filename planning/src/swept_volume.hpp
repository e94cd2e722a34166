// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "aonav/common/depth_proof.hpp"
#include "aonav/common/subvoxel_evidence.hpp"
#include "aonav/planning/path_validator.hpp"
#include "fcl_octree.hpp"
#include "floor_height.hpp"
#include "sweep_piece.hpp"
#include "unknown_space.hpp"
#include "voxel_states.hpp"

namespace aonav::planning::internal {

// The volume the robot sweeps along a straight segment, standing on the observed floor, against the
// octree: occupied voxels (FCL, then the sub-voxel evidence) and the unobserved space the policy
// forbids; with the depth proof, the sub-cells of occupied voxels the views saw through are free. `states` marks the voxels of the leaves FCL reads as occupied (the only ones it reports a
// contact with). One instance per check, not thread-safe.
class SweptVolume {
 public:
  SweptVolume(const octomap::OcTree& map, const VoxelStates& states, const fcl::OcTreed& fcl_tree,
              std::atomic<size_t>& calls, const ValidatorParams& params, const SubVoxelEvidence* evidence,
              const DepthProof* proof, const UnknownSpacePolicy& unknown, const FloorHeight& floor)
      : map_(map), fcl_tree_(fcl_tree), calls_(calls), params_(params), evidence_(evidence), proof_(proof), unknown_(unknown),
        floor_(floor), res_(map.getResolution()), voxels_(states) {}

  // True when the sweep a -> b touches an occupied voxel (*status kCollision) or, else, enters
  // unobserved space the policy forbids (*status kUnknown). status may be null.
  bool blocked(const Eigen::Vector3d& a, const Eigen::Vector3d& b, SegmentStatus* status) const;

  // Largest t such that the volume swept over a -> a + t (b - a) is not blocked.
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  std::vector<SweepPiece> pieces(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  bool pieceCollides(const SweepPiece& piece) const;
  bool pieceTouchesOccupiedVoxel(const SweepPiece& piece) const;
  static constexpr unsigned kNearStart = 1;  // the cylinder at the piece's start
  static constexpr unsigned kNearEnd = 2;    // the cylinder at its end
  static constexpr unsigned kNearBox = 4;    // the box between them
  unsigned occupiedVoxelNear(const SweepPiece& piece, double radius) const;
  bool pieceTouchesEvidence(const SweepPiece& piece) const;
  bool partTouchesEvidence(const SweepPiece& part) const;
  bool proofClears(const std::array<std::uint16_t, 3>& key, const SweepPiece& part, double radius) const;

  const octomap::OcTree& map_;
  const fcl::OcTreed& fcl_tree_;
  std::atomic<size_t>& calls_;
  const ValidatorParams& params_;
  const SubVoxelEvidence* evidence_;  // null: every occupied voxel counts whole
  const DepthProof* proof_;           // null: nothing inside an occupied voxel is proven free
  const UnknownSpacePolicy& unknown_;
  const FloorHeight& floor_;
  double res_;
  mutable VoxelBox voxels_;
};

}  // namespace aonav::planning::internal
