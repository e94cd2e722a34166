// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/llm/cassette.hpp"
#include "aonav/llm/proposers.hpp"

namespace aonav::executive {

/// Returns the value of an environment variable (or nullopt). Only apps/ reads the environment.
using SecretLookup = std::function<std::optional<std::string>(const std::string& name)>;

/// The parts a step needs, built from the configuration.
struct Components {
  std::unique_ptr<AffordanceSegmenter> segmenter;
  std::unique_ptr<llm::LlmClient> low_client;   ///< null for offline proposers
  std::unique_ptr<llm::LlmClient> high_client;
  std::unique_ptr<llm::LowLevelProposer> low;
  std::unique_ptr<llm::PathAgent> high;
  llm::OraclePathAgent* oracle = nullptr;       ///< set when high is the oracle (setGoal per episode)
};

/// What a simulator knows of the scene and a robot does not, for the two components that use it
/// (evaluation::sceneKnowledgeOf fills it from a sim::Scene).
struct SceneKnowledge {
  std::string scene_id;                  ///< named in errors
  /// The semantic label ids (object index + 1) of the objects labelled floor: the semantic
  /// segmenter's ground.
  std::set<std::uint16_t> floor_labels;
  /// Geodesic distance (m, W; +inf when unreachable), the oracle PathAgent's: the navmesh's.
  llm::GeodesicFunction geodesic;
};

/// Builds segmenter, model clients (with the cassette), proposers and PathAgent. `scene` (may be
/// null; not kept) gives the floor labels of the semantic segmenter and the oracle's geodesics;
/// `goal` the oracle's target.
/// @throws InvalidArgument naming the setting (e.g. a missing API key variable, an oracle without
/// a scene).
Components makeComponents(const AonavConfig& config, const SecretLookup& secrets, const SceneKnowledge* scene,
                          const std::optional<Eigen::Vector3d>& goal);

}  // namespace aonav::executive
