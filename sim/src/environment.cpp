// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/environment.hpp"

#include <cmath>

#include "aonav/common/errors.hpp"

namespace aonav::sim {

Observation observationCameras(const AgentPose& agent, const SimParams& params) {
  const CameraIntrinsics k = CameraIntrinsics::fromHfov(params.view_size, params.view_size, params.hfov);
  const CameraIntrinsics floor_k =
      CameraIntrinsics::fromHfov(params.floor_camera_size, params.floor_camera_size, params.hfov);
  Observation obs;
  obs.agent = agent;
  for (ViewDirection v : kAllViews) {
    ObservationView view;
    view.direction = v;
    view.intrinsics = k;
    view.X_WC = cameraPoseForView(agent, params.camera_height, v);
    obs.views.push_back(std::move(view));
  }
  if (params.floor_cameras) {
    for (ViewDirection v : kAllViews) {
      ObservationView view;
      view.direction = v;
      view.intrinsics = floor_k;
      view.X_WC = floorCameraPoseForView(agent, params.camera_height, v, params.floor_camera_pitch);
      obs.map_views.push_back(std::move(view));
    }
  }
  return obs;
}

Observation renderObservation(const Scene& scene, const AgentPose& agent, const SimParams& params) {
  Observation obs = observationCameras(agent, params);
  // One parallel pass: the level views, then the floor cameras.
  std::vector<CameraShot> shots;
  for (const std::vector<ObservationView>* list : {&obs.views, &obs.map_views}) {
    for (const ObservationView& view : *list) {
      CameraShot shot;
      shot.camera = CameraModel(view.intrinsics);
      shot.X_WC = view.X_WC;
      shots.push_back(shot);
    }
  }
  std::vector<RenderedView> rendered = scene.renderer().render(shots);
  for (size_t i = 0; i < obs.views.size(); ++i) {
    ObservationView& view = obs.views[i];
    view.rgb = std::move(rendered[i].rgb);
    view.depth = std::move(rendered[i].depth);
    if (params.render_semantic) view.semantic = std::move(rendered[i].semantic);
  }
  for (size_t i = 0; i < obs.map_views.size(); ++i) {
    obs.map_views[i].depth = std::move(rendered[obs.views.size() + i].depth);
  }
  return obs;
}

SimEnvironment::SimEnvironment(std::shared_ptr<const Scene> scene, const SimParams& params)
    : scene_(std::move(scene)), params_(params) {
  params_.validate();
  if (!scene_) throw InvalidArgument("scene: null scene given to SimEnvironment");
}

EpisodeStart episodeStart(const Episode& episode) {
  EpisodeStart start;
  start.episode_id = episode.episode_id;
  start.scene_id = episode.scene_id;
  start.start = episode.start;
  for (const EpisodeGoal& goal : episode.goals) start.goals.push_back(goal.position);
  return start;
}

Observation SimEnvironment::reset(const EpisodeStart& episode) {
  const auto start = scene_->navmesh().snap(episode.start.p_WB, 0.5);
  if (!start) {
    throwInvalid("episode " + episode.episode_id + ".start_position", episode.start.p_WB.transpose(),
                 "not within 0.5 m of the navmesh of " + scene_->id());
  }
  pose_.p_WB = scene_->onSurface(*start);
  pose_.yaw = episode.start.yaw;
  trajectory_ = Trajectory{};
  trajectory_.positions.push_back(pose_.p_WB);
  done_ = false;
  Observation obs = renderObservation(*scene_, pose_, params_);
  return obs;
}

StepResult SimEnvironment::step(Action action) {
  StepResult result = stepDeferred(action);
  result.observation = observe();
  result.images_deferred = false;
  return result;
}

StepResult SimEnvironment::stepDeferred(Action action) {
  StepResult result;
  if (done_) {
    result.done = true;
    result.observation = observationCameras(pose_, params_);
    result.observation.step = trajectory_.steps;
    result.images_deferred = true;
    return result;
  }
  ++trajectory_.steps;
  switch (action) {
    case Action::kStop:
      trajectory_.called_stop = true;
      done_ = true;
      break;
    case Action::kTurnLeft: pose_.yaw = wrapToPi(pose_.yaw + params_.turn_angle); break;
    case Action::kTurnRight: pose_.yaw = wrapToPi(pose_.yaw - params_.turn_angle); break;
    case Action::kForward: {
      const Eigen::Vector3d target =
          pose_.p_WB + params_.forward_step * Eigen::Vector3d(std::cos(pose_.yaw), std::sin(pose_.yaw), 0);
      const MoveResult move = scene_->navmesh().tryStep(pose_.p_WB, target, params_.allow_sliding);
      pose_.p_WB = scene_->onSurface(move.position);
      result.collided = move.collided;
      if (move.collided) ++trajectory_.collisions;
      break;
    }
  }
  trajectory_.positions.push_back(pose_.p_WB);
  if (trajectory_.steps >= params_.max_steps) done_ = true;
  result.done = done_;
  result.observation = observationCameras(pose_, params_);
  result.observation.step = trajectory_.steps;
  result.images_deferred = true;
  return result;
}

Observation SimEnvironment::observe() {
  Observation obs = renderObservation(*scene_, pose_, params_);
  obs.step = trajectory_.steps;
  return obs;
}

}  // namespace aonav::sim
