// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <octomap/OcTree.h>

#include "aonav/perception/occupancy_map_builder.hpp"
#include "grid_box.hpp"

namespace aonav::perception::internal {

// One voxel's update: its Morton code and whether it is a hit (else a miss), in one word so
// that the update list of a large insertion stays small.
struct VoxelUpdate {
  uint64_t code;  // morton << 1 | hit
  uint64_t morton() const { return code >> 1; }
  bool hit() const { return (code & 1u) != 0; }
};

// The last stage of a merged update: one update per marked voxel of the scratch grid applied to
// the tree, occupied beating free. The box is cut into bricks of 8^3 voxels aligned in key space,
// which are octree subtrees three levels above the leaves; bricks are visited in Morton
// (depth-first) order, each brick's updates gathered into a small buffer and applied below its
// node, while the path of nodes from the root is kept from one brick to the next (a leaf-block
// cache: only the part of the path that changes is walked, and a node is finished, pruned or its
// occupancy updated, once when it is left). Keeps its buffers between updates.
class BrickTreeUpdate {
 public:
  explicit BrickTreeUpdate(octomap::OcTree& tree) : tree_(tree) {}

  // Applies the updates `grid` (laid out as `box`) marks, counting them in `result`.
  void apply(const std::vector<uint8_t>& grid, const GridBox& box, InsertStats& result);

 private:
  using OcTreeNode = octomap::OcTreeNode;

  static constexpr int kBrickDepth = 13;  // tree depth of an 8^3 brick's node (16 - 3)

  // Applies the brick's `count` updates (in updates_, Morton order) below the brick's node.
  void applyBrick(uint64_t brick, size_t count, InsertStats& result);
  // Applies updates [begin, end) below `node` at `depth`, then finishes it.
  void applyRange(OcTreeNode* node, unsigned depth, size_t begin, size_t end, bool just_created,
                  InsertStats& result);

  // The child `child` of `node`; created, and `created` set, when it does not exist yet.
  OcTreeNode* childOf(OcTreeNode* node, unsigned child, bool& created) {
    if (tree_.nodeChildExists(node, child)) return tree_.getNodeChild(node, child);
    created = true;
    return tree_.createNodeChild(node, child);
  }

  // A node left for good: pruned when its children allow it, else its occupancy is theirs.
  void finish(OcTreeNode* node) {
    if (!tree_.nodeHasChildren(node)) return;  // a leaf (e.g. a pruned block left alone)
    if (!tree_.pruneNode(node)) node->updateOccupancyChildren();
  }

  float logOdds(const VoxelUpdate& u) const { return u.hit() ? hit_log_odds_ : miss_log_odds_; }

  bool unchanged(const OcTreeNode* node, float update) const {
    return (update >= 0.0f && node->getLogOdds() >= tree_.getClampingThresMaxLog()) ||
           (update <= 0.0f && node->getLogOdds() <= tree_.getClampingThresMinLog());
  }

  // Whether none of updates [begin, end) would change the clamped value of the leaf `node`.
  bool allUnchanged(const OcTreeNode* node, size_t begin, size_t end) const {
    for (size_t i = begin; i < end; ++i) {
      if (!unchanged(node, logOdds(updates_[i]))) return false;
    }
    return true;
  }

  octomap::OcTree& tree_;
  std::vector<uint64_t> bricks_;
  std::unique_ptr<VoxelUpdate[]> updates_;  // one brick's updates
  std::array<OcTreeNode*, 14> path_{};      // nodes from the root to the current brick's node
  int path_top_ = -1;                       // depth of the deepest valid entry of path_
  uint64_t path_brick_ = 0;                 // the brick path_ leads to
  float hit_log_odds_ = 0.0f;
  float miss_log_odds_ = 0.0f;
};

}  // namespace aonav::perception::internal
