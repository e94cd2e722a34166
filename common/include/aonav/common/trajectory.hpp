// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <vector>

#include "aonav/common/frames.hpp"

namespace aonav {

/// What the agent did in one episode: recorded by the runtime from what its environment answered
/// (and by the simulator, whose sim::Trajectory this is), scored by sim's metrics.
struct Trajectory {
  Path3 positions;             ///< every position after reset and after each action, W
  bool called_stop = false;    ///< the episode ended with STOP
  int collisions = 0;          ///< forward moves the navmesh shortened (Habitat's rule)
  int steps = 0;               ///< low-level actions taken
  /// The actions (1-based) that collided, when recorded per step (predictions files); capSteps
  /// needs them to count the collisions of a cut trajectory.
  std::vector<int> collision_steps;
};

}  // namespace aonav
