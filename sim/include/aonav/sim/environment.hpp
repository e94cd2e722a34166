// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>

#include "aonav/common/action.hpp"
#include "aonav/common/agent_params.hpp"
#include "aonav/common/environment.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/metrics.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {

// The environment seam is common's (aonav::Environment), so that a robot or a bridge implements
// it without linking the simulator; the simulator's is SimEnvironment below.
using aonav::Environment;
using aonav::StepResult;

/// The start of an episode as an Environment takes it.
EpisodeStart episodeStart(const Episode& episode);

/// Parameters of the simulated agent and its cameras: common's, so that the runtime's
/// configuration holds them without the simulator.
using SimParams = aonav::AgentParams;

/// The cameras of an observation from an agent pose, without images: the four views' and (with
/// params.floor_cameras) the four floor cameras' direction, intrinsics and pose, as
/// renderObservation places them.
Observation observationCameras(const AgentPose& agent, const SimParams& params);

/// Observations of a scene from an agent pose: the four views (front, left, back, right) and, with
/// params.floor_cameras, the four floor cameras as map_views (depth only).
Observation renderObservation(const Scene& scene, const AgentPose& agent, const SimParams& params);

/// The in-process VLN-CE environment: Embree views, navmesh motion with sliding and Habitat's
/// collision rule. It records the trajectory for metrics. It defers images on request: stepDeferred
/// moves the agent and returns the cameras only, and observe() renders the views of the pose it
/// stands at (so a TURN's views that nothing reads are never ray-cast). Not thread-safe (one agent).
class SimEnvironment final : public Environment {
 public:
  SimEnvironment(std::shared_ptr<const Scene> scene, const SimParams& params);

  /// Places the agent at the episode's start (snapped to the navmesh).
  /// @throws InvalidArgument when the start is not near the navmesh.
  Observation reset(const EpisodeStart& episode) override;
  Observation reset(const Episode& episode) { return reset(episodeStart(episode)); }
  StepResult step(Action action) override;
  StepResult stepDeferred(Action action) override;
  Observation observe() override;
  AgentPose pose() const override { return pose_; }

  const Trajectory& trajectory() const { return trajectory_; }
  const Scene& scene() const { return *scene_; }
  const SimParams& params() const { return params_; }

 private:
  std::shared_ptr<const Scene> scene_;
  SimParams params_;
  AgentPose pose_;
  Trajectory trajectory_;
  bool done_ = false;
};

}  // namespace aonav::sim
