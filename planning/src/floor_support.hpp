// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "aonav/planning/path_validator.hpp"
#include "unknown_space.hpp"
#include "voxel_states.hpp"

namespace aonav::planning::internal {

enum class Floor { kSupported, kUnknown, kGap };

// The support rule (ValidatorParams::floor_band, Habitat's navmesh erosion): whether observed floor,
// or unobserved floor the policy allows, holds the robot's footprint at a foot point, and where along
// a segment that first fails. Reuses its scratch across the samples of one check: one instance per
// check, not thread-safe.
class FloorSupport {
 public:
  FloorSupport(const octomap::OcTree& map, const VoxelStates& states, const ValidatorParams& params,
               const UnknownSpacePolicy& unknown)
      : map_(map), params_(params), unknown_(unknown), res_(map.getResolution()), voxels_(states) {}

  // The floor under the robot's footprint at foot point p, Habitat's rule: the centre keeps at least
  // robot.radius from any floor gap or forbidden unobserved floor. Every voxel column whose square
  // comes nearer than radius + one voxel to p (a floor voxel may hold the floor's edge anywhere
  // inside it, so one voxel more) must hold floor: an occupied voxel wholly within the band that does
  // not hang over observed free space (overObservedFreeSpace), or an unobserved one there the
  // policy allows. A column with neither is a gap, unless an unobserved
  // voxel touching the band that the policy forbids is in it (then kUnknown). Any gap makes the
  // answer kGap, else any forbidden column kUnknown, else kSupported; the order the voxels are
  // looked at does not matter. The voxel states are read over the key box (and the stacks under it).
  Floor at(const Eigen::Vector3d& p) const;

  // Walks the floor from a to b at most every robot.radius / 2: the first t at which it fails
  // (within first_hit_tolerance) and how, or nullopt when supported all along.
  std::optional<std::pair<double, Floor>> firstFailure(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  // Scratch of at(), reused across the samples of one call.
  struct FloorBox {
    std::vector<std::uint8_t> column;
    std::vector<std::uint8_t> forbidden;
    std::vector<std::uint8_t> z_band;
    std::vector<double> cx;
    std::vector<double> cy;
    std::vector<float> cz;
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
  };

  bool overObservedFreeSpace(unsigned kx, unsigned ky, unsigned kz) const;

  // The centre of floor voxel (i, j, k) of box_ as OctoMap's float coordinates give it.
  Eigen::Vector3d floorVoxelCentre(unsigned i, unsigned j, unsigned k) const {
    return {static_cast<float>(box_.cx[i]), static_cast<float>(box_.cy[j]), box_.cz[k]};
  }

  const octomap::OcTree& map_;
  const ValidatorParams& params_;
  const UnknownSpacePolicy& unknown_;
  double res_;
  mutable FloorBox box_;
  mutable VoxelBox voxels_;  // over box_ and the stacks under it (overObservedFreeSpace)
};

}  // namespace aonav::planning::internal
