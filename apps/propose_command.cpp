// SPDX-License-Identifier: Apache-2.0
#include "propose_command.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/config_redaction.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/llm/redaction.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/perception/top_down_image.hpp"
#include "aonav/planning/path_validator.hpp"
#include "json_output.hpp"

namespace aonav::apps {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json accountJson(const llm::CallAccount& a) {
  return {{"calls", a.calls}, {"input_tokens", a.input_tokens}, {"output_tokens", a.output_tokens},
          {"latency_s", a.latency_s}, {"cost", a.cost}};
}

}  // namespace

std::vector<std::string> configuredApiKeys(const executive::AonavConfig& config) {
  return evaluation::configuredApiKeys(config, environmentVariable);
}

std::string redactedConfigYaml(const executive::AonavConfig& config) {
  return evaluation::redactedConfigYaml(config, environmentVariable);
}

std::optional<std::string> environmentVariable(const std::string& name) {
  const char* value = std::getenv(name.c_str());
  if (value == nullptr) return std::nullopt;
  return std::string(value);
}

int runConfigPrint(const ConfigOptions& options) {
  const executive::AonavConfig config = executive::loadConfig(options.file, options.sets);
  std::cout << redactedConfigYaml(config) << "\n";
  return 0;
}

int runPropose(const ProposeOptions& o) {
  const executive::AonavConfig config = executive::loadConfig(o.config.file, o.config.sets);
  if (o.instruction.empty()) throw InvalidArgument("--instruction: must not be empty");
  const Observation obs = perception::readObservation(o.observation);
  // Checked before any model is asked.
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec || !fs::is_directory(o.out)) {
    throw InvalidArgument("--out " + o.out + ": cannot use it as the output folder (" +
                          (ec ? ec.message() : std::string("it is not a folder")) + ")");
  }
  std::shared_ptr<const sim::Scene> scene;
  if (config.segmenter == "semantic" || config.high.provider == "oracle") {
    scene = sim::Scene::load(config.scene, executive::sceneLoadFor(config, config.scene));  // sim.up auto: y for Habitat ids
  }
  std::optional<Eigen::Vector3d> goal;
  if (!o.goal.empty()) {
    const auto g = parseNumbers(o.goal, "--goal \"x y z\"", 3);
    goal = Eigen::Vector3d(g[0], g[1], g[2]);
  } else if (config.high.provider == "oracle") {
    throw InvalidArgument("llm.high.provider = oracle: give the goal with --goal \"x y z\"");
  }
  executive::Components parts = evaluation::makeComponents(config, environmentVariable, scene.get(), goal);

  perception::OccupancyMapBuilder builder(config.map);
  const perception::InsertStats map_stats = builder.insertViews(perception::depthViewsOf(obs));

  // The map's validator with its sub-voxel evidence and depth proof, as an episode's; the oracle arm
  // keeps no factory, so the step refuses it (it needs the scene mesh's judge).
  executive::ValidatorFactory validators;
  if (config.safety != executive::SafetyMode::kOracle) {
    validators = [&builder](std::shared_ptr<const octomap::OcTree> map, const planning::ValidatorParams& params) {
      return std::unique_ptr<planning::PathValidator>(std::make_unique<planning::OctreePathValidator>(
          std::move(map), params, builder.evidence(), builder.proof()));
    };
  }
  executive::ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator,
                               config.repair, config.safety, config.low.http.retry.step_deadline_s, validators,
                               config.provisional);
  const executive::StepProposal result = step.run(obs, builder.shared(), o.instruction, {}, 0);

  json views_json = json::array();
  for (const auto& v : result.views) {
    const std::string name = viewName(v.view);
    json low = {{"ok", static_cast<bool>(v.low.answer)}, {"raw_text", v.low.raw_text}, {"account", accountJson(v.low.account)}};
    if (v.low.answer) {
      low["paths"] = v.low.answer->paths;
      low["repairs"] = v.low.answer->repairs;
    } else {
      low["error"] = {{"code", v.low.answer.error().code}, {"message", v.low.answer.error().message}};
    }
    json view = {{"view", name}, {"markers", v.markers.markers.size() - 1}, {"skipped", v.markers.skipped},
                 {"skip_reason", v.markers.skip_reason}, {"low_level", low}};
    if (!v.segmenter_error.empty()) view["segmenter_error"] = v.segmenter_error;
    if (!v.annotated.empty()) {
      perception::writeRgbPng(v.annotated, (fs::path(o.out) / (name + ".markers.png")).string());
      view["markers_image"] = name + ".markers.png";
    }
    if (!v.candidates_image.empty()) {
      perception::writeRgbPng(v.candidates_image, (fs::path(o.out) / (name + ".candidates.png")).string());
      view["candidates_image"] = name + ".candidates.png";
    }
    views_json.push_back(view);
  }
  json candidates = json::array();
  std::vector<perception::Overlay> overlays;
  for (const auto& c : result.candidates) {
    candidates.push_back({{"id", c.id}, {"shown_as", c.shown > 0 ? json(c.shown) : json()},
                          {"view", viewName(c.view)}, {"markers", c.markers}, {"raw", toJson(c.raw)},
                          {"raw_verdict", toJson(c.raw_verdict)}, {"repair", toJson(c.repair)},
                          {"path", toJson(c.path)}, {"usable", c.usable}, {"safety", c.safety},
                          {"provisional", c.provisional}, {"proven_prefix_m", c.proven_prefix_m},
                          {"error", c.error.empty() ? json() : json(c.error)}});
    overlays.push_back({c.raw, {220, 30, 30}, 1, true, c.id == 1 ? "raw proposals" : ""});
    if (c.usable) overlays.push_back({c.path, {30, 170, 60}, 2, false, c.id == 1 ? "after the safety layer" : ""});
  }
  if (const auto* chosen = result.chosen()) overlays.push_back({chosen->path, {40, 90, 220}, 3, true, "chosen"});
  perception::TopDownOptions picture;
  picture.title = "aonav propose: candidates on this step's OctoMap";
  perception::writeTopDownPng(builder.tree(), picture, overlays, (fs::path(o.out) / "topdown.png").string());
  const json out = {{"instruction", o.instruction},
                    {"observation", o.observation},
                    {"safety_mode", executive::toString(config.safety)},
                    {"policy", policyJson(result.validator)},
                    {"low_level", parts.low->name()},
                    {"path_agent", parts.high->name()},
                    {"segmenter", parts.segmenter->name()},
                    {"map", toJson(map_stats)},
                    {"views", views_json},
                    {"candidates", candidates},
                    {"choice",
                     {{"candidate", result.choice.candidate},
                      {"stop", result.choice.candidate == -1},
                      {"thought", result.choice.thought},
                      {"notes", result.choice.notes},
                      {"account", accountJson(result.choice.account)}}},
                    {"seconds", result.seconds},
                    {"llm_seconds", result.llm_seconds},
                    {"status", result.llm_failed ? "llm_failed" : "ok"},
                    {"llm_errors", result.llm_errors}};
  // The clients redact what they return; this is the last line of defence for what is written.
  const std::vector<std::string> keys = configuredApiKeys(config);
  writeTextFileAtomic((fs::path(o.out) / "proposal.json").string(),
                      llm::redactCredentials(out.dump(2, ' ', false, json::error_handler_t::replace), keys) + "\n");
  std::cout << llm::redactCredentials(
                   json{{"out", o.out},
                        {"candidates", result.candidates.size()},
                        {"usable", std::count_if(result.candidates.begin(), result.candidates.end(),
                                                 [](const auto& c) { return c.usable; })},
                        {"choice", result.choice.candidate},
                        {"thought", result.choice.thought},
                        {"status", result.llm_failed ? "llm_failed" : "ok"}}
                       .dump(2, ' ', false, json::error_handler_t::replace),
                   keys)
            << "\n";
  if (result.llm_failed) {
    std::cerr << "aonav propose: every model call of the step failed (exit 3; the errors are in "
              << (fs::path(o.out) / "proposal.json").string() << "):\n";
    for (const std::string& e : result.llm_errors) std::cerr << "  " << llm::redactCredentials(shortPrefix(e, 400), keys) << "\n";
    return kExitModelFailed;
  }
  return 0;
}

}  // namespace aonav::apps
