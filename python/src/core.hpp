// SPDX-License-Identifier: Apache-2.0
// The Python-side owners of the safety layer's objects, shared by the module's translation units.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include <pybind11/pybind11.h>

#include "aonav/common/action.hpp"
#include "aonav/common/camera_model.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/execution_guard.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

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

struct PathValidator {
  std::shared_ptr<const planning::PathValidator> validator;
};

struct PathRepairer {
  std::shared_ptr<const planning::PathValidator> validator;  ///< kept alive for the repairer
  std::shared_ptr<planning::OmplPathRepairer> repairer;
};

py::dict segmentToDict(const planning::SegmentVerdict& s);
py::dict verdictToDict(const planning::PathVerdict& v);
py::dict repairToDict(const planning::RepairResult& r);
py::dict guardToDict(const planning::GuardResult& r);

/// An action from a Habitat id (0..3) or a name ("MOVE_FORWARD"). @throws ValueError.
Action actionFromPython(const py::handle& action);
/// "front" | "left" | "back" | "right". @throws ValueError.
ViewDirection viewFromName(const std::string& name);

}  // namespace aonav::python
