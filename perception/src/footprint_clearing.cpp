// SPDX-License-Identifier: Apache-2.0
// Footprint clearing (OccupancyMapBuilder::clearCylinder): the robot's own cylinder freed of
// spurious returns after an update.
#include "aonav/perception/occupancy_map_builder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"

namespace aonav::perception {
namespace {

constexpr float kClearMargin = 1e-3f;  // log-odds below the occupancy threshold of a cleared voxel

}  // namespace

size_t OccupancyMapBuilder::clearCylinder(const Eigen::Vector3d& foot_W, double radius, double z_lo, double z_hi) {
  requireParam(std::isfinite(radius) && radius > 0.0 && z_hi > z_lo, "clearCylinder", radius,
               "needs a positive radius and z_hi > z_lo");
  if (!foot_W.allFinite() || !std::isfinite(z_lo) || !std::isfinite(z_hi)) {
    throw InvalidArgument("clearCylinder: the foot point (" + std::to_string(foot_W.x()) + ", " +
                          std::to_string(foot_W.y()) + ", " + std::to_string(foot_W.z()) + ") and heights must be finite");
  }
  // Just below the occupancy threshold, so that one hit (at least prob_hit's log-odds) makes the
  // voxel occupied again; never below the clamping minimum.
  const float lowered_log_odds =
      std::max(tree_->getOccupancyThresLog() - std::min(kClearMargin, 0.5f * tree_->getProbHitLog()),
               tree_->getClampingThresMinLog());
  const double bottom = foot_W.z() + z_lo;
  const double top = foot_W.z() + z_hi;
  octomap::OcTreeKey klo, khi;
  if (!tree_->coordToKeyChecked(foot_W.x() - radius, foot_W.y() - radius, bottom, klo) ||
      !tree_->coordToKeyChecked(foot_W.x() + radius, foot_W.y() + radius, top, khi)) {
    return 0;  // outside the addressable volume
  }
  // One voxel of margin against rounding in the key conversion; the voxel tests decide.
  constexpr unsigned key_max = std::numeric_limits<octomap::key_type>::max();
  std::array<unsigned, 3> first{}, last{};
  for (int a = 0; a < 3; ++a) {
    first[a] = klo[a] > 0 ? klo[a] - 1u : 0u;
    last[a] = std::min<unsigned>(khi[a] + 1u, key_max);
  }
  // Voxel k spans [(k - offset) * resolution, (k - offset + 1) * resolution) on each axis, as
  // OctoMap's coordToKey floors; its edges, not its centre, are tested.
  const double resolution = tree_->getResolution();
  const int key_offset = 1 << (tree_->getTreeDepth() - 1);
  auto lowEdge = [&](unsigned k) { return (static_cast<int>(k) - key_offset) * resolution; };
  auto highEdge = [&](unsigned k) { return (static_cast<int>(k) - key_offset + 1) * resolution; };
  // Distance from the axis to the far side of a voxel's span along one horizontal axis.
  auto farSide = [&](unsigned k, double axis) {
    return std::max(std::fabs(lowEdge(k) - axis), std::fabs(highEdge(k) - axis));
  };
  size_t lowered = 0;
  for (unsigned kx = first[0]; kx <= last[0]; ++kx) {
    const double dx = farSide(kx, foot_W.x());
    for (unsigned ky = first[1]; ky <= last[1]; ++ky) {
      // The voxel's whole square must lie inside, its farthest corner included: a surface beside
      // the robot whose voxel reaches into the cylinder (a table leg, a wall) stays.
      const double dy = farSide(ky, foot_W.y());
      if (dx * dx + dy * dy > radius * radius) continue;
      for (unsigned kz = first[2]; kz <= last[2]; ++kz) {
        // So must its whole height: a voxel reaching below the clearance or above the top stays.
        if (lowEdge(kz) < bottom || highEdge(kz) > top) continue;
        const octomap::OcTreeKey key(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky),
                                     static_cast<octomap::key_type>(kz));
        // Unknown stays unknown and free stays as it is: only observed obstacles are lowered.
        const octomap::OcTreeNode* node = tree_->search(key);
        if (node == nullptr || !tree_->isNodeOccupied(node)) continue;
        // OctoMap's eager update: expands a pruned block (its voxels were all observed), then
        // updates every parent on the way up and prunes, as insertion does.
        tree_->setNodeValue(key, lowered_log_odds, false);
        ++lowered;
      }
    }
  }
  return lowered;
}

}  // namespace aonav::perception
