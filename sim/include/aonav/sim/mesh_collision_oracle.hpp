// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>

#include "aonav/common/frames.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// The robot volume for ground-truth checks: a vertical cylinder from `bottom` to `top` above the
/// foot point (m), radius `radius` (m). Queries throw InvalidArgument unless radius >= 0 and
/// bottom <= top, all finite.
struct OracleRobot {
  double radius = 0.1;
  double bottom = 0.1;  ///< clearance: the floor the robot stands on never counts
  double top = 1.5;
};

/// Ground truth: the robot cylinder against the scene mesh itself, independent of any OctoMap and
/// sharing no geometry code with planning/ (the validator it judges).
///
/// Method. A triangle touches the cylinder standing at foot p iff the triangle clipped to the slab
/// z in [p.z + bottom, p.z + top] (a convex polygon, possibly empty) comes within `radius` of p
/// horizontally. A level segment (a.z == b.z) sweeps exactly the points within `radius`
/// horizontally of the 2D segment a -> b in that slab, so the same clip followed by the exact 2D
/// distance between the segment and the clipped polygon decides it with no sampling at all.
///
/// A segment that climbs or descends (a.z != b.z) is covered by dense poses along it, each tested
/// exactly as above with its own slab, and with the radius and the slab inflated just enough to
/// cover the volume swept between consecutive poses. With poses d apart horizontally and e apart
/// vertically, every point swept between poses i and i + 1 lies within sqrt(radius² + d²/4) of pose
/// i or i + 1 horizontally (the sagitta: about radius + d²/(8 radius)) and within e of that pose's
/// slab vertically. Poses are at most 5 mm apart horizontally (closer for radii under 6 mm, so that
/// the radius grows by at most 0.5 mm) and 0.5 mm vertically. So on such segments the oracle may
/// report a contact up to 0.71 mm outside the true swept volume, and never misses one.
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

  /// True when the robot standing at foot point p (W, m) touches the mesh. Exact.
  /// @throws InvalidArgument for a bad robot (see OracleRobot) or a non-finite point; likewise
  /// sweepCollides and pathCollides.
  bool collidesAt(const Eigen::Vector3d& p, const OracleRobot& robot) const;
  /// True when the robot translated straight from foot point a to b (W, m) touches the mesh: exact
  /// for level segments, dense poses as described above otherwise.
  bool sweepCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const OracleRobot& robot) const;
  /// True when any segment of the path collides (for a single point: collidesAt). Empty: false.
  bool pathCollides(const Path3& path, const OracleRobot& robot) const;

  /// Floor support: walking from foot point a to b (W, m) in equal steps of at most 1 cm (a and b
  /// included), the first foot point p where no triangle intersects the disc prism {horizontal
  /// distance to p <= radius, z in [p.z - band, p.z + band]}, i.e. no mesh surface lies under the
  /// robot's footprint; nullopt when every step is supported. Exact per step.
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
