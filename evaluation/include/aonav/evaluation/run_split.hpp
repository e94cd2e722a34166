// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/config.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/mesh_loader.hpp"

namespace aonav::evaluation {

/// The configuration `aonav run --config FILE --set ...` runs with: loadConfig, and with a model a
/// cassette (llm.cassette.mode off becomes replay_or_record).
executive::AonavConfig runConfig(const std::string& config_file, std::vector<std::string> sets);

/// "i/N" of --shard: two decimal integers, 0 <= i < N. @throws InvalidArgument naming --shard.
std::pair<size_t, size_t> parseShard(const std::string& text);

/// This shard's episodes of `set` in run order: grouped by scene, whole scenes to a shard
/// (sim::shardEpisodesByScene), without the (episode_id, `arm`) pairs `done` holds.
std::vector<const sim::Episode*> shardEpisodes(const sim::EpisodeSet& set, size_t shard, size_t shards,
                                               const std::set<std::pair<std::string, std::string>>& done = {},
                                               const std::string& arm = "");

/// Where an episode's scene comes from and how it is loaded.
struct SceneSource {
  std::string source;         ///< builtin:K or a mesh file
  sim::MeshLoadParams load;   ///< executive::sceneLoadFor (y up for Habitat ids under sim.up auto)
};
/// The scene of an episode's `scene_id`: builtin:K; with sim.scenes_dir, sim::resolveSceneId under
/// it; else sim.scene when the id names it (same path or file name), else the id itself when it is
/// an existing mesh file (absolute or relative to the current folder).
/// @throws InvalidArgument naming the scene_id and how to give its mesh.
SceneSource sceneSourceFor(const std::string& scene_id, const executive::AonavConfig& config);

/// The episodes of `set` that runArm would run for `config` in `out` (not finished there, this shard).
std::vector<const sim::Episode*> episodesToRun(const executive::AonavConfig& config, const sim::EpisodeSet& set,
                                               const std::string& out, size_t shard, size_t shards);
/// The `--dry-run` answer of run and compare: the estimate of estimateCost() for the episodes of
/// `episodes_option` (read, not run; kept to `episode_ids` when given) or `config`'s run.episodes
/// generated ones (not generated). Every scene of those episodes (or sim.scene, for generated
/// ones) is resolved first, as the run resolves them before its first episode.
/// @throws InvalidArgument naming the missing scenes (the count, the first one's reason, the others' ids).
nlohmann::json dryRunEstimate(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                              const std::string& episodes_option, size_t shard, size_t shards,
                              const std::string& episode_ids = "");
/// @throws InvalidArgument naming `file`, the scene and the field when the set's scene_load (how
/// its scenes were loaded when the episodes were made) differs from how `config` loads a scene.
void requireSceneFrames(const sim::EpisodeSet& set, const executive::AonavConfig& config, const std::string& file);
/// The episodes of a run: the given file, those saved in `out`, or newly generated (and saved, with
/// the scale and up axis of their scene); a file's scene_load is checked (requireSceneFrames).
sim::EpisodeSet episodesFor(const executive::AonavConfig& config, const std::string& file, const std::string& out);
/// `set` kept to the ids of `ids_file` (--episode-ids), or whole when it is "". `episodes_name`
/// names the episode file in errors. @throws InvalidArgument naming the id file, line and id.
sim::EpisodeSet withEpisodeIds(sim::EpisodeSet set, const std::string& ids_file, const std::string& episodes_name);

}  // namespace aonav::evaluation
