// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>

#include "aonav/common/frames.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// The robot volume for ground-truth checks: a vertical cylinder of radius `radius` (m) from
/// `bottom` to `top` (m) above the mesh floor it stands on, which is searched within `floor_band`
/// (m) of each foot point's height (see MeshCollisionOracle). Queries throw InvalidArgument unless
/// radius >= 0, bottom <= top and floor_band >= 0, all finite.
struct OracleRobot {
  double radius = 0.1;
  double bottom = 0.1;  ///< clearance: the floor the robot stands on never counts
  double top = 1.5;
  double floor_band = 0.2;  ///< Habitat's max climb: how far from a foot point's z its floor may be
};

/// Ground truth: the robot cylinder against the scene mesh itself, independent of any OctoMap and
/// sharing no geometry code and no input assumption with planning/ (the validator it judges).
///
/// Floor. The body stands on the mesh, not at the height a path gives its foot points: the floor
/// under a foot point (x, y, z) is the highest point where the vertical line through (x, y) meets
/// a triangle with height in [z - floor_band, z + floor_band], by exact line/triangle intersection,
/// watertight on shared edges. Triangles seen edge-on from above (projected area under 1e-6 of
/// their squared size: vertical walls, needles) hold no floor. Where there is no floor, the foot
/// point's own z stands in (such a point is unsupported, see firstUnsupported). The body at that
/// foot is the slab z in [floor + bottom, floor + top].
///
/// Contact. A triangle touches the body standing at a foot iff the triangle clipped to its slab
/// (a convex polygon, possibly empty) comes within `radius` of the foot horizontally.
///
/// Sweeps. A segment a -> b (foot height going linearly from a.z to b.z) is judged in pieces of at
/// most 0.5 m. Along a piece the floor is computed exactly as a function of the position: the
/// stretches where the foot line runs over each triangle within the band (clipped with the same
/// edge functions), the floor being the highest of them (or, over none, the foot height). When
/// that floor is one constant height all along the piece, the body sweeps exactly the points
/// within `radius` horizontally of the 2D segment in one slab, and the same clip followed by the
/// exact 2D distance between the segment and the clipped polygon decides it, with no sampling.
///
/// Otherwise the piece is judged by dense poses: at most 5 mm apart horizontally (closer for radii
/// under 6 mm, so that the radius grows by at most 0.5 mm), at every place where a floor stretch
/// starts or ends (a step, a hole's edge), and closer where the floor, or without floor the foot
/// height, changes by more than 0.5 mm between two poses (an interval is split in up to 16 equal
/// parts). Each pose is tested exactly as above, with the radius and the slab inflated just enough
/// to cover the volume swept between it and its neighbours: with poses d apart, every point swept
/// between poses i and i + 1 lies within sqrt(radius² + d²/4) of pose i or i + 1 horizontally (the
/// sagitta: about radius + d²/(8 radius)), and the slab of pose i spans from bottom above the
/// lowest to top above the highest floor anywhere between poses i - 1 and i + 1 (between two
/// consecutive such places the floor is the highest of a fixed set of planes: its maximum lies at
/// an end, and its minimum is at least the highest of the planes' minima). So the oracle never
/// misses a contact of the body standing on that floor, and may report one up to 0.5 mm outside
/// the true swept volume horizontally and, vertically, by the floor's rise over one pose interval:
/// at most 0.5 mm where the floor is no steeper than 58 degrees (at a step the body counts at both
/// heights exactly at the step).
///
/// Touching counts as a collision (closed volumes).
///
/// A uniform 2D grid (0.4 m cells, coarser for scenes over about 400 m across) over the triangles'
/// bounding boxes, built once, limits each query to the triangles near it. Triangles with a
/// non-finite vertex are ignored. All queries are const and thread-safe.
class MeshCollisionOracle {
 public:
  /// Indexes `mesh` (copied; the mesh need not outlive the oracle).
  /// @throws InvalidArgument when mesh.validate() fails.
  explicit MeshCollisionOracle(const TriangleMesh& mesh);
  ~MeshCollisionOracle();
  MeshCollisionOracle(const MeshCollisionOracle&) = delete;
  MeshCollisionOracle& operator=(const MeshCollisionOracle&) = delete;

  /// True when the robot standing on the floor under foot point p (W, m) touches the mesh. Exact.
  /// @throws InvalidArgument for a bad robot (see OracleRobot) or a non-finite point; likewise
  /// sweepCollides and pathCollides.
  bool collidesAt(const Eigen::Vector3d& p, const OracleRobot& robot) const;
  /// The height of the mesh floor under foot point p (the highest surface on the vertical line
  /// through p within `band` of p.z, as the body stands on), or nullopt where there is none.
  /// @throws InvalidArgument for a non-finite p or band < 0.
  std::optional<double> floorHeight(const Eigen::Vector3d& p, double band) const;
  /// True when the robot walking straight from foot point a to b (W, m) on the mesh floor touches
  /// the mesh: exact where the floor is level, dense poses as described above otherwise.
  bool sweepCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const OracleRobot& robot) const;
  /// True when any segment of the path collides (for a single point: collidesAt). Empty: false.
  bool pathCollides(const Path3& path, const OracleRobot& robot) const;

  /// Floor support, Habitat's navmesh erosion: the footprint's centre must keep `radius`
  /// (horizontally) from any gap in the floor. Walking from foot point a to b (W, m) in equal steps
  /// of at most 1 cm (a and b included), returns the first foot point p that is unsupported, or
  /// nullopt. p is supported when the mesh has a floor under it (the highest surface on the
  /// vertical line through p within `band` of p.z, as above) and every sample of the disc of radius
  /// `radius` around p has mesh surface under it within `band` of that floor's height. Samples: the
  /// centre, rings every <= 1 cm in radius out to `radius`, and points <= 1 cm apart along each
  /// ring; each is an exact vertical-line/triangle test. So every point of the footprint lies
  /// within 8 mm of a sample, and a gap is missed only when it falls between samples: a slit
  /// narrower than 1 cm, or a hole holding no disc of 8 mm radius inside the footprint.
  /// @throws InvalidArgument unless radius >= 0 and band >= 0, finite, and a, b finite.
  std::optional<Eigen::Vector3d> firstUnsupported(const Eigen::Vector3d& a,
                                                  const Eigen::Vector3d& b, double radius,
                                                  double band) const;
  /// The first unsupported foot point over the path's segments in order (a single point is
  /// checked alone), or nullopt.
  std::optional<Eigen::Vector3d> pathFirstUnsupported(const Path3& path, double radius,
                                                      double band) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aonav::sim
