// SPDX-License-Identifier: Apache-2.0
#include "brick_tree_update.hpp"

#include <algorithm>
#include <cstring>

#include "aonav/common/demand.hpp"

namespace aonav::perception::internal {
namespace {

// Spreads the 16 low bits of v so that bit i lands on bit 3i.
uint64_t spreadBits3(uint64_t v) {
  v &= 0xFFFF;
  v = (v | (v << 32)) & 0x001F00000000FFFFull;
  v = (v | (v << 16)) & 0x001F0000FF0000FFull;
  v = (v | (v << 8)) & 0x100F00F00F00F00Full;
  v = (v | (v << 4)) & 0x10C30C30C30C30C3ull;
  v = (v | (v << 2)) & 0x1249249249249249ull;
  return v;
}

// Morton code whose 3-bit groups are OctoMap's child indices (x bit 0, y bit 1, z bit 2), so
// sorting by it gives the octree's depth-first order.
uint64_t mortonCode(unsigned x, unsigned y, unsigned z) {
  return spreadBits3(x) | (spreadBits3(y) << 1) | (spreadBits3(z) << 2);
}

}  // namespace

using octomap::OcTreeKey;

void BrickTreeUpdate::apply(const std::vector<uint8_t>& grid, const GridBox& box,
                            InsertStats& result) {
  hit_log_odds_ = tree_.getProbHitLog();
  miss_log_odds_ = tree_.getProbMissLog();
  if (!updates_) updates_.reset(new VoxelUpdate[512]);
  path_top_ = -1;
  // Bricks of 8^3 voxels aligned in key space are octree subtrees three levels above the leaves.
  std::array<int, 3> brick_lo{};
  std::array<int, 3> brick_hi{};
  for (int a = 0; a < 3; ++a) {
    brick_lo[a] = box.min[a] >> 3;
    brick_hi[a] = (box.min[a] + box.size[a] - 1) >> 3;
  }
  bricks_.clear();
  for (int bz = brick_lo[2]; bz <= brick_hi[2]; ++bz) {
    for (int by = brick_lo[1]; by <= brick_hi[1]; ++by) {
      for (int bx = brick_lo[0]; bx <= brick_hi[0]; ++bx) {
        bricks_.push_back(mortonCode(static_cast<unsigned>(bx), static_cast<unsigned>(by),
                                     static_cast<unsigned>(bz)));
      }
    }
  }
  std::sort(bricks_.begin(), bricks_.end());
  static const std::array<std::array<uint8_t, 3>, 512> kBrickOrder = [] {
    std::array<std::array<uint8_t, 3>, 512> order{};
    for (unsigned m = 0; m < 512; ++m) {
      std::array<uint8_t, 3> xyz{};
      for (unsigned bit = 0; bit < 3; ++bit) {
        for (unsigned a = 0; a < 3; ++a) {
          xyz[a] = static_cast<uint8_t>(xyz[a] | (((m >> (3 * bit + a)) & 1u) << bit));
        }
      }
      order[m] = xyz;
    }
    return order;
  }();
  const std::array<int, 3> box_hi{box.min[0] + box.size[0], box.min[1] + box.size[1],
                                   box.min[2] + box.size[2]};
  // Grid offsets of a brick's voxels in Morton order, for bricks wholly inside the box.
  std::array<ptrdiff_t, 512> offsets{};
  for (unsigned m = 0; m < 512; ++m) {
    offsets[m] = (static_cast<ptrdiff_t>(kBrickOrder[m][2]) * box.size[1] + kBrickOrder[m][1]) *
                     box.size[0] + kBrickOrder[m][0];
  }
  for (uint64_t brick : bricks_) {
    // Decode the brick's coordinates from its Morton code.
    std::array<int, 3> b{};
    for (unsigned bit = 0; bit < 16; ++bit) {
      for (unsigned a = 0; a < 3; ++a) b[a] |= static_cast<int>(((brick >> (3 * bit + a)) & 1u) << bit);
    }
    const uint64_t base = brick << 9;
    const int x0 = b[0] << 3, y0 = b[1] << 3, z0 = b[2] << 3;
    if (x0 >= box.min[0] && y0 >= box.min[1] && z0 >= box.min[2] && x0 + 8 <= box_hi[0] &&
        y0 + 8 <= box_hi[1] && z0 + 8 <= box_hi[2]) {
      const uint8_t* origin_cell = grid.data() + box.index(x0, y0, z0);
      // Most bricks are untouched: test the 64 rows of 8 voxels a word at a time.
      uint64_t any = 0;
      for (int z = 0; z < 8; ++z) {
        for (int y = 0; y < 8; ++y) {
          uint64_t row;
          std::memcpy(&row, origin_cell + (static_cast<ptrdiff_t>(z) * box.size[1] + y) * box.size[0],
                      sizeof(row));
          any |= row;
        }
      }
      if (any == 0) continue;
      VoxelUpdate* out = updates_.get();
      size_t n = 0;
      for (unsigned m = 0; m < 512; ++m) {
        // Written unconditionally and kept only when the voxel was touched: no branch to mispredict.
        const uint8_t cell = origin_cell[offsets[m]];
        out[n].code = ((base | m) << 1) | ((cell & kOccupied) ? 1u : 0u);
        n += (cell & (kOccupied | kFree)) != 0;
      }
      if (n > 0) applyBrick(brick, n, result);
      continue;
    }
    size_t n = 0;
    for (unsigned m = 0; m < 512; ++m) {
      const int kx = x0 | kBrickOrder[m][0];
      const int ky = y0 | kBrickOrder[m][1];
      const int kz = z0 | kBrickOrder[m][2];
      if (kx < box.min[0] || ky < box.min[1] || kz < box.min[2] || kx >= box_hi[0] ||
          ky >= box_hi[1] || kz >= box_hi[2]) {
        continue;
      }
      const uint8_t cell = grid[box.index(kx, ky, kz)];
      if (cell & (kOccupied | kFree)) {
        updates_[n++].code = ((base | m) << 1) | ((cell & kOccupied) ? 1u : 0u);
      }
    }
    if (n > 0) applyBrick(brick, n, result);
  }
  for (; path_top_ >= 0; --path_top_) finish(path_[static_cast<size_t>(path_top_)]);
}

void BrickTreeUpdate::applyBrick(uint64_t brick, size_t count, InsertStats& result) {
  for (size_t i = 0; i < count; ++i) {
    if (updates_[i].hit()) {
      ++result.occupied_updates;
    } else {
      ++result.free_updates;
    }
  }
  size_t begin = 0;
  if (tree_.getRoot() == nullptr) {
    // OctoMap creates the root only inside its own update; let it apply the first voxel.
    const uint64_t m = updates_[0].morton();
    OcTreeKey key;
    for (int a = 0; a < 3; ++a) {
      unsigned value = 0;
      for (unsigned bit = 0; bit < 16; ++bit) value |= ((m >> (3 * bit + a)) & 1u) << bit;
      key[a] = static_cast<uint16_t>(value);
    }
    tree_.updateNode(key, logOdds(updates_[0]), false);
    begin = 1;
    if (begin == count) return;
  }
  if (path_top_ < 0) {
    path_[0] = tree_.getRoot();
    path_top_ = 0;
    path_brick_ = brick;
  }
  // Leave the nodes the new brick does not share with the previous one.
  int common = path_top_;
  while (common > 0 && (brick >> (3 * (kBrickDepth - common))) !=
                           (path_brick_ >> (3 * (kBrickDepth - common)))) {
    --common;
  }
  for (; path_top_ > common; --path_top_) finish(path_[static_cast<size_t>(path_top_)]);
  path_brick_ = brick;
  bool created = false;
  for (int d = common; d < kBrickDepth; ++d) {
    OcTreeNode* node = path_[static_cast<size_t>(d)];
    if (!created && !tree_.nodeHasChildren(node)) {
      // A pruned region: skip this brick when no update would change it.
      if (allUnchanged(node, begin, count)) {
        result.skipped_clamped += count - begin;
        return;
      }
      tree_.expandNode(node);
    }
    const unsigned child = static_cast<unsigned>(brick >> (3 * (kBrickDepth - 1 - d))) & 7u;
    created = false;
    path_[static_cast<size_t>(d + 1)] = childOf(node, child, created);
    path_top_ = d + 1;
  }
  // The brick's node is finished by applyRange itself.
  applyRange(path_[kBrickDepth], kBrickDepth, begin, count, created, result);
  path_top_ = kBrickDepth - 1;
}

void BrickTreeUpdate::applyRange(OcTreeNode* node, unsigned depth, size_t begin, size_t end,
                                 bool just_created, InsertStats& result) {
  const unsigned tree_depth = tree_.getTreeDepth();
  if (depth == tree_depth) {
    AONAV_DEMAND(end == begin + 1, "one update per voxel");
    if (!just_created && unchanged(node, logOdds(updates_[begin]))) {
      ++result.skipped_clamped;
      return;
    }
    tree_.updateNodeLogOdds(node, logOdds(updates_[begin]));
    return;
  }
  const bool is_leaf = just_created || !tree_.nodeHasChildren(node);
  const size_t subtree_voxels = size_t{1} << (3 * (tree_depth - depth));
  if (is_leaf && end - begin == subtree_voxels) {
    // Every voxel below a leaf gets the same update: the result is that leaf with the
    // updated value, which is what creating the children and pruning them would give.
    bool uniform = true;
    for (size_t i = begin + 1; i < end && uniform; ++i) {
      uniform = logOdds(updates_[i]) == logOdds(updates_[begin]);
    }
    if (uniform) {
      if (!just_created && unchanged(node, logOdds(updates_[begin]))) {
        result.skipped_clamped += end - begin;
      } else {
        tree_.updateNodeLogOdds(node, logOdds(updates_[begin]));
      }
      return;
    }
  }
  if (!just_created && !tree_.nodeHasChildren(node)) {
    // A pruned region: skip it whole when no update would change it.
    if (allUnchanged(node, begin, end)) {
      result.skipped_clamped += end - begin;
      return;
    }
    tree_.expandNode(node);
  }
  const unsigned shift = 3 * (tree_depth - 1 - depth);
  size_t i = begin;
  const VoxelUpdate* updates = updates_.get();
  while (i < end) {
    const unsigned child = static_cast<unsigned>(updates[i].morton() >> shift) & 7u;
    // The updates are sorted, so this child's run ends at the first code of a later child.
    const uint64_t next = ((updates[i].morton() >> shift) + 1) << shift;
    const size_t j = static_cast<size_t>(
        std::partition_point(updates + i + 1, updates + end,
                             [next](const VoxelUpdate& u) { return u.morton() < next; }) -
        updates);
    bool created = false;
    OcTreeNode* child_node = childOf(node, child, created);
    applyRange(child_node, depth + 1, i, j, created, result);
    i = j;
  }
  if (!tree_.pruneNode(node)) node->updateOccupancyChildren();
}

}  // namespace aonav::perception::internal
