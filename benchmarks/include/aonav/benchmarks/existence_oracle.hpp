// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>

#include <Eigen/Geometry>

#include "aonav/common/frames.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::benchmarks {

struct ExistenceOracleParams {
  double cell = 0.1;          ///< lattice spacing (m), in [0.01, 1]; the robot disc is 0.1 m in radius
  double search_margin = 1.5; ///< the searched box: the span's bounding box grown by this (m), in [0, 20]
  /// @throws InvalidArgument naming the bad field ("oracle.<field>").
  void validate() const;
};

/// Decides "a path exists" for a repair benchmark, by grid search with the validator's own moves.
///
/// The robot's foot point moves on a square lattice of spacing `cell` anchored at the span's start
/// `a`, at `a`'s height (one floor), inside the span's bounding box grown by `search_margin` (the box
/// the repairer plans in, RepairParams::search_margin). A lattice node is reachable when the robot
/// disc stands free there and the straight sweep from a reachable 8-neighbour is free, both as
/// `validator` judges them (its robot, unknown-space policy, viewpoint and floor check). Breadth-first
/// search from `a`; the end `b` is reached from any reachable node within `cell` of it by one more
/// free sweep. A found path is therefore a path the same validator accepts: "exists" is sound.
/// "Does not exist" is not a proof: a passage the lattice does not resolve (narrower than the disc
/// plus about one cell, or only off the lattice) is missed. The span's ends must be free points.
///
/// Thread-safe if the validator is; costs up to one isPointFree and 8 isSegmentFree calls per node.
class GridExistenceOracle {
 public:
  /// Borrows `validator`, which must outlive this object. @throws InvalidArgument for bad params.
  GridExistenceOracle(const planning::PathValidator& validator, const ExistenceOracleParams& params);

  /// A free path a -> b (foot points, a first, b last) or nullopt when the search finds none.
  std::optional<Path3> findPath(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  bool pathExists(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const { return findPath(a, b).has_value(); }

 private:
  const planning::PathValidator& validator_;
  ExistenceOracleParams params_;
};

}  // namespace aonav::benchmarks
