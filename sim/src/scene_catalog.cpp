// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/scene_catalog.hpp"

#include <algorithm>
#include <filesystem>
#include <map>

#include "aonav/common/demand.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim {

namespace fs = std::filesystem;

std::vector<std::string> sceneIdCandidates(const std::string& scene_id, const std::string& scenes_dir) {
  const fs::path id = fs::path(withoutHabitatPrefix(scene_id)).lexically_normal();
  std::vector<std::string> out;
  if (id.is_absolute()) {
    out.push_back(id.string());
    return out;
  }
  out.push_back((fs::path(scenes_dir) / id).string());
  // Without its first folder: `scenes_dir` named the dataset folder itself (".../mp3d").
  auto part = id.begin();
  if (part != id.end() && std::next(part) != id.end()) {
    fs::path rest;
    for (++part; part != id.end(); ++part) rest /= *part;
    out.push_back((fs::path(scenes_dir) / rest).string());
  }
  return out;
}

std::string resolveSceneId(const std::string& scene_id, const std::string& scenes_dir) {
  if (scene_id.empty()) throw InvalidArgument("scene_id is empty: no scene to resolve under " + scenes_dir);
  const fs::path id = fs::path(withoutHabitatPrefix(scene_id)).lexically_normal();
  // A relative id must stay inside the dataset folder.
  if (!id.is_absolute() && !id.empty() && *id.begin() == "..") {
    throw InvalidArgument("scene_id \"" + shortPrefix(scene_id) + "\" leaves sim.scenes_dir " + scenes_dir);
  }
  const std::vector<std::string> tried = sceneIdCandidates(scene_id, scenes_dir);
  for (const std::string& path : tried) {
    std::error_code error;
    if (fs::is_regular_file(path, error)) return path;
  }
  std::string list;
  for (const std::string& path : tried) list += (list.empty() ? "" : ", ") + path;
  throw InvalidArgument("scene_id \"" + shortPrefix(scene_id) + "\": no mesh under sim.scenes_dir " + scenes_dir +
                        " (tried " + list + ")");
}

std::string sceneScanName(const std::string& scene_id) {
  std::string name = fs::path(scene_id).filename().string();
  const size_t dot = name.find('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

std::vector<size_t> shardEpisodesByScene(const std::vector<std::string>& scene_ids, size_t shard, size_t shards) {
  AONAV_DEMAND(shard < shards, "shard index out of range");
  // Scenes in order of first appearance, each with its episodes in file order.
  std::vector<std::string> scenes;
  std::map<std::string, std::vector<size_t>> episodes_of;
  for (size_t i = 0; i < scene_ids.size(); ++i) {
    auto& list = episodes_of[scene_ids[i]];
    if (list.empty()) scenes.push_back(scene_ids[i]);
    list.push_back(i);
  }
  std::vector<size_t> out;
  if (scenes.size() < shards) {
    size_t position = 0;
    for (const std::string& scene : scenes) {
      for (const size_t i : episodes_of[scene]) {
        if (position++ % shards == shard) out.push_back(i);
      }
    }
    return out;
  }
  std::vector<std::string> largest_first = scenes;
  std::stable_sort(largest_first.begin(), largest_first.end(), [&](const std::string& a, const std::string& b) {
    const size_t na = episodes_of[a].size(), nb = episodes_of[b].size();
    return na != nb ? na > nb : a < b;
  });
  std::vector<size_t> load(shards, 0);
  std::map<std::string, size_t> shard_of;
  for (const std::string& scene : largest_first) {
    const size_t to = static_cast<size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    load[to] += episodes_of[scene].size();
    shard_of[scene] = to;
  }
  for (const std::string& scene : scenes) {
    if (shard_of[scene] != shard) continue;
    const auto& list = episodes_of[scene];
    out.insert(out.end(), list.begin(), list.end());
  }
  return out;
}

std::vector<ShardShare> shardEqualScenes(const std::vector<std::string>& scenes, size_t per_scene, size_t shard,
                                         size_t shards) {
  AONAV_DEMAND(shard < shards, "shard index out of range");
  std::vector<ShardShare> out(scenes.size());
  if (scenes.size() < shards) {
    // Round-robin over the items in order: item i of scene s is at position s * per_scene + i.
    for (size_t s = 0; s < scenes.size(); ++s) {
      const size_t offset = (s * per_scene) % shards;
      out[s].first = (shard + shards - offset) % shards;
      out[s].step = shards;
      out[s].end = per_scene;
    }
    return out;
  }
  // Equal sizes: largest first is by name, and the least loaded shard cycles 0, 1, ..., shards - 1.
  std::vector<size_t> order(scenes.size());
  for (size_t s = 0; s < order.size(); ++s) order[s] = s;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scenes[a] < scenes[b]; });
  for (size_t k = 0; k < order.size(); ++k) {
    if (k > 0 && scenes[order[k]] == scenes[order[k - 1]]) {
      throw InvalidArgument("scene \"" + scenes[order[k]] + "\" is listed twice");
    }
    if (k % shards == shard) out[order[k]].end = per_scene;  // first 0, step 1
  }
  return out;
}

}  // namespace aonav::sim
