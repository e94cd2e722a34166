// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <unordered_map>

#include <octomap/OcTree.h>

namespace aonav::testing {

/// Every known voxel of a tree at the finest resolution, pruned leaves expanded:
/// packed key -> occupied?
inline std::unordered_map<uint64_t, bool> knownVoxels(const octomap::OcTree& tree) {
  std::unordered_map<uint64_t, bool> voxels;
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const bool occupied = tree.isNodeOccupied(*it);
    const octomap::OcTreeKey key = it.getKey();
    const unsigned span = 1u << (max_depth - it.getDepth());
    const unsigned mask = ~(span - 1u);
    for (unsigned dx = 0; dx < span; ++dx) {
      for (unsigned dy = 0; dy < span; ++dy) {
        for (unsigned dz = 0; dz < span; ++dz) {
          const uint64_t kx = (key[0] & mask) + dx;
          const uint64_t ky = (key[1] & mask) + dy;
          const uint64_t kz = (key[2] & mask) + dz;
          voxels[(kx << 32) | (ky << 16) | kz] = occupied;
        }
      }
    }
  }
  return voxels;
}

/// Agreement of two maps: occupied sets and free sets.
struct VoxelAgreement {
  size_t occupied_a = 0, occupied_b = 0, occupied_both = 0;
  size_t free_a = 0, free_b = 0, free_both = 0;
};

inline VoxelAgreement compareVoxels(const octomap::OcTree& a, const octomap::OcTree& b) {
  const auto va = knownVoxels(a);
  const auto vb = knownVoxels(b);
  VoxelAgreement r;
  for (const auto& [key, occ] : va) (occ ? r.occupied_a : r.free_a)++;
  for (const auto& [key, occ] : vb) {
    (occ ? r.occupied_b : r.free_b)++;
    const auto it = va.find(key);
    if (it != va.end() && it->second == occ) (occ ? r.occupied_both : r.free_both)++;
  }
  return r;
}

/// True when every inner node's log-odds equals the maximum of its children's, i.e. the tree
/// needs no updateInnerOccupancy() before FCL or iterator queries.
inline bool innerOccupancyConsistent(const octomap::OcTree& tree) {
  for (auto it = tree.begin_tree(), end = tree.end_tree(); it != end; ++it) {
    if (it.isLeaf()) continue;
    const octomap::OcTreeNode* node = &(*it);
    float max_child = -1e9f;
    for (unsigned i = 0; i < 8; ++i) {
      if (tree.nodeChildExists(node, i)) {
        max_child = std::max(max_child, tree.getNodeChild(node, i)->getLogOdds());
      }
    }
    if (std::fabs(max_child - node->getLogOdds()) > 1e-6f) return false;
  }
  return true;
}

}  // namespace aonav::testing
