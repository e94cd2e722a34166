// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/run_split.hpp"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <iostream>
#include <limits>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/cost_control.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/episode_ids.hpp"
#include "aonav/sim/scene_catalog.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

std::vector<const sim::Episode*> shardEpisodes(const sim::EpisodeSet& set, size_t shard, size_t shards,
                                               const std::set<std::pair<std::string, std::string>>& done,
                                               const std::string& arm) {
  std::vector<std::string> scene_ids;
  for (const sim::Episode& e : set.episodes) scene_ids.push_back(e.scene_id);
  std::vector<const sim::Episode*> mine;
  for (const size_t i : sim::shardEpisodesByScene(scene_ids, shard, shards)) {
    if (!done.count({set.episodes[i].episode_id, arm})) mine.push_back(&set.episodes[i]);
  }
  return mine;
}

// "i/N": two decimal integers and nothing else, 0 <= i < N.
std::pair<size_t, size_t> parseShard(const std::string& text) {
  const char* why = "expected i/N: two decimal integers with 0 <= i < N";
  const auto slash = text.find('/');
  if (slash == std::string::npos) throwInvalid("--shard", text, why);
  auto number = [&](const std::string& part) {
    if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos) throwInvalid("--shard", text, why);
    unsigned long long value = 0;
    const auto [end, error] = std::from_chars(part.data(), part.data() + part.size(), value);
    if (error != std::errc() || end != part.data() + part.size() || value > std::numeric_limits<size_t>::max()) {
      throwInvalid("--shard", text, "a number is out of range");
    }
    return static_cast<size_t>(value);
  };
  const size_t shard = number(text.substr(0, slash));
  const size_t shards = number(text.substr(slash + 1));
  if (shards == 0 || shard >= shards) throwInvalid("--shard", text, why);
  return {shard, shards};
}

SceneSource sceneSourceFor(const std::string& scene_id, const executive::AonavConfig& config) {
  SceneSource out;
  out.load = executive::sceneLoadFor(config, scene_id);
  if (sim::parseBuiltinScene(scene_id)) {
    out.source = scene_id;
  } else if (!config.scenes_dir.empty()) {
    out.source = sim::resolveSceneId(scene_id, config.scenes_dir);
  } else if (scene_id == config.scene || fs::path(scene_id).filename() == fs::path(config.scene).filename()) {
    out.source = config.scene;  // the user's mesh for this scene_id
  } else if (std::error_code error; fs::is_regular_file(scene_id, error)) {
    out.source = scene_id;  // the episode file names its mesh
  } else {
    throw InvalidArgument("scene_id " + shortPrefix(scene_id) +
                          ": no such scene here; give the scene dataset folder with --set sim.scenes_dir=DIR, or its "
                          "mesh with --set sim.scene=PATH (matched by file name), or run builtin episodes");
  }
  return out;
}

void requireSceneFrames(const sim::EpisodeSet& set, const executive::AonavConfig& config, const std::string& file) {
  for (const auto& [scene_id, frame] : sim::sceneFrames(set, file)) {
    SceneSource source;
    try {
      source = sceneSourceFor(scene_id, config);
    } catch (const InvalidArgument&) {
      continue;  // not a scene this run resolves (another shard's, or named by no episode): runArm says so when it is
    }
    const sim::SceneFrame now = sim::sceneFrameOf(source.source, source.load);
    const std::string field = file + ": scene_load[\"" + shortPrefix(scene_id) + "\"]";
    if (now.scale != frame.scale) {
      std::ostringstream message;
      message << field << ".scale = " << frame.scale << ": the episodes were made on the scene loaded at this scale, "
              << "but this run loads it at sim.scale = " << now.scale << "; give --set sim.scale=" << frame.scale;
      throw InvalidArgument(message.str());
    }
    if (now.up != frame.up) {
      throw InvalidArgument(field + ".up = \"" + frame.up + "\": the episodes were made on the scene loaded " + frame.up +
                            " up, but this run loads it " + now.up + " up (sim.up); give --set sim.up=" + frame.up);
    }
  }
}

sim::EpisodeSet episodesFor(const executive::AonavConfig& config, const std::string& file, const std::string& out) {
  sim::EpisodeSet set;
  // A file that says how its scenes were loaded (aonav writes it) is run only with its scenes loaded that way.
  auto checked = [&](sim::EpisodeSet read, const std::string& name) {
    requireSceneFrames(read, config, name);
    return read;
  };
  if (!file.empty()) return checked(sim::readEpisodes(file, config.max_episode_file_bytes), file);
  const std::string saved = (fs::path(out) / "episodes.json.gz").string();
  if (fs::is_regular_file(saved)) {
    return checked(sim::readEpisodes(saved, config.max_episode_file_bytes), saved);  // a resumed run keeps its episodes
  }
  const SceneSource source = sceneSourceFor(config.scene, config);
  const auto scene = sim::Scene::load(source.source, source.load);
  sim::EpisodeGenParams gen;
  gen.count = config.run_episodes;
  gen.seed = config.run_seed;
  gen.min_geodesic = config.run_min_geodesic;
  gen.max_geodesic = config.run_max_geodesic;
  gen.goal_radius = config.run_goal_radius;
  set.episodes = sim::generateEpisodes(*scene, gen);
  const std::string warning = sim::shortRoutesWarning(set.episodes);
  if (!warning.empty()) {
    std::cerr << "aonav: warning: generated episodes: " << warning << " (run.min_geodesic, run.goal_radius)\n";
  }
  // The id as the user gave it (e.g. "mp3d/X/X.glb" under sim.scenes_dir), not the resolved path:
  // the run resolves it, and picks its up axis, the same way.
  for (sim::Episode& e : set.episodes) e.scene_id = config.scene;
  sim::setSceneFrame(set, config.scene, sim::sceneFrameOf(source.source, source.load));
  createFolders(out);
  sim::writeGeneratedSplit(set, saved);  // and episodes_gt.json.gz beside it
  // Run what was saved, as a resume will read it: the file's decimal numbers are not always the
  // generated doubles bit for bit (a start yaw can differ in its last digit), and a row's setup
  // hashes its episode's record, so the first run and its resume must run the same records.
  return checked(sim::readEpisodes(saved, config.max_episode_file_bytes), saved);
}

