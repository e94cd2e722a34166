// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <stdexcept>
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
  /// The observation after the step. With images_deferred it holds the pose, the step and every
  /// camera's direction, intrinsics and pose (X_WC), but no image: Environment::observe() gives them.
  Observation observation;
  bool images_deferred = false;  ///< the images are left out (Environment::stepDeferred)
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

  /// Executes one action as step() does, for a caller that may never read the new observation's
  /// images (the executive reads those of a TURN followed by another action never). An environment
  /// that renders them on demand (the simulator) leaves them out (StepResult::images_deferred) and
  /// gives them with observe() until its next step. The default is step(action), images included:
  /// an environment that does not opt in (a robot, a bridge, recorded frames) works as before.
  virtual StepResult stepDeferred(Action action) { return step(action); }
  /// The observation at the pose the robot stands at now, images included; after stepDeferred, the
  /// one its result's images were left out of (the same step and pose). Called only after a
  /// stepDeferred that deferred them.
  /// @throws std::logic_error by default: an environment that never defers is never asked.
  virtual Observation observe() {
    throw std::logic_error("Environment::observe: this environment never defers its images (stepDeferred is step)");
  }
};

}  // namespace aonav
