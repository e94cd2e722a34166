// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <cstdint>
#include <unordered_map>

#include <Eigen/Core>

namespace aonav {

/// Sub-voxel evidence of an occupancy map: for each voxel that depth returns fell in, the
/// axis-aligned box (W, m) that holds every return of the voxel grown by what the map assumes of
/// the sensor (the spacing of neighbouring rays at that depth and the depth noise), clipped to the
/// voxel. A surface the map holds in an occupied voxel lies inside the voxel's box, so a validator
/// may check the robot against the box instead of the whole voxel; a voxel without evidence (a
/// loaded map, a point cloud's return) is the whole voxel. Keys are OctoMap's (x, y, z) voxel keys.
///
/// The perception map builder writes it during an insertion; readers must not run then (the same
/// single-writer rule as the map's).
class SubVoxelEvidence {
 public:
  struct Box {
    Eigen::Vector3f lo;
    Eigen::Vector3f hi;
    /// No view has given a whole account of the voxel: every view with returns in it had some of
    /// them on its image's border, beside a pixel without a return, or beside a nearer surface
    /// across a jump or a bend (what that surface hides in the voxel is unseen), or a box reaching
    /// past the spill limit (one that bounds nothing), and boxes reaching in from returns in
    /// neighbouring voxels vouch for nothing. The surface may go on out of view, so the rest of the
    /// voxel counts as the unknown-space policy counts unobserved space (an obstacle unless the
    /// policy allows unobserved space there). A view with returns in the voxel, none partial, bounds
    /// the voxel's surface as far as it can see; the box stays the union of every view's boxes, so
    /// what any view measured stays in it.
    bool partial = false;
  };

  /// Grows the voxel's box to hold [lo, hi] (the first call sets it); partial sticks. (Evidence
  /// from elsewhere than depth views; views' accounts join with join().)
  void add(std::uint16_t kx, std::uint16_t ky, std::uint16_t kz, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
           bool partial) {
    const auto [it, inserted] = boxes_.try_emplace(pack(kx, ky, kz), Box{lo, hi, partial});
    if (!inserted) {
      it->second.lo = it->second.lo.cwiseMin(lo);
      it->second.hi = it->second.hi.cwiseMax(hi);
      it->second.partial = it->second.partial || partial;
    }
  }
  /// Joins one view's account of a voxel: `box` holds everything the view's returns put in it,
  /// `box.partial` if any of them was partial, `own` if some of them lay in the voxel (not only
  /// boxes reaching in from returns in neighbouring voxels). The voxel's box grows to hold it; the
  /// voxel stays partial unless the account is whole (own and not partial). Independent of the order
  /// in which accounts arrive.
  void join(std::uint16_t kx, std::uint16_t ky, std::uint16_t kz, const Box& box, bool own) {
    const bool whole = own && !box.partial;
    const auto [it, inserted] = boxes_.try_emplace(pack(kx, ky, kz), Box{box.lo, box.hi, !whole});
    if (inserted) return;
    Box& e = it->second;
    e.lo = e.lo.cwiseMin(box.lo);
    e.hi = e.hi.cwiseMax(box.hi);
    e.partial = e.partial && !whole;
  }
  /// The voxel's box, or nullptr when it has none (then the whole voxel counts).
  const Box* find(std::uint16_t kx, std::uint16_t ky, std::uint16_t kz) const {
    const auto it = boxes_.find(pack(kx, ky, kz));
    return it == boxes_.end() ? nullptr : &it->second;
  }
  size_t size() const { return boxes_.size(); }
  void clear() { boxes_.clear(); }
  void reserve(size_t n) { boxes_.reserve(n); }

 private:
  static std::uint64_t pack(std::uint16_t kx, std::uint16_t ky, std::uint16_t kz) {
    return static_cast<std::uint64_t>(kx) | (static_cast<std::uint64_t>(ky) << 16) | (static_cast<std::uint64_t>(kz) << 32);
  }
  std::unordered_map<std::uint64_t, Box> boxes_;
};

}  // namespace aonav
