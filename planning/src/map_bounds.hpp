// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <mutex>
#include <string>

#include <Eigen/Core>
#include <octomap/OcTree.h>

namespace aonav::planning::internal {

// Which points a map can judge: finite ones within the map's bounding box grown by kMapMargin and
// within OctoMap's addressable volume. The exact bounding box (OcTree::getMetricMin/Max on a const
// tree visit every leaf, milliseconds on a room's map, and a validator is built per decision) is
// computed only for a point outside a box found in six descents; thread-safe.
class MapBounds {
 public:
  // Keeps a reference to `map`, which must outlive this.
  explicit MapBounds(const octomap::OcTree& map);

  // Refuses (InvalidArgument naming `field`) a point that is not finite or lies outside the map's
  // bounds grown by kMapMargin.
  void requireCheckable(const Eigen::Vector3d& p, const std::string& field) const;

 private:
  // The box grown by kMapMargin, within the addressable limit (OctoMap addresses 2^16 voxels per
  // axis around the origin).
  void grow(const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi, Eigen::Vector3d& out_lo,
            Eigen::Vector3d& out_hi) const;

  const octomap::OcTree& map_;
  // A box inside the map's bounding box, grown by kMapMargin, within the addressable volume: a point
  // in it is checkable without the exact bounds.
  Eigen::Vector3d inner_lo_;
  Eigen::Vector3d inner_hi_;
  // The map's bounding box grown by kMapMargin, within the addressable volume; computed on first need.
  mutable std::once_flag bounds_once_;
  mutable Eigen::Vector3d lo_;
  mutable Eigen::Vector3d hi_;
};

}  // namespace aonav::planning::internal
