// SPDX-License-Identifier: Apache-2.0
#pragma once

// The one walk of the octree over a box of voxel keys that every check of the validator makes: the
// floor under a foot, the floor under a footprint, the evidence boxes a sweep reaches and the
// unobserved space it enters.

#include <algorithm>

#include <octomap/OcTree.h>

namespace aonav::planning::internal {

// Node at `depth` whose key box starts at (x0, y0, z0); see walkKeyBox.
template <typename Enter, typename Visit>
bool walkKeyBoxNode(const octomap::OcTree& map, const octomap::OcTreeNode* node, unsigned depth, unsigned x0,
                    unsigned y0, unsigned z0, const octomap::OcTreeKey& box_lo, const octomap::OcTreeKey& box_hi,
                    Enter& enter, Visit& visit) {
  const unsigned tree_depth = map.getTreeDepth();
  const unsigned child_span = 1u << (tree_depth - depth - 1);
  for (unsigned c = 0; c < 8; ++c) {
    const unsigned origin[3] = {x0 + ((c & 1u) ? child_span : 0u), y0 + ((c & 2u) ? child_span : 0u),
                                z0 + ((c & 4u) ? child_span : 0u)};
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
    bool overlaps = true;
    for (int axis = 0; axis < 3 && overlaps; ++axis) {
      const unsigned l = std::max<unsigned>(origin[axis], box_lo[axis]);
      const unsigned h = std::min<unsigned>(origin[axis] + child_span - 1u, box_hi[axis]);
      overlaps = l <= h;
      lo[axis] = static_cast<octomap::key_type>(l);
      hi[axis] = static_cast<octomap::key_type>(h);
    }
    if (!overlaps || !enter(lo, hi)) continue;
    if (!map.nodeChildExists(node, c)) {
      if (visit(nullptr, lo, hi)) return true;
      continue;
    }
    const octomap::OcTreeNode* child = map.getNodeChild(node, c);
    if (depth + 1 >= tree_depth || !map.nodeHasChildren(child)) {
      if (visit(child, lo, hi)) return true;
      continue;
    }
    if (walkKeyBoxNode(map, child, depth + 1, origin[0], origin[1], origin[2], box_lo, box_hi, enter, visit)) {
      return true;
    }
  }
  return false;
}

// Calls visit(leaf, lo, hi) for every part of the key box [box_lo, box_hi] that one tree node
// decides: an observed leaf (possibly pruned, covering many voxels), or nullptr for a cube the tree
// has no node for (unobserved). [lo, hi] is that part's key box. Below the root, a part that
// enter(lo, hi) refuses is passed over with every node under it. Stops, returning true, as soon as
// visit does.
template <typename Enter, typename Visit>
bool walkKeyBox(const octomap::OcTree& map, const octomap::OcTreeKey& box_lo, const octomap::OcTreeKey& box_hi,
                Enter&& enter, Visit&& visit) {
  const octomap::OcTreeNode* root = map.getRoot();
  if (root == nullptr) return visit(nullptr, box_lo, box_hi);
  if (!map.nodeHasChildren(root)) return visit(root, box_lo, box_hi);
  return walkKeyBoxNode(map, root, 0, 0, 0, 0, box_lo, box_hi, enter, visit);
}

// walkKeyBox entering every part.
template <typename Visit>
bool walkKeyBox(const octomap::OcTree& map, const octomap::OcTreeKey& box_lo, const octomap::OcTreeKey& box_hi,
                Visit&& visit) {
  return walkKeyBox(
      map, box_lo, box_hi, [](const octomap::OcTreeKey&, const octomap::OcTreeKey&) { return true; }, visit);
}

}  // namespace aonav::planning::internal
