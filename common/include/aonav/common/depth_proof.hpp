// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/image.hpp"

namespace aonav {

/// The depth proof of an occupancy map (opt-in, map.depth_proof): what the depth views a map was
/// built from prove free *inside* its occupied voxels, at an eighth of a voxel.
///
/// A voxel is occupied when a return fell in it, yet most of it is often empty: a wall's face a
/// centimetre inside, a table's edge in one corner. Each occupied voxel is split into 8 x 8 x 8
/// sub-cells. A sub-cell is proven free when
///  - no return of any view lies in it: the sub-cells of every return's box (the map builder's: the
///    return grown by the depth noise; with the sub-voxel evidence on, the evidence's box) are
///    marked, for good, and a return without a box (a point cloud's) marks its whole voxel; and
///  - some kept view saw through the whole sub-cell (or a larger cell holding it) with its rays no
///    farther apart there than `max_spacing` (z / f at the cell's farthest depth): the cell lies in
///    front of the camera and inside its image, every pixel centre around its projected rectangle
///    (every ray through the cell passes between them) holds a return within the map's range, and
///    the cell's farthest depth lies nearer than the nearest of those returns by the depth noise
///    plus a pixel's footprint at that depth (between neighbouring rays a surface comes no nearer
///    than that ahead of the nearest return: a right-angle corner, of two faces or three, pointing
///    at the camera between four rays rises at most that much).
/// The spacing is what makes the proof a proof: where the image of an object's part inside the cell
/// holds a disc sqrt(2) spacings across, it covers a pixel centre of the window, so the proving
/// view's own return spoils the proof. A part too thin for that (a wire, a sheet seen edge-on, the
/// tip of a sharp wedge) may pass between the rays and is not promised, whether another view
/// measured it or not: a return's mark holds the return and its noise, not the surface between
/// returns. The map builder sets `max_spacing` to a sub-cell (res / 8: parts about 9 mm across and
/// more are promised); views then prove cells up to f res / 8 deep along their axis (1.6 m at
/// 512 px and 90 degrees, 0.8 m at 256 px, 0.4 m at 128 px). As for any depth map (OctoMap clears a
/// voxel any ray crosses), nothing thinner is promised. The world is static, as for the map. Views are kept
/// while their depth images fit `max_bytes` (the oldest go first; what they proved while kept
/// stays proven; the marks and the per-voxel cache are not bounded by it); marked sub-cells are
/// never forgotten. A voxel is proven in only when a return of its own was recorded.
///
/// Keys are OctoMap's voxel keys at `resolution`: voxel k spans [(k - 2^15) r, (k - 2^15 + 1) r)
/// per axis. Sub-cells are numbered in Morton order (bit i of the 9-bit index: axis i % 3, level
/// i / 3 from the finest), so the 64 sub-cells of an octant are one word of a Mask.
///
/// One writer (the map builder, during an insertion); proven() may be called from several threads
/// at once between insertions.
class DepthProof {
 public:
  /// Bit i of word w: sub-cell 64 w + i.
  using Mask = std::array<std::uint64_t, 8>;
  static constexpr int kSide = 8;

  /// `max_range`: the map's sensor range (m); a return further along its ray proves nothing (the
  /// map only clears up to it). `max_spacing`: the farthest apart (m) a proving view's rays may
  /// pass through a cell. @throws InvalidArgument unless resolution > 0, noise >= 0,
  /// max_range > 0, max_bytes > 0 and max_spacing > 0.
  DepthProof(double resolution, double noise, double max_range, std::size_t max_bytes, double max_spacing);
  ~DepthProof();
  DepthProof(const DepthProof&) = delete;
  DepthProof& operator=(const DepthProof&) = delete;

