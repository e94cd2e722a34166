// SPDX-License-Identifier: Apache-2.0
#include "unknown_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "aonav/common/geometry.hpp"

namespace aonav::planning::internal {

UnknownSpacePolicy::UnknownSpacePolicy(const octomap::OcTree& map, const VoxelStates& states,
                                       const ValidatorParams& params)
    : map_(map), params_(params), res_(map.getResolution()), voxels_(states) {
  tan_half_vfov_ = std::tan(params.camera_vfov_deg * kPi / 360.0);
  if (params.camera_steepest_deg) {
    below_cone_ = *params.camera_steepest_deg >= 90.0 ? std::numeric_limits<double>::infinity()
                                                      : std::tan(*params.camera_steepest_deg * kPi / 180.0);
  }
  if (params.unknown == UnknownSpace::kBlindRegion && params.viewpoint) {
    camera_ = params.viewpoint->foot + Eigen::Vector3d(0, 0, params.camera_height);
    if (params.viewpoint->yaw) {
      cos_yaw_ = std::cos(*params.viewpoint->yaw);
      sin_yaw_ = std::sin(*params.viewpoint->yaw);
    }
  }
}

// The part the views can see of a voxel on the frustum's edge is crossed by the edge rows' rays (a
// few mm apart within the region's reach of ~1.8 m at 256 px), which would have marked it. With
// floor cameras (below_cone_), below the cameras only the cone steeper than any camera sees is blind.
bool UnknownSpacePolicy::voxelIsBlind(const Eigen::Vector3d& c, bool above_only) const {
  if (!camera_) return false;
  const double h = 0.5 * res_;
  const double above = c.z() + h - camera_->z();  // how far the voxel reaches above the cameras
  const double below = camera_->z() - (c.z() - h);  // and below them
  // The smallest "forward distance" over the voxel's footprint: its point nearest the camera
  // and its corners (an upper bound of the minimum for the views' pyramid, exact for the cone).
  const Eigen::Vector2d lo(c.x() - h, c.y() - h);
  const Eigen::Vector2d hi(c.x() + h, c.y() + h);
  const Eigen::Vector2d cam = camera_->head<2>();
  const Eigen::Vector2d nearest = cam.cwiseMax(lo).cwiseMin(hi);
  auto reach = [&](const Eigen::Vector2d& q) {
    const Eigen::Vector2d d = q - cam;
    if (!sin_yaw_) return d.norm();
    const double u = *cos_yaw_ * d.x() + *sin_yaw_ * d.y();
    const double v = -*sin_yaw_ * d.x() + *cos_yaw_ * d.y();
    return std::max(std::fabs(u), std::fabs(v));
  };
  double least = reach(nearest);
  for (const double x : {lo.x(), hi.x()}) {
    for (const double y : {lo.y(), hi.y()}) least = std::min(least, reach({x, y}));
  }
  // above_only: the voxel wholly above the cameras (one that straddles them is judged below too).
  if (above_only) return c.z() - h >= camera_->z() - 1e-9 && above > tan_half_vfov_ * least;
  if (above > tan_half_vfov_ * least) return true;
  if (!below_cone_) return below > tan_half_vfov_ * least;
  // The cone is round: the footprint's point nearest the cameras is where it reaches deepest.
  return !std::isinf(*below_cone_) && below > *below_cone_ * (nearest - cam).norm();
}

// The voxel's square comes within the robot's radius plus one voxel of the viewpoint's foot point
// (the footprint and the floor columns its support rule asks about).
bool UnknownSpacePolicy::inOwnColumn(const Eigen::Vector3d& c) const {
  if (!camera_) return false;
  const double h = 0.5 * res_;
  const double dx = std::max(0.0, std::fabs(c.x() - camera_->x()) - h);
  const double dy = std::max(0.0, std::fabs(c.y() - camera_->y()) - h);
  const double reach = params_.robot.checkedRadius() + res_ + kContactMargin;
  return dx * dx + dy * dy <= reach * reach;
}

bool UnknownSpacePolicy::pieceEntersForbidden(const SweepPiece& piece) const {
  if (params_.unknown == UnknownSpace::kFree) return false;
  return anyPartOf(piece, [this](const SweepPiece& part) { return partEntersForbidden(part); });
}

// True when a voxel of the part's sweep (the 2D segment a -> b grown by the checked radius, z in
// [z_lo, z_hi]) is unobserved and forbidden. It is the answer of walking the octree from the root
// over the part's key box (octree_key_walk.hpp), passing over every node whose columns miss the
// sweep (rectTouchesSweep on the node's part of the box) and looking at the cubes the tree has no
// node for voxel by voxel (unknownCubeForbidden), read from the voxel states instead: every
// unobserved voxel of the box whose column touches the sweep and that the policy forbids counts
// when the walk would have reached it (walkReaches), in any order, since the answer is whether one
// exists. Observed voxels cost a byte each, whatever the tree's size.
bool UnknownSpacePolicy::partEntersForbidden(const SweepPiece& part) const {
  UnknownQuery q{part.a, part.b, params_.robot.checkedRadius() + kContactMargin, {}, {}};
  const Eigen::Vector2d lo = part.a.cwiseMin(part.b).array() - q.radius;
  const Eigen::Vector2d hi = part.a.cwiseMax(part.b).array() + q.radius;
  if (!map_.coordToKeyChecked(lo.x(), lo.y(), part.z_lo, q.lo) ||
      !map_.coordToKeyChecked(hi.x(), hi.y(), part.z_hi, q.hi)) {
    return true;  // outside the addressable volume: never observed
  }
  // An empty tree, or a root with no node below it, is looked at voxel by voxel as unobserved.
  const octomap::OcTreeNode* root = map_.getRoot();
  if (root == nullptr || !map_.nodeHasChildren(root)) return unknownCubeForbidden(q, q.lo, q.hi);
  voxels_.cover(q.lo, q.hi);
  for (unsigned kx = q.lo[0]; kx <= q.hi[0]; ++kx) {
    for (unsigned ky = q.lo[1]; ky <= q.hi[1]; ++ky) {
      const octomap::OcTreeKey column(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky), q.lo[2]);
      bool column_tested = false;
      for (unsigned kz = q.lo[2]; kz <= q.hi[2]; ++kz) {
        const std::uint8_t voxel = voxels_.at(kx, ky, kz);
        if (stateOf(voxel) != kVoxelUnknown) continue;
        if (!column_tested) {
          if (!rectTouchesSweep(column, column, q)) break;
          column_tested = true;
        }
        const Eigen::Vector3d c(map_.keyToCoord(column[0]), map_.keyToCoord(column[1]),
                                map_.keyToCoord(static_cast<octomap::key_type>(kz)));
        if (forbidsUnknown(c) && walkReaches(q, kx, ky, decidingDepth(voxel))) return true;
      }
    }
  }
  return false;
}

