// SPDX-License-Identifier: Apache-2.0
#pragma once

// What the map says of each voxel (unobserved, free, occupied), read from the octree once per brick
// of 8^3 voxels and kept for the validator's lifetime, so that the many small key-box queries of one
// decision (the floor under a foot, the floor under a footprint, the stack under a floor voxel) read
// bytes instead of descending the tree from the root each time. The octree walk (octree_key_walk.hpp)
// costs what the tree's depth and detail cost; a lookup here does not depend on the tree's size.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include <octomap/OcTree.h>

namespace aonav::planning::internal {

// One voxel's byte: its state in the low two bits, the depth of the tree node that decides it (the
// leaf that holds it, or the missing child where the tree has no node) in the next five, and the
// top bit when the leaf holding it is marked (VoxelStates' predicate: FCL's "occupied").
enum VoxelState : std::uint8_t { kVoxelUnknown = 0, kVoxelFree = 1, kVoxelOccupied = 2 };
constexpr std::uint8_t kVoxelMarked = 0x80;

inline VoxelState stateOf(std::uint8_t voxel) { return static_cast<VoxelState>(voxel & 3u); }
inline unsigned decidingDepth(std::uint8_t voxel) { return (voxel >> 2) & 31u; }

// The voxel states of an octree that does not change while this lives, filled brick by brick on first
// need. Unobserved: no node holds the voxel (octomap::OcTree::search returns null); occupied:
// OcTree::isNodeOccupied of the leaf that holds it; free otherwise. Thread-safe: a brick is filled
// once under its shard's lock; each thread remembers the bricks it looked up in a small direct-mapped
// cache of its own, so a repeated lookup takes no lock (until another brick takes its slot).
class VoxelStates {
 public:
  static constexpr unsigned kBrickBits = 3;  // bricks of 8^3 voxels: the nodes three levels above the leaves
  static constexpr unsigned kBrickVoxels = 1u << (3 * kBrickBits);
  static constexpr unsigned kBrickMask = (1u << kBrickBits) - 1u;  // a key's bits within its brick
  using Brick = std::array<std::uint8_t, kBrickVoxels>;
  // A brick's voxels and whether any of them is marked (a check looking for marked voxels passes
  // over the rest whole).
  struct Entry {
    Brick voxels;
    bool any_marked = false;
  };

  // Keeps a reference to `map` (tree depth 16, OctoMap's), which must outlive this and not change.
  // `marked`, when given, sets kVoxelMarked on every voxel of each leaf it holds for.
  explicit VoxelStates(const octomap::OcTree& map,
                       std::function<bool(const octomap::OcTreeNode*)> marked = {});
  VoxelStates(const VoxelStates&) = delete;
  VoxelStates& operator=(const VoxelStates&) = delete;

  // The brick whose voxels have keys (bx << 3 .. bx << 3 | 7, ...), voxel (x, y, z) at index
  // (z * 8 + y) * 8 + x. The reference stays valid while this lives.
  const Entry& brick(unsigned bx, unsigned by, unsigned bz) const;

  static unsigned indexInBrick(unsigned kx, unsigned ky, unsigned kz) {
    return (((kz & kBrickMask) << kBrickBits) + (ky & kBrickMask)) * (1u << kBrickBits) + (kx & kBrickMask);
  }

 private:
  void fill(unsigned bx, unsigned by, unsigned bz, Brick& out) const;
  void fillBelow(const octomap::OcTreeNode* node, unsigned depth, unsigned x0, unsigned y0, unsigned z0,
                 Brick& out) const;
  std::uint8_t leafByte(const octomap::OcTreeNode* leaf, unsigned depth) const;

  static constexpr unsigned kShards = 64;
  struct Shard {
    std::mutex mutex;
    std::unordered_map<std::uint64_t, std::unique_ptr<Entry>> bricks;
  };

  const octomap::OcTree& map_;
  std::function<bool(const octomap::OcTreeNode*)> marked_;
  mutable std::array<Shard, kShards> shards_;
  // Names this instance in each thread's cache of bricks it looked up (ids are never reused, so a
  // slot a destroyed instance left behind never matches).
  const std::uint64_t id_;
};

// The bricks over one key box, looked up once: voxel reads in the box are then array reads. Keeps its
// scratch between boxes; one per check, not thread-safe.
class VoxelBox {
 public:
  explicit VoxelBox(const VoxelStates& states) : states_(states) {}

  // Covers the keys lo..hi (inclusive on every axis).
  void cover(const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi);

  // The byte of voxel (kx, ky, kz), which must lie in the covered box.
  std::uint8_t at(unsigned kx, unsigned ky, unsigned kz) const {
    return brickOf(kx, ky, kz)[VoxelStates::indexInBrick(kx, ky, kz)];
  }
  // The bytes of the brick holding voxel (kx, ky, kz), which must lie in the covered box; the voxel's
  // byte is at VoxelStates::indexInBrick(kx, ky, kz).
  const VoxelStates::Brick& brickOf(unsigned kx, unsigned ky, unsigned kz) const {
    constexpr unsigned b = VoxelStates::kBrickBits;
    return entry(kx >> b, ky >> b, kz >> b).voxels;
  }
  // Whether a voxel of brick (bx, by, bz) (keys >> 3), which must lie in the covered box, is marked.
  bool anyMarked(unsigned bx, unsigned by, unsigned bz) const { return entry(bx, by, bz).any_marked; }

 private:
  const VoxelStates::Entry& entry(unsigned bx, unsigned by, unsigned bz) const {
    const size_t i = ((static_cast<size_t>(bz - lo_[2]) * count_[1]) + (by - lo_[1])) * count_[0] + (bx - lo_[0]);
    return *bricks_[i];
  }

  const VoxelStates& states_;
  std::array<unsigned, 3> lo_{};     // first brick on each axis
  std::array<unsigned, 3> count_{};  // bricks on each axis
  std::vector<const VoxelStates::Entry*> bricks_;
};

}  // namespace aonav::planning::internal
