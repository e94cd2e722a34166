// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <octomap/OcTree.h>

#include "aonav/common/geometry.hpp"

namespace aonav::testing {

/// A generated map: known free space in a box, a floor layer, and random solid boxes (walls,
/// blocks, one-voxel legs, table tops), written voxel by voxel.
struct VoxelWorld {
  std::shared_ptr<octomap::OcTree> tree;
  Eigen::AlignedBox3d known;  // region that was observed (free unless occupied)
};

inline VoxelWorld generateVoxelWorld(unsigned seed, double resolution = 0.05, double size = 6.0) {
  std::mt19937 rng(seed);
  VoxelWorld world;
  world.tree = std::make_shared<octomap::OcTree>(resolution);
  world.known = Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, -resolution),
                                    Eigen::Vector3d(size, size, 2.0));
  std::vector<Eigen::AlignedBox3d> solids;
  std::uniform_real_distribution<double> pos(0.3, size - 0.3);
  for (int i = 0; i < 6; ++i) {  // blocks
    const Eigen::Vector3d c(pos(rng), pos(rng), 0.0);
    const Eigen::Vector3d half(std::uniform_real_distribution<double>(0.1, 0.5)(rng),
                               std::uniform_real_distribution<double>(0.1, 0.5)(rng), 0.0);
    solids.emplace_back(c - half, c + half + Eigen::Vector3d(0, 0, 1.0));
  }
  for (int i = 0; i < 10; ++i) {  // thin legs, one voxel across
    const Eigen::Vector3d c(pos(rng), pos(rng), 0.0);
    solids.emplace_back(c, c + Eigen::Vector3d(resolution * 0.5, resolution * 0.5, 0.7));
  }
  for (int i = 0; i < 3; ++i) {  // table tops with nothing below them but legs
    const Eigen::Vector3d c(pos(rng), pos(rng), 0.7);
    solids.emplace_back(c - Eigen::Vector3d(0.4, 0.3, 0.0), c + Eigen::Vector3d(0.4, 0.3, 0.04));
  }
  auto occupied = [&](const Eigen::Vector3d& p) {
    if (p.z() < 0.0) return true;  // floor layer
    for (const auto& s : solids) {
      if (s.contains(p)) return true;
    }
    return false;
  };
  for (double x = resolution / 2; x < size; x += resolution) {
    for (double y = resolution / 2; y < size; y += resolution) {
      for (double z = -resolution / 2; z < 2.0; z += resolution) {
        const Eigen::Vector3d p(x, y, z);
        world.tree->updateNode(x, y, z, occupied(p), true);
      }
    }
  }
  world.tree->updateInnerOccupancy();
  world.tree->prune();
  return world;
}

/// Occupied leaves as boxes (the brute-force oracle's view of the map).
inline std::vector<Eigen::AlignedBox3d> occupiedBoxes(const octomap::OcTree& tree) {
  std::vector<Eigen::AlignedBox3d> boxes;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const double h = it.getSize() / 2.0;
    const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
    boxes.emplace_back(c - Eigen::Vector3d::Constant(h), c + Eigen::Vector3d::Constant(h));
  }
  return boxes;
}

/// Brute force: signed clearance of a horizontal sweep (min over z-overlapping boxes of the 2D
/// distance minus the radius); <= 0 means collision.
inline double oracleClearance(const std::vector<Eigen::AlignedBox3d>& boxes,
                              const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                              double z_lo, double z_hi) {
  double best = 1e9;
  for (const auto& box : boxes) {
    if (box.max().z() < z_lo || box.min().z() > z_hi) continue;
    const double d = segmentRectangleDistance(a.head<2>(), b.head<2>(), box.min().head<2>(),
                                              box.max().head<2>());
    best = std::min(best, d - radius);
  }
  return best;
}

}  // namespace aonav::testing
