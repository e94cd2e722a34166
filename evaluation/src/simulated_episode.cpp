// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/simulated_episode.hpp"

#include <chrono>
#include <utility>

#include "aonav/common/demand.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/nav_mesh.hpp"

namespace aonav::evaluation {

executive::SceneKnowledge sceneKnowledgeOf(const sim::Scene& scene) {
  executive::SceneKnowledge knowledge;
  knowledge.scene_id = scene.id();
  for (size_t i = 0; i < scene.mesh().objects.size(); ++i) {
    if (scene.mesh().objects[i].category == "floor") knowledge.floor_labels.insert(static_cast<std::uint16_t>(i + 1));
  }
  const sim::Scene* s = &scene;
  knowledge.geodesic = [s](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return s->navmesh().geodesicDistance(a, b);
  };
  return knowledge;
}

executive::Components makeComponents(const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                                     const sim::Scene* scene, const std::optional<Eigen::Vector3d>& goal) {
  std::optional<executive::SceneKnowledge> knowledge;
  if (scene != nullptr) knowledge = sceneKnowledgeOf(*scene);
  return executive::makeComponents(config, secrets, knowledge ? &*knowledge : nullptr, goal);
}

EpisodeOutcome runEpisode(const sim::Episode& episode, std::shared_ptr<const sim::Scene> scene,
                          const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                          const std::string& transition_log, const std::vector<executive::DecisionObserver*>& observers,
                          executive::ValidatorFactory validators, const std::string& btlog) {
  const auto t0 = std::chrono::steady_clock::now();
  sim::SimEnvironment env(scene, config.sim);
  const executive::SceneKnowledge knowledge = sceneKnowledgeOf(*scene);
  executive::EpisodeHooks hooks;
  hooks.transition_log = transition_log;
  hooks.observers = observers;
  hooks.validators = std::move(validators);
  hooks.btlog = btlog;
  hooks.scene = &knowledge;
  EpisodeOutcome out;
  static_cast<executive::NavigationOutcome&>(out) =
      executive::runEpisode(env, sim::episodeStart(episode), episode.instruction, config, secrets, hooks);
  const sim::Trajectory& simulated = env.trajectory();
  AONAV_DEMAND(out.trajectory.positions == simulated.positions && out.trajectory.steps == simulated.steps &&
                   out.trajectory.called_stop == simulated.called_stop &&
                   out.trajectory.collisions == simulated.collisions,
               "the runtime recorded the simulator's trajectory");
  out.episode = episode;
  out.metrics = sim::computeMetrics(episode, out.trajectory, episode.reference_path, knowledge.geodesic);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace aonav::evaluation