sim::EpisodeSet withEpisodeIds(sim::EpisodeSet set, const std::string& ids_file, const std::string& episodes_name) {
  if (ids_file.empty()) return set;
  return sim::selectEpisodes(set, sim::readEpisodeIds(ids_file), episodes_name);
}

std::vector<const sim::Episode*> episodesToRun(const executive::AonavConfig& config, const sim::EpisodeSet& set,
                                               const std::string& out, size_t shard, size_t shards) {
  const std::string arm = executive::toString(config.safety);
  return shardEpisodes(set, shard, shards, finishedRows((fs::path(out) / "results.jsonl").string(), nullptr, nullptr), arm);
}

namespace {

// What runArm resolves before its first episode, checked by a dry run: every scene must resolve
// (sceneSourceFor) to a builtin scene or a mesh file that exists. @throws InvalidArgument naming the
// count, the first missing scene's reason and the other missing ids (the first 5).
void requireScenes(const executive::AonavConfig& config, const std::vector<std::string>& scene_ids) {
  std::vector<std::string> unique;
  for (const std::string& id : scene_ids) {
    if (std::find(unique.begin(), unique.end(), id) == unique.end()) unique.push_back(id);
  }
  std::vector<std::pair<std::string, std::string>> missing;  // scene_id, why
  for (const std::string& id : unique) {
    try {
      const SceneSource source = sceneSourceFor(id, config);
      std::error_code error;
      if (!sim::parseBuiltinScene(source.source) && !fs::is_regular_file(source.source, error)) {
        missing.emplace_back(id, "scene_id " + shortPrefix(id) + ": no mesh file " + shortPrefix(source.source));
      }
    } catch (const InvalidArgument& e) {
      missing.emplace_back(id, e.what());
    }
  }
  if (missing.empty()) return;
  std::string others;
  for (size_t i = 1; i < missing.size() && i <= 5; ++i) others += (i > 1 ? ", " : "") + shortPrefix(missing[i].first);
  if (missing.size() > 6) others += " and " + std::to_string(missing.size() - 6) + " more";
  throw InvalidArgument(std::to_string(missing.size()) + " of " + std::to_string(unique.size()) +
                        " scene(s) of the episodes are missing (the run refuses them before its first episode): " +
                        missing.front().second + (others.empty() ? "" : "; also missing: " + others));
}

}  // namespace

json dryRunEstimate(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                    const std::string& episodes_option, size_t shard, size_t shards, const std::string& episode_ids) {
  const executive::AonavConfig& config = *arms.front().second;
  if (episodes_option.empty()) {
    requireScenes(config, {config.scene});  // the run generates its episodes in it
    // Generated episodes are not generated by a dry run: --episode-ids keeps at most its ids' count
    // of them (the file is still read and checked).
    size_t all = static_cast<size_t>(config.run_episodes);
    if (!episode_ids.empty()) all = std::min(all, sim::readEpisodeIds(episode_ids).ids.size());
    return estimateCost(arms, {}, all / shards + (shard < all % shards ? 1 : 0));
  }
  const sim::EpisodeSet set =
      withEpisodeIds(sim::readEpisodes(episodes_option, config.max_episode_file_bytes), episode_ids, episodes_option);
  requireSceneFrames(set, config, episodes_option);
  const std::vector<const sim::Episode*> mine = shardEpisodes(set, shard, shards);  // as runArm picks them
  std::vector<std::string> scene_ids;
  for (const sim::Episode* e : mine) scene_ids.push_back(e->scene_id);
  requireScenes(config, scene_ids);
  if (mine.empty()) return estimateCost(arms, {}, 0);
  return estimateCost(arms, mine, mine.size());
}

executive::AonavConfig runConfig(const std::string& config_file, std::vector<std::string> sets) {
  executive::AonavConfig config = executive::loadConfig(config_file, sets);
  // As in compare: with a model, every answer is kept in DIR/cassette.jsonl, so a rerun of finished
  // decisions (an interrupted episode, a budget stop) asks nothing again.
  const auto model = [](const std::string& p) { return p == "openai" || p == "gemini" || p == "replay"; };
  if ((model(config.low.provider) || model(config.high.provider)) && config.cassette_mode == "off") {
    sets.push_back("llm.cassette.mode=replay_or_record");
    config = executive::loadConfig(config_file, sets);
  }
  return config;
}

}  // namespace aonav::evaluation