// Whether the walk over q's box reaches the unobserved voxel in column (kx, ky) whose cube the tree
// has no node for at `missing_depth`: every node on its way down, that missing child included,
// has its part of the box touch the sweep (the walk's test, on the same key boxes).
bool UnknownSpacePolicy::walkReaches(const UnknownQuery& q, unsigned kx, unsigned ky, unsigned missing_depth) const {
  const unsigned tree_depth = map_.getTreeDepth();
  for (unsigned depth = 1; depth <= missing_depth; ++depth) {
    const unsigned span = 1u << (tree_depth - depth);
    octomap::OcTreeKey lo = q.lo;
    octomap::OcTreeKey hi = q.hi;
    for (int axis = 0; axis < 2; ++axis) {
      const unsigned origin = (axis == 0 ? kx : ky) & ~(span - 1u);
      lo[axis] = static_cast<octomap::key_type>(std::max<unsigned>(origin, q.lo[axis]));
      hi[axis] = static_cast<octomap::key_type>(std::min<unsigned>(origin + span - 1u, q.hi[axis]));
    }
    if (!rectTouchesSweep(lo, hi, q)) return false;
  }
  return true;
}

// Does the sweep's 2D footprint touch the voxel columns [lo, hi] (x and y keys)?
bool UnknownSpacePolicy::rectTouchesSweep(const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi,
                                          const UnknownQuery& q) const {
  const double half = 0.5 * res_;
  const Eigen::Vector2d r_lo(map_.keyToCoord(lo[0]) - half, map_.keyToCoord(lo[1]) - half);
  const Eigen::Vector2d r_hi(map_.keyToCoord(hi[0]) + half, map_.keyToCoord(hi[1]) + half);
  return segmentRectangleDistance(q.a, q.b, r_lo, r_hi) <= q.radius;
}

// Some voxel in the unobserved key box [lo, hi] touches the sweep and is forbidden by the policy.
bool UnknownSpacePolicy::unknownCubeForbidden(const UnknownQuery& q, const octomap::OcTreeKey& lo,
                                              const octomap::OcTreeKey& hi) const {
  for (unsigned kx = lo[0]; kx <= hi[0]; ++kx) {
    for (unsigned ky = lo[1]; ky <= hi[1]; ++ky) {
      const octomap::OcTreeKey column(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky), lo[2]);
      if (!rectTouchesSweep(column, column, q)) continue;
      const double cx = map_.keyToCoord(column[0]);
      const double cy = map_.keyToCoord(column[1]);
      for (unsigned kz = lo[2]; kz <= hi[2]; ++kz) {
        if (forbidsUnknown({cx, cy, map_.keyToCoord(static_cast<octomap::key_type>(kz))})) return true;
      }
    }
  }
  return false;
}

}  // namespace aonav::planning::internal
