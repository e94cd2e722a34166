// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aonav/evaluation/judge_stats.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/metrics.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::evaluation {

/// The outcome of one simulated episode: what the runtime did (executive::NavigationOutcome) with
/// the episode it ran, its VLN-CE metrics and what the ground-truth judge found.
struct EpisodeOutcome : executive::NavigationOutcome {
  sim::Episode episode;
  sim::EpisodeMetrics metrics;
  /// The mesh judge's counters, judgements and contacts (runJudgedEpisode); empty (all 0) when no
  /// judge watched the episode (runEpisode).
  EpisodeJudgement judged;
};

/// What the simulator knows of `scene` that a robot does not, for the semantic segmenter (the
/// ids of the objects labelled floor) and the oracle PathAgent (the navmesh's geodesic). The
/// geodesic refers to `scene`, which must outlive it.
executive::SceneKnowledge sceneKnowledgeOf(const sim::Scene& scene);

/// executive::makeComponents with the knowledge of `scene` (none when null).
executive::Components makeComponents(const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                                     const sim::Scene* scene, const std::optional<Eigen::Vector3d>& goal);

/// executive::runEpisode in the simulator: a sim::SimEnvironment on `scene` (config.sim) from the
/// episode's start, the scene's knowledge for the components, and the episode's metrics against
/// its reference path and the navmesh's geodesic. The other parameters are executive::EpisodeHooks'
/// (the transition log, the observers, the validators replacing the map's, the Groot2 replay file).
/// @throws what executive::runEpisode throws, and InvalidArgument when the start is not near the
/// navmesh or `scene` is null.
EpisodeOutcome runEpisode(const sim::Episode& episode, std::shared_ptr<const sim::Scene> scene,
                          const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                          const std::string& transition_log,
                          const std::vector<executive::DecisionObserver*>& observers = {},
                          executive::ValidatorFactory validators = {}, const std::string& btlog = {});

}  // namespace aonav::evaluation
