// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>

#include "aonav/common/action.hpp"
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

/// Parameters of the simulated agent and its cameras (VLN-CE / AO-Planner defaults).
struct SimParams {
  int view_size = 256;                  ///< square views (px), in [16, 2048]; AO-Planner uses 512
  double hfov = kPi / 2;                ///< (rad), in (0, pi)
  double camera_height = 1.25;          ///< above the foot point (m), in (0, 3]
  double forward_step = 0.25;           ///< (m), in (0, 2]
  double turn_angle = 15.0 * kPi / 180; ///< (rad), in (0, pi/2]
  bool allow_sliding = true;            ///< Habitat's default
  int max_steps = 500;                  ///< VLN-CE's low-level action limit, in [1, 100000]
  bool render_semantic = true;
  /// Floor cameras: four more depth cameras at the level views' headings and height, tilted
  /// floor_camera_pitch toward the floor, for the map alone (Observation::map_views; the proposer
  /// never sees them). At 45 deg with the level views' 90 deg field of view their bottom rows meet
  /// straight down, so only the column straight under them is left unseen (the level views alone never see
  /// the floor within camera_height / tan(vfov / 2) of their foot: their blind region). On by
  /// default (config sim.floor_cameras); AO-Planner itself has only the level views.
  bool floor_cameras = true;
  double floor_camera_pitch = kPi / 4;  ///< (rad) below the horizontal, in (0, pi/2]
  int floor_camera_size = 128;          ///< square (px), in [16, 2048]; depth only, same hfov

  /// @throws InvalidArgument naming the bad field ("sim.<field>").
  void validate() const;
};

/// Observations of a scene from an agent pose: the four views (front, left, back, right) and, with
/// params.floor_cameras, the four floor cameras as map_views (depth only).
Observation renderObservation(const Scene& scene, const AgentPose& agent, const SimParams& params);

/// The in-process VLN-CE environment: Embree views, navmesh motion with sliding and Habitat's
/// collision rule. It records the trajectory for metrics. Not thread-safe (one agent).
class SimEnvironment final : public Environment {
 public:
  SimEnvironment(std::shared_ptr<const Scene> scene, const SimParams& params);

  /// Places the agent at the episode's start (snapped to the navmesh).
  /// @throws InvalidArgument when the start is not near the navmesh.
  Observation reset(const EpisodeStart& episode) override;
  Observation reset(const Episode& episode) { return reset(episodeStart(episode)); }
  StepResult step(Action action) override;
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
