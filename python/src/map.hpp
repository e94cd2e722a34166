// SPDX-License-Identifier: Apache-2.0
// The Python-side owner of the occupancy map, shared by the binding files that take a map.
#pragma once

#include <memory>
#include <mutex>
#include <utility>

#include <pybind11/pybind11.h>

#include "aonav/perception/occupancy_map_builder.hpp"

namespace aonav::python {

namespace py = pybind11;

/// An OccupancyMapBuilder and the mutex that serialises the calls Python threads make on it
/// without the GIL.
struct OccupancyMap {
  std::unique_ptr<perception::OccupancyMapBuilder> builder;
  mutable std::mutex mutex;
  /// A deep copy of the map, for validators.
  std::shared_ptr<const octomap::OcTree> snapshot() const;
  /// A deep copy of the map and of its sub-voxel evidence (null when it keeps none), taken together.
  std::pair<std::shared_ptr<const octomap::OcTree>, std::shared_ptr<const SubVoxelEvidence>> snapshotWithEvidence() const;
};

}  // namespace aonav::python
