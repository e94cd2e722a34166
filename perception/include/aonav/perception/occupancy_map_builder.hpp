// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/depth_proof.hpp"
#include "aonav/common/subvoxel_evidence.hpp"
#include "aonav/perception/depth_view.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::perception {

/// Parameters of the occupancy map (OctoMap's sensor model) and of depth insertion.
struct OccupancyMapParams {
  double resolution = 0.05;          ///< voxel edge (m), in [0.005, 5]
  double prob_hit = 0.7;             ///< P(occupied | hit), in (0.5, 1)
  double prob_miss = 0.4;            ///< P(occupied | ray passes), in (0, 0.5)
  double clamping_min = 0.1192;      ///< lower probability clamp, in (0, occupancy_threshold)
  double clamping_max = 0.971;       ///< upper probability clamp, in (occupancy_threshold, 1)
  double occupancy_threshold = 0.5;  ///< occupied at p >= this, in (0, 1)
  double max_range = 10.0;           ///< sensor range along the ray (m), > 0; beyond it only clears
  double min_range = 0.0;            ///< closer returns are ignored (m), in [0, max_range)
  ZeroDepth zero_depth = ZeroDepth::kInvalid;  ///< meaning of a depth of exactly 0
  int threads = 2;                   ///< threads for ray traversal, in [1, 64]
  /// Keep sub-voxel evidence (SubVoxelEvidence) of depth views: per voxel, the box of the surface
  /// its returns stand for, clipped to the voxel, so that the validator checks the robot against
  /// the surface the views measured rather than against the whole voxel. A return at pixel (u, v)
  /// stands for the surface up to halfway to each neighbour's return on the same surface (and to
  /// the centre of each pixel cell between such returns: the bilinear surface between returns lies
  /// in the box of those points); where the three pixels are not on one plane (a crease, a convex
  /// corner bulging beyond the chord), up to that neighbour's ray at the return's depth; across a
  /// depth jump (an occlusion edge: the returns' inverse depths differ by more than a plane passing
  /// 0.25 m from the camera allows, or 2 cm when the three returns lie on one plane) only up to
  /// that neighbour's ray, and beside a nearer surface the box is partial (what the occluder hides
  /// in the voxel is unseen). Beside a pixel without a return or on an image's border the box is
  /// partial (the surface goes on out of view): it stands for its voxel only where unobserved space
  /// is allowed. A voxel's box is the union of every view's; it is partial until a view with
  /// returns in it, none partial there, has seen it (SubVoxelEvidence::Box::partial). The part of
  /// the voxels behind the surface, hidden from the camera, is taken in (the box swept along the
  /// ray to the far faces of the voxels it touches). Then grown by `evidence_noise`. Nothing thinner
  /// than the rays' spacing is promised (as for any depth map). Off by default: 4-5x the map
  /// update's time (`aonav bench`); with 512-px floor cameras it cut false alarms 10.6 -> 8.3 % and
  /// 12.6 -> 12.4 % on two apartments (README, The price of safety).
  bool subvoxel_evidence = false;
  /// The depth noise the boxes assume (m), in [0, resolution]: 5 mm suits simulated depth (exact
  /// up to millimetre quantisation); set a real sensor's own (often 1-3 cm at 1-2 m).
  double evidence_noise = 0.005;
  /// Keep the depth proof (DepthProof): the validator then proves free the parts of occupied voxels
  /// that some kept view saw through with its rays no farther apart there than a sub-cell, in
  /// eighths of a voxel (6.25 mm sub-cells at 5 cm), where no return (grown by `evidence_noise`;
  /// with `subvoxel_evidence` on as well, the evidence's boxes) lies. Assumes `evidence_noise` of
  /// depth noise and, between neighbouring rays, no surface nearer than a pixel's footprint ahead
  /// of the nearest return; returns beyond `max_range` prove nothing; objects whose part in a cell
  /// is too thin to cover a pixel centre of the proving view are not promised (DepthProof). Off by
  /// default (opt-in: it costs the kept views, the marks in every insertion and the proof of each
  /// occupied voxel a swept volume meets; it proves only from near, dense views such as 512-px floor
  /// cameras; README, The price of safety).
  bool depth_proof = false;
  /// The depth images the proof keeps (MiB), in [1, 65536]; the oldest views go first (a voxel
  /// then proves less, never more). 4 x 256^2 + 4 x 128^2 views take 1.3 MiB a step.
  double depth_proof_mb = 256.0;

  /// @throws InvalidArgument naming the bad field ("map.<field>").
  void validate() const;
};

/// What one insertion did.
struct InsertStats {
  DepthStats depth;              ///< per-pixel classification (zero for point-cloud inserts)
  size_t rays = 0;               ///< rays traced after de-duplicating endpoint voxels
  size_t occupied_updates = 0;   ///< voxels updated as occupied
  size_t free_updates = 0;       ///< voxels updated as free
  size_t skipped_clamped = 0;    ///< updates skipped because the voxel was already clamped
  double seconds = 0.0;          ///< wall time of the insertion
};

