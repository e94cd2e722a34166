// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <random>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// Recast parameters; the defaults are Habitat-sim's NavMeshSettings for the VLN-CE agent except
/// the finer cell height.
struct NavMeshParams {
  double agent_radius = 0.1;         ///< (m), in (0, 2]
  double agent_height = 1.5;         ///< (m), in (0, 5]
  double agent_max_climb = 0.2;      ///< (m), in [0, 2]
  double agent_max_slope_deg = 45.0; ///< (deg), in [0, 90)
  double cell_size = 0.05;           ///< voxel width (m), in [0.01, 1]
  double cell_height = 0.05;         ///< voxel height (m), in [0.01, 1]; Habitat uses 0.2, which
                                     ///< puts the agent up to 0.2 m off the true floor
  double region_min_size = 20;       ///< cells (side of the smallest region kept)
  double region_merge_size = 20;
  double edge_max_len = 12;          ///< (m)
  double edge_max_error = 1.3;       ///< (cells)
  double detail_sample_dist = 6;     ///< (cells)
  double detail_sample_max_error = 1;///< (cell heights)

  /// @throws InvalidArgument naming the bad field ("navmesh.<field>").
  void validate() const;
};

/// The result of one attempted move.
struct MoveResult {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< where the agent ends (on the navmesh)
  bool collided = false;  ///< Habitat's rule: the navmesh shortened the move
};

/// A Recast navmesh of a scene with Detour queries, in W (z up). Recast works y up internally;
/// the conversion happens here only.
///
/// Queries share Detour's node pool and are serialised by an internal mutex.
class NavMesh {
 public:
  /// Builds the navmesh. @throws InvalidArgument when the scene yields no walkable polygons.
  NavMesh(const TriangleMesh& mesh, const NavMeshParams& params);
  ~NavMesh();
  NavMesh(const NavMesh&) = delete;
  NavMesh& operator=(const NavMesh&) = delete;

  const NavMeshParams& params() const { return params_; }
  size_t polygonCount() const;

  /// The nearest navmesh point within `radius` (m) horizontally and 1 m vertically, or nullopt.
  std::optional<Eigen::Vector3d> snap(const Eigen::Vector3d& p, double radius = 0.5) const;
  /// True when p lies on the navmesh (within `tolerance` m).
  bool isNavigable(const Eigen::Vector3d& p, double tolerance = 0.1) const;
  /// Geodesic distance (m) along the navmesh; +inf when b cannot be reached from a.
  double geodesicDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  /// Shortest path corners from a to b (both snapped), or nullopt when unreachable.
  std::optional<Path3> shortestPath(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  /// A uniformly random navigable point (area-weighted, Detour's findRandomPoint) on the largest
  /// connected island, so never on a table top, a bed or the roof.
  Eigen::Vector3d randomPoint(std::mt19937& rng) const;
  /// Moves from `from` towards `to` along the navmesh. With sliding (Habitat's default) the
  /// agent slides along walls; without, it stops at the contact point. `collided` follows
  /// Habitat: |after - from|^2 + 1e-5 < |to - from|^2 (horizontal displacements).
  MoveResult tryStep(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                     bool allow_sliding = true) const;

 private:
  struct Impl;
  NavMeshParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aonav::sim
