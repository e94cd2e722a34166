// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/components.hpp"

#include "aonav/common/errors.hpp"
#include "aonav/llm/http_segmenter.hpp"
#include "aonav/perception/ground_segmenters.hpp"

namespace aonav::executive {

namespace {

std::unique_ptr<llm::LlmClient> makeClient(const AonavConfig& config, const LlmLevelConfig& level,
                                           const std::string& prefix, const SecretLookup& secrets) {
  const std::string identity = [&] {
    // The identity a replayed cassette was keyed with: the recording provider's description.
    llm::ProviderConfig http = level.http;
    return llm::makeHttpLlmClient(http, "")->describe();
  }();
  std::unique_ptr<llm::LlmClient> inner;
  if (level.provider != "replay") {
    std::string key;
    if (!level.http.api_key_env.empty()) {
      // Never echo a pasted key as a variable name.
      llm::validateKeyVariableName(level.http.api_key_env, prefix + ".api_key_env");
      const auto value = secrets(level.http.api_key_env);
      if (!value && config.cassette_mode != "replay") {
        throw InvalidArgument(prefix + ".api_key_env = " + level.http.api_key_env +
                              ": that environment variable is not set (export it, or use a cassette with "
                              "llm.cassette.mode=replay)");
      }
      key = value.value_or("");
    }
    inner = llm::makeHttpLlmClient(level.http, key);
  }
  const llm::CassetteMode mode = level.provider == "replay" ? llm::CassetteMode::kReplay
                                                            : llm::parseCassetteMode(config.cassette_mode);
  if (mode == llm::CassetteMode::kOff) return inner;
  return std::make_unique<llm::CassetteClient>(std::move(inner), identity, config.cassette_path, mode,
                                               config.cassette_limits);
}

}  // namespace

Components makeComponents(const AonavConfig& config, const SecretLookup& secrets, const SceneKnowledge* scene,
                          const std::optional<Eigen::Vector3d>& goal) {
  Components c;
  if (config.segmenter == "geometric") {
    c.segmenter = std::make_unique<perception::GeometricGroundSegmenter>(config.geometric);
  } else if (config.segmenter == "semantic") {
    if (scene == nullptr) throw InvalidArgument("affordance.segmenter = semantic: needs the scene (sim.scene)");
    if (scene->floor_labels.empty()) {
      throw InvalidArgument("affordance.segmenter = semantic: scene " + scene->scene_id + " has no objects labelled floor");
    }
    c.segmenter = std::make_unique<perception::SemanticGroundSegmenter>(scene->floor_labels);
  } else {
    c.segmenter = std::make_unique<llm::HttpGroundSegmenter>(config.segmenter_url, config.low.http.retry,
                                                             config.segmenter_prompt);
  }
  if (config.low.provider == "heuristic") {
    c.low = std::make_unique<llm::HeuristicLowLevelProposer>(config.proposer);
  } else {
    c.low_client = makeClient(config, config.low, "llm.low", secrets);
    llm::LlmProposerParams p;
    p.max_waypoints = config.proposer.max_waypoints;
    c.low = std::make_unique<llm::LlmLowLevelProposer>(*c.low_client, config.prompts, p);
  }
  if (config.high.provider == "heuristic") {
    c.high = std::make_unique<llm::HeuristicPathAgent>();
  } else if (config.high.provider == "oracle") {
    if (scene == nullptr || !scene->geodesic) {
      throw InvalidArgument("llm.high.provider = oracle: needs the scene's navmesh (sim.scene)");
    }
    auto oracle = std::make_unique<llm::OraclePathAgent>(scene->geodesic, goal.value_or(Eigen::Vector3d::Zero()));
    c.oracle = oracle.get();
    c.high = std::move(oracle);
  } else {
    c.high_client = makeClient(config, config.high, "llm.high", secrets);
    c.high = std::make_unique<llm::LlmPathAgent>(*c.high_client, config.prompts);
  }
  return c;
}

}  // namespace aonav::executive
