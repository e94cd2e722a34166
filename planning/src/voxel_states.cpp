// SPDX-License-Identifier: Apache-2.0
#include "voxel_states.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <utility>

#include "aonav/common/demand.hpp"

namespace aonav::planning::internal {

namespace {

constexpr unsigned kTreeDepth = 16;
constexpr unsigned kBrickDepth = kTreeDepth - VoxelStates::kBrickBits;  // the bricks' nodes

std::uint8_t unknownByte(unsigned missing_depth) {
  return static_cast<std::uint8_t>(kVoxelUnknown | (missing_depth << 2));
}

// The cube of `edge` voxels at (x0, y0, z0) in the brick gets `byte`.
void setCube(VoxelStates::Brick& out, unsigned x0, unsigned y0, unsigned z0, unsigned edge, std::uint8_t byte) {
  for (unsigned z = z0; z < z0 + edge; ++z) {
    for (unsigned y = y0; y < y0 + edge; ++y) {
      for (unsigned x = x0; x < x0 + edge; ++x) out[VoxelStates::indexInBrick(x, y, z)] = byte;
    }
  }
}

std::atomic<std::uint64_t> g_next_states_id{1};

// Each thread's direct-mapped cache of the bricks it looked up: (instance, brick code) -> entry.
struct CachedBrick {
  std::uint64_t owner = 0;  // no instance has id 0
  std::uint64_t code = 0;
  const VoxelStates::Entry* entry = nullptr;
};
constexpr size_t kThreadCacheSlots = 1024;
thread_local std::array<CachedBrick, kThreadCacheSlots> t_bricks{};

}  // namespace

VoxelStates::VoxelStates(const octomap::OcTree& map, std::function<bool(const octomap::OcTreeNode*)> marked)
    : map_(map), marked_(std::move(marked)), id_(g_next_states_id.fetch_add(1, std::memory_order_relaxed)) {
  AONAV_DEMAND(map.getTreeDepth() == kTreeDepth, "the voxel states read OctoMap's trees of depth 16");
}

const VoxelStates::Entry& VoxelStates::brick(unsigned bx, unsigned by, unsigned bz) const {
  const std::uint64_t code = (std::uint64_t{bx} << 26) | (std::uint64_t{by} << 13) | std::uint64_t{bz};
  const std::uint64_t hash = code * 0x9E3779B97F4A7C15ull;
  CachedBrick& cached = t_bricks[static_cast<size_t>(((hash ^ (id_ * 0xC2B2AE3D27D4EB4Full)) >> 40) % kThreadCacheSlots)];
  if (cached.owner == id_ && cached.code == code) return *cached.entry;
  Shard& shard = shards_[static_cast<size_t>(hash >> 58) % kShards];
  const std::lock_guard<std::mutex> lock(shard.mutex);
  std::unique_ptr<Entry>& slot = shard.bricks[code];
  if (!slot) {
    slot = std::make_unique<Entry>();
    fill(bx, by, bz, slot->voxels);
    slot->any_marked = std::any_of(slot->voxels.begin(), slot->voxels.end(),
                                   [](std::uint8_t v) { return (v & kVoxelMarked) != 0; });
  }
  // The entry keeps its address while this lives (the map holds it by pointer).
  cached = CachedBrick{id_, code, slot.get()};
  return *slot;
}

std::uint8_t VoxelStates::leafByte(const octomap::OcTreeNode* leaf, unsigned depth) const {
  const unsigned mark = marked_ && marked_(leaf) ? kVoxelMarked : 0u;
  return static_cast<std::uint8_t>((map_.isNodeOccupied(leaf) ? kVoxelOccupied : kVoxelFree) | (depth << 2) | mark);
}

// Descends to the brick's node as OcTree::search does (a leaf above it holds the whole brick, a
// missing child leaves it unobserved), then reads the three levels below it.
void VoxelStates::fill(unsigned bx, unsigned by, unsigned bz, Brick& out) const {
  const octomap::OcTreeNode* node = map_.getRoot();
  if (node == nullptr) {
    out.fill(unknownByte(0));
    return;
  }
  for (unsigned depth = 0; depth < kBrickDepth; ++depth) {
    if (!map_.nodeHasChildren(node)) {
      out.fill(leafByte(node, depth));
      return;
    }
    const unsigned bit = kBrickDepth - 1 - depth;
    const unsigned child = ((bx >> bit) & 1u) | (((by >> bit) & 1u) << 1) | (((bz >> bit) & 1u) << 2);
    if (!map_.nodeChildExists(node, child)) {
      out.fill(unknownByte(depth + 1));
      return;
    }
    node = map_.getNodeChild(node, child);
  }
  if (!map_.nodeHasChildren(node)) {
    out.fill(leafByte(node, kBrickDepth));
    return;
  }
  fillBelow(node, kBrickDepth, 0, 0, 0, out);
}

// The children of `node` (at `depth`, its cube at (x0, y0, z0) in the brick).
void VoxelStates::fillBelow(const octomap::OcTreeNode* node, unsigned depth, unsigned x0, unsigned y0,
                            unsigned z0, Brick& out) const {
  const unsigned edge = 1u << (kTreeDepth - depth - 1);  // a child's cube, in voxels
  for (unsigned c = 0; c < 8; ++c) {
    const unsigned x = x0 + ((c & 1u) ? edge : 0u);
    const unsigned y = y0 + ((c & 2u) ? edge : 0u);
    const unsigned z = z0 + ((c & 4u) ? edge : 0u);
    if (!map_.nodeChildExists(node, c)) {
      setCube(out, x, y, z, edge, unknownByte(depth + 1));
      continue;
    }
    const octomap::OcTreeNode* child = map_.getNodeChild(node, c);
    if (depth + 1 >= kTreeDepth || !map_.nodeHasChildren(child)) {
      setCube(out, x, y, z, edge, leafByte(child, depth + 1));
      continue;
    }
    fillBelow(child, depth + 1, x, y, z, out);
  }
}

void VoxelBox::cover(const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi) {
  constexpr unsigned b = VoxelStates::kBrickBits;
  size_t total = 1;
  for (int a = 0; a < 3; ++a) {
    lo_[a] = static_cast<unsigned>(lo[a]) >> b;
    count_[a] = (static_cast<unsigned>(hi[a]) >> b) - lo_[a] + 1u;
    total *= count_[a];
  }
  bricks_.resize(total);
  size_t i = 0;
  for (unsigned z = 0; z < count_[2]; ++z) {
    for (unsigned y = 0; y < count_[1]; ++y) {
      for (unsigned x = 0; x < count_[0]; ++x) bricks_[i++] = &states_.brick(lo_[0] + x, lo_[1] + y, lo_[2] + z);
    }
  }
}

}  // namespace aonav::planning::internal