/// Builds an OctoMap (octomap::OcTree) from depth views.
///
/// Semantics equal OctoMap's `insertPointCloud(cloud, origin, max_range, lazy_eval=false,
/// discretize=true)`: endpoints are de-duplicated per voxel, rays run from the sensor origin to
/// the endpoint voxel's centre, each voxel is updated at most once per insertion and occupied beats
/// free; beyond max range only clears. The voxels are OctoMap's, not an approximation: rays are
/// walked with the arithmetic of OctoMap's computeRayKeys (float origin and direction, its stop
/// when rounding makes a ray pass beside its end voxel) and the range test is OctoMap's, so the
/// same points give the same occupied and the same free voxels at any thread count (tests compare
/// against OctoMap itself on generated rooms, along a route and on real SUN3D frames).
///
/// Unlike it, all views that share a sensor origin (the four views of one step) are merged into
/// one update; returns are gathered per view (on several threads) with the key conversion inlined
/// and a return in the same voxel as its row neighbour recorded once; rays are traversed into a
/// dense scratch grid (on several threads) instead of hash sets; and the tree is updated brick by
/// brick (8^3 voxels, a subtree three levels above the leaves) in Morton order along a path from
/// the root kept between bricks, each node finished (pruned, or its occupancy updated) once when
/// it is left, skipping pruned blocks that are already clamped. No update list for the whole
/// insertion is built, and scratch buffers are kept between insertions. The tree is always
/// consistent after an insertion: no `updateInnerOccupancy()` is needed before collision checking.
///
/// Not thread-safe: one writer; readers must not run during an insertion.
class OccupancyMapBuilder {
 public:
  explicit OccupancyMapBuilder(const OccupancyMapParams& params);
  /// Continues an existing map (e.g. read from a .bt file); the sensor model of `params` is
  /// applied to it.
  OccupancyMapBuilder(const OccupancyMapParams& params, std::shared_ptr<octomap::OcTree> tree);
  ~OccupancyMapBuilder();
  OccupancyMapBuilder(const OccupancyMapBuilder&) = delete;
  OccupancyMapBuilder& operator=(const OccupancyMapBuilder&) = delete;

  /// Inserts views; views with the same camera origin are merged into one update.
  /// @throws InvalidArgument for a malformed view, naming "views[i]".
  InsertStats insertViews(const std::vector<DepthView>& views);

  /// Inserts a point cloud (W, m) seen from `origin_W`, as OctoMap's discretized insert does.
  InsertStats insertPointCloud(const std::vector<Eigen::Vector3f>& points_W,
                               const Eigen::Vector3d& origin_W);

  /// Footprint clearing (as Nav2's): the robot stands in the vertical cylinder (axis through
  /// `foot_W`, `radius`, heights [z_lo, z_hi] above the foot point), so an occupied voxel that lies
  /// wholly inside it is a spurious return and is lowered to just below the occupancy threshold
  /// (never below the clamping minimum): free now, occupied again after one fresh hit. Wholly
  /// inside means the voxel's whole horizontal square, all four corners, within `radius` of the
  /// axis (distance <= radius) and its whole height range within [foot.z + z_lo, foot.z + z_hi];
  /// the voxel's extent is OctoMap's key cell, [(k - 2^15) * resolution, (k - 2^15 + 1) *
  /// resolution) per axis. A voxel that only reaches into the cylinder (a wall or a table leg
  /// beside the robot, even one whose centre is inside) is untouched: clearing never frees space
  /// outside the robot, and a spurious return in a voxel straddling its boundary stays (fail
  /// closed). Free voxels keep their value and no node is created: unknown space stays unknown. Pruned blocks are split where needed; inner occupancy
  /// is updated and the tree pruned as after an insertion, so the tree stays consistent. Returns
  /// how many voxels it lowered.
  /// @throws InvalidArgument unless radius > 0 and z_hi > z_lo, and for a non-finite foot point
  /// or height.
  size_t clearCylinder(const Eigen::Vector3d& foot_W, double radius, double z_lo, double z_hi);

  /// Empties the map (a new episode) but keeps the scratch buffers, so the next insertion
  /// allocates nothing but tree nodes.
  void clear();

  const OccupancyMapParams& params() const { return params_; }
  /// The live map. Valid until the builder is destroyed; do not read it during an insertion.
  const octomap::OcTree& tree() const { return *tree_; }
  /// The live map, shared (same lifetime rule as tree()).
  std::shared_ptr<const octomap::OcTree> shared() const { return tree_; }
  /// A deep copy, safe to hand to another thread while insertion continues.
  std::shared_ptr<const octomap::OcTree> snapshot() const;
  /// The live map's sub-voxel evidence (same lifetime and reading rule as shared()), or null when
  /// params().subvoxel_evidence is off or the builder continues a map it did not build (whose
  /// earlier returns are unknown: its voxels count whole). Returns inserted as a point cloud leave
  /// their voxel whole.
  std::shared_ptr<const SubVoxelEvidence> evidence() const { return evidence_; }
  /// The live map's depth proof (same lifetime and reading rule as shared()), or null when
  /// params().depth_proof is off or the builder continues a map it did not build. Returns inserted
  /// as a point cloud mark their voxel whole (nothing is proven in it).
  std::shared_ptr<const DepthProof> proof() const { return proof_; }

 private:
  class Impl;
  OccupancyMapParams params_;
  std::shared_ptr<octomap::OcTree> tree_;
  std::shared_ptr<SubVoxelEvidence> evidence_;
  std::shared_ptr<DepthProof> proof_;
  std::unique_ptr<Impl> impl_;
};

/// Applies the sensor model of `params` (probabilities, clamping, threshold) to a tree.
void applySensorModel(const OccupancyMapParams& params, octomap::OcTree& tree);

}  // namespace aonav::perception
