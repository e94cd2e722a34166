// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// The robot volume for ground-truth checks: a vertical cylinder from `bottom` to `top` above the
/// foot point (m), radius `radius` (m).
struct OracleRobot {
  double radius = 0.1;
  double bottom = 0.1;  ///< clearance: the floor the robot stands on never counts
  double top = 1.5;
};

/// Ground truth: the robot cylinder against the scene mesh itself (FCL BVH of OBBRSS), at a pose
/// or swept along a segment, independent of any OctoMap. Thread-safe.
class MeshCollisionOracle {
 public:
  explicit MeshCollisionOracle(const TriangleMesh& mesh);
  ~MeshCollisionOracle();
  MeshCollisionOracle(const MeshCollisionOracle&) = delete;
  MeshCollisionOracle& operator=(const MeshCollisionOracle&) = delete;

  /// True when the robot standing at foot point p touches the mesh.
  bool collidesAt(const Eigen::Vector3d& p, const OracleRobot& robot) const;
  /// True when the robot swept from a to b (straight, exact box + end cylinders; climbing segments
  /// in pieces of at most 2 cm rise) touches the mesh.
  bool sweepCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const OracleRobot& robot) const;
  /// True when any segment of the path collides.
  bool pathCollides(const Path3& path, const OracleRobot& robot) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aonav::sim
