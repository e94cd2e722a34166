// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/action.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/observation.hpp"

namespace aonav {

/// What an environment needs to begin an episode: where the robot starts, and the goals for one
/// that scores or shows them (a real robot may ignore both and start where it stands).
struct EpisodeStart {
  std::string episode_id;
  std::string scene_id;                ///< the episode's scene, as its file names it (may be empty)
  AgentPose start;                     ///< (W)
  std::vector<Eigen::Vector3d> goals;  ///< goal positions (W)
};

struct StepResult {
  Observation observation;
  bool collided = false;  ///< the move was shortened by an obstacle (in the simulator: Habitat's navmesh rule)
  bool done = false;      ///< STOP was called or the step limit was reached
};

/// The seam the executive talks to: the simulator (sim::SimEnvironment), a recorded-frame source,
/// a Habitat bridge or a real robot. It lives in common/ so that none of them links the simulator.
class Environment {
 public:
  virtual ~Environment() = default;
  /// Begins an episode and returns its first observation.
  virtual Observation reset(const EpisodeStart& episode) = 0;
  /// Executes one action; an environment whose episode has ended answers without a step.
  virtual StepResult step(Action action) = 0;
  virtual AgentPose pose() const = 0;
};

}  // namespace aonav
