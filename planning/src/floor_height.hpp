// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "aonav/planning/path_validator.hpp"
#include "voxel_states.hpp"

namespace aonav::planning::internal {

// The heights the robot's foot may have at a foot point: from `lo` to `hi` (m, W). See stand().
struct FootRange {
  double lo;
  double hi;
};

// Where the body stands: the observed floor under a foot point (ValidatorParams::floor_band).
// Keeps the answers of one check (samples a voxel apart ask about the same columns): one instance
// per check, not thread-safe.
class FloorHeight {
 public:
  FloorHeight(const octomap::OcTree& map, const VoxelStates& states, const ValidatorParams& params)
      : map_(map), params_(params), res_(map.getResolution()), voxels_(states) {}

  // The foot's height standing on the observed floor: p.z when it lies within the floor's span
  // (see floorSpan), else the nearest height of the span; nullopt without observed floor.
  std::optional<double> top(const Eigen::Vector3d& p) const;

  // The heights the foot at p may have. The floor under it is looked for in its column and the
  // eight around it (a voxel column on a step's edge holds the step's whole riser, hiding the lower
  // floor the foot may stand on; and samples a voxel apart along a sweep see every column the centre
  // crosses): each column's surface nearest the foot, and the highest surface of the nine within the
  // band (a step's top caught in a column). The floor may lie anywhere
  // in its voxel. When those surfaces lie within a voxel of each other (a level floor, a ramp), a
  // foot whose own z lies within their span is taken at its z: the map cannot tell it from the floor
  // there; a foot further off (a path given above or below the floor) is placed on the floor. Next
  // to a level change, the foot may stand at any height of the span. "Placed on the floor" covers
  // every height from 1 mm above the lowest surface voxel's bottom face (a voxel face exactly at the
  // lowest floor's clearance is not contact) to the highest face. Without observed floor in the
  // foot's column (the blind region under the robot's own pose), the point's own z.
  FootRange stand(const Eigen::Vector3d& p) const;

 private:
  // The observed floor's span under a foot point (see stand), and whether it is level (its surfaces
  // within a voxel of each other).
  struct FloorSpan {
    FootRange floor;
    bool level;
  };
  struct SpanKey {
    octomap::key_type x;
    octomap::key_type y;
    double z;
  };
  static constexpr size_t kSpanCacheSize = 48;

  std::optional<FloorSpan> floorSpan(const Eigen::Vector3d& p) const;

  const octomap::OcTree& map_;
  const ValidatorParams& params_;
  double res_;
  mutable std::vector<std::pair<SpanKey, std::optional<FloorSpan>>> span_cache_;
  mutable std::vector<std::uint8_t> span_cells_;
  mutable VoxelBox voxels_;
};

}  // namespace aonav::planning::internal
