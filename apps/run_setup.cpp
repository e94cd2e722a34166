// SPDX-License-Identifier: Apache-2.0
#include "run_setup.hpp"

#include <filesystem>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aonav/common/text.hpp"
#include "aonav/llm/http_client.hpp"
#include "aonav/llm/redaction.hpp"
#include "propose_command.hpp"
#include "aonav_version.h"  // written by apps/version.cmake at every build

namespace aonav::apps {

using nlohmann::json;

const char* aonavVersion() { return AONAV_VERSION; }

namespace {

bool callsAModel(const std::string& provider) {
  return provider == "openai" || provider == "gemini" || provider == "replay";
}

json proposer(const executive::LlmLevelConfig& level, const std::vector<std::string>& keys) {
  json out = {{"provider", level.provider}};
  if (callsAModel(level.provider)) {
    out["model"] = level.http.model;
    out["base_url"] = llm::redactCredentials(level.http.base_url, keys);  // user:password@ or ?key= in it
    out["temperature"] = level.http.temperature;
    out["max_tokens"] = level.http.max_tokens;
    if (level.provider == "replay") out["replay_as"] = level.replay_as;
  }
  return out;
}

json armSetup(const std::string& arm, const executive::AonavConfig& c) {
  const std::vector<std::string> keys = configuredApiKeys(c);
  // The prompt keys' values ("builtin" or a file) are in the effective YAML; their texts in the config.
  const YAML::Node prompts = YAML::Load(c.effective_yaml)["llm"]["prompts"];
  const std::vector<std::pair<std::string, const std::string*>> texts = {
      {"low_system", &c.prompts.low_system},   {"low_user", &c.prompts.low_user},
      {"high_system", &c.prompts.high_system}, {"high_user", &c.prompts.high_user},
      {"high_candidate", &c.prompts.high_candidate}, {"retry", &c.prompts.retry}};
  json prompt_json = json::object();
  for (const auto& [key, text] : texts) {
    prompt_json[key] = {{"source", prompts[key] ? prompts[key].as<std::string>() : std::string("builtin")},
                        {"sha256", llm::sha256Hex(*text)}, {"bytes", text->size()}};
  }
  return {{"safety", arm},
          {"config_sha256", llm::sha256Hex(c.effective_yaml)},
          {"prompts", prompt_json},
          {"prompts_sent", {{"low", callsAModel(c.low.provider)}, {"high", callsAModel(c.high.provider)}}},
          {"tree", {{"source", c.tree_source}, {"sha256", llm::sha256Hex(c.tree_xml)}}},
          {"proposers", {{"low", proposer(c.low, keys)}, {"high", proposer(c.high, keys)}, {"fallback", c.fallback_provider}}},
          {"max_decisions", c.max_decisions},
          {"max_steps", c.sim.max_steps},
          {"seeds", {{"run", c.run_seed}, {"proposer", c.proposer.seed}, {"affordance", c.geometric.seed},
                     {"llm_retry", c.low.http.retry.seed}}}};
}

}  // namespace

json runSetup(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
              const sim::EpisodeSet& set, const std::string& episodes_option, const std::string& out) {
  const bool generated = episodes_option.empty();
  const std::string episode_file =
      generated ? (std::filesystem::path(out) / "episodes.json.gz").string() : episodes_option;
  json arms_json = json::object();
  std::set<std::string> scene_ids;
  for (const auto& e : set.episodes) scene_ids.insert(e.scene_id);
  std::string scene;
  std::uint64_t max_bytes = sim::kDefaultMaxEpisodeFileBytes;
  for (const auto& [arm, config] : arms) {
    arms_json[arm] = armSetup(arm, *config);
    scene = config->scene;
    max_bytes = config->max_episode_file_bytes;
  }
  const std::string bytes = readTextFile(episode_file, max_bytes, "sim.max_episode_file_bytes");
  return {{"aonav_version", aonavVersion()},
          {"hash", "sha256"},
          {"episodes", {{"file", episode_file}, {"sha256", llm::sha256Hex(bytes)}, {"count", set.episodes.size()},
                        {"generated", generated}}},
          {"scenes", {{"sim.scene", scene}, {"scene_ids", scene_ids}}},
          {"arms", arms_json}};
}

std::string setupMarkdown(const json& setup) {
  std::ostringstream md;
  md << "\n## Setup\n\n"
     << "- aonav version: `" << setup["aonav_version"].get<std::string>() << "`\n"
     << "- episodes: `" << setup["episodes"]["file"].get<std::string>() << "` ("
     << setup["episodes"]["count"].get<size_t>() << (setup["episodes"]["generated"].get<bool>() ? ", generated" : "")
     << "), SHA-256 `" << setup["episodes"]["sha256"].get<std::string>() << "`\n"
     << "- scene (sim.scene): `" << setup["scenes"]["sim.scene"].get<std::string>() << "`; episode scene_ids: ";
  bool first = true;
  for (const auto& id : setup["scenes"]["scene_ids"]) {
    md << (first ? "" : ", ") << "`" << id.get<std::string>() << "`";
    first = false;
  }
  md << "\n\n| arm | low level | PathAgent | fallback | config SHA-256 | seeds (run, proposer, affordance, retry) |\n"
     << "|---|---|---|---|---|---|\n";
  auto who = [](const json& p) {
    return p["provider"].get<std::string>() + (p.contains("model") ? " " + p["model"].get<std::string>() : "");
  };
  for (const auto& [arm, a] : setup["arms"].items()) {
    const json& s = a["seeds"];
    md << "| " << arm << " | " << who(a["proposers"]["low"]) << " | " << who(a["proposers"]["high"]) << " | "
       << a["proposers"]["fallback"].get<std::string>() << " | `" << a["config_sha256"].get<std::string>().substr(0, 16)
       << "` | " << s["run"] << ", " << s["proposer"] << ", " << s["affordance"] << ", " << s["llm_retry"] << " |\n";
  }
  md << "\nPrompts (source, first 16 hex digits of the SHA-256 of the text; sent to a model only by a level whose "
        "provider is openai, gemini or replay):\n\n| arm |";
  const std::vector<std::string> keys = {"low_system", "low_user",       "high_system",
                                         "high_user",  "high_candidate", "retry"};
  for (const auto& k : keys) md << " " << k << " |";
  md << "\n|---|";
  for (size_t i = 0; i < keys.size(); ++i) md << "---|";
  md << "\n";
  for (const auto& [arm, a] : setup["arms"].items()) {
    md << "| " << arm << " |";
    for (const auto& k : keys) {
      md << " " << a["prompts"][k]["source"].get<std::string>() << " `"
         << a["prompts"][k]["sha256"].get<std::string>().substr(0, 16) << "` |";
    }
    md << "\n";
  }
  return md.str();
}

}  // namespace aonav::apps
