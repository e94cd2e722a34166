// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/llm/cassette.hpp"
#include "aonav/llm/proposers.hpp"
#include "aonav/sim/scene.hpp"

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

/// Builds segmenter, model clients (with the cassette), proposers and PathAgent. `scene` gives the
/// floor ids of the semantic segmenter and the oracle's geodesics; `goal` the oracle's target.
/// @throws InvalidArgument naming the setting (e.g. a missing API key variable, an oracle without
/// a scene).
Components makeComponents(const AonavConfig& config, const SecretLookup& secrets, const sim::Scene* scene,
                          const std::optional<Eigen::Vector3d>& goal);

}  // namespace aonav::executive