  /// Keeps a depth view (planar z-depth, the camera's size) to prove with.
  void addView(const DepthImage& depth, const CameraModel& camera, const Eigen::Isometry3d& X_WC);
  /// Marks the sub-cells of one return's surface box [lo, hi] (W), returned in voxel `key`: every
  /// sub-cell the box meets (a box along a grazing face spans several voxels) up to kMaxReach
  /// voxels beyond the key's along each axis; a box reaching further (or not finite) marks the key's
  /// whole voxel as well, and the part beyond that reach is not marked (as the evidence's spill
  /// limit: a surface between two returns 0.8 m apart). A box of more than 65,536 sub-cells marks
  /// every voxel it reaches whole.
  void markSurface(const std::array<std::uint16_t, 3>& key, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);
  /// Marks a voxel whole (a return without a surface box).
  void markWhole(const std::array<std::uint16_t, 3>& key);
  /// Records returns in a voxel without marking any of its sub-cells: what a proof that lost its
  /// marks would hold (tests' positive controls build lying proofs with it; the map builder never
  /// calls it).
  void recordUnmarked(const std::array<std::uint16_t, 3>& key) { hits_[pack(key)].own = true; }
  /// Forgets everything (a new episode).
  void clear();

  /// The sub-cells of voxel `key` proven free (see above); none when no return was recorded in
  /// the voxel (an occupied voxel whose returns nobody recorded counts whole). Cached per voxel
  /// until the next write; thread-safe.
  Mask proven(const std::array<std::uint16_t, 3>& key) const;

  /// What views from anywhere could still prove of voxel `key`, an upper bound of proven() for
  /// any later views: every sub-cell no return marked; none when no return of the voxel itself
  /// was recorded (it counts whole, as in proven()). Never a proof: the executive uses it only to
  /// tell a candidate that returns block (marked sub-cells in the robot's volume) from one that no
  /// view has yet seen closely enough (safety.provisional).
  Mask provable(const std::array<std::uint16_t, 3>& key) const;

  /// The box (W) of a cell of voxel `key`: `level` 0 the voxel, 1 an octant, 2 and 3 finer; `index`
  /// the Morton index of the cell at that level (level * 3 bits).
  Eigen::AlignedBox3d cellBox(const std::array<std::uint16_t, 3>& key, int level, unsigned index) const;

  double resolution() const { return res_; }
  std::size_t views() const;
  std::size_t viewBytes() const;
  std::size_t markedVoxels() const;
  /// The sub-cells of voxel `key` marked by returns (all zero when none).
  Mask marked(const std::array<std::uint16_t, 3>& key) const;

  /// Voxels a surface box may reach beyond its own return's voxel.
  static constexpr int kMaxReach = 16;

 private:
  struct View;
  struct Entry {
    Mask mask{};
    std::uint64_t serial = 0;  // views with serials below this were tried
  };
  static std::uint64_t pack(const std::array<std::uint16_t, 3>& k) {
    return static_cast<std::uint64_t>(k[0]) | (static_cast<std::uint64_t>(k[1]) << 16) |
           (static_cast<std::uint64_t>(k[2]) << 32);
  }
  void prove(const std::array<std::uint16_t, 3>& key, const Mask& hits, std::uint64_t from_serial, Mask& mask) const;

  double res_;
  double max_spacing_;
  double noise_;
  double max_range_;
  std::size_t max_bytes_;
  std::size_t bytes_ = 0;
  std::uint64_t next_serial_ = 0;
  std::deque<std::shared_ptr<const View>> views_;
  struct Marks {
    Mask mask{};
    bool own = false;  // a return of the voxel itself was recorded (not only boxes reaching in)
  };
  std::unordered_map<std::uint64_t, Marks> hits_;
  // The voxel marked last (consecutive returns mostly share one); reset when hits_ may rehash.
  std::uint64_t last_key_ = 0;
  Mask* last_mask_ = nullptr;
  mutable std::mutex cache_mutex_;
  mutable std::unordered_map<std::uint64_t, Entry> cache_;
};

}  // namespace aonav
