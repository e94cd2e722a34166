// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "aonav/common/scene_loading.hpp"
#include "aonav/sim/mesh_loader.hpp"

namespace aonav::sim {

/// Where an episode's `scene_id` lies under a scene dataset folder, resolved as habitat-lab does
/// (PointNavDatasetV1 / VLN-CE): a leading "data/scene_datasets/" is dropped and the rest joined to
/// `scenes_dir` ("mp3d/{scan}/{scan}.glb", "hm3d/val/00800-X/X.basis.glb", "gibson/Name.glb", or any
/// relative mesh path). When that file is missing, the dataset folder itself may have been given
/// (".../mp3d" rather than its parent): the id without its first folder is tried next.
/// @throws InvalidArgument naming the scene_id, `scenes_dir` and every path tried.
std::string resolveSceneId(const std::string& scene_id, const std::string& scenes_dir);

/// The paths resolveSceneId tries, in order (without looking at the disk).
std::vector<std::string> sceneIdCandidates(const std::string& scene_id, const std::string& scenes_dir);

// Habitat's dataset ids (y up) and how their meshes load: common's (scene_loading.hpp), since the
// runtime's configuration resolves sim.up = auto with them.
using aonav::isHabitatDatasetSceneId;
using aonav::sceneLoadParams;

/// The scan name of a Habitat scene id: "17DRP5sb8fy" for "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb"
/// (the file name without its extensions: ".basis.glb" counts as one).
std::string sceneScanName(const std::string& scene_id);

/// The episodes one shard runs, as indices into `scene_ids` (the scene_id of each episode, in file
/// order), in the order to run them: grouped by scene (scenes in order of first appearance, episodes
/// in file order within a scene), so that each scene is loaded once. When there are at least
/// `shards` scenes, whole scenes go to shards greedily: largest episode count first (ties by scene
/// id), each to the shard with the fewest episodes so far (ties: the lower shard), so no scene is
/// loaded by two shards. With fewer scenes than shards (a single-scene file), whole scenes would
/// leave shards idle: the grouped episodes are dealt round-robin instead (position k to shard k % N).
/// Deterministic given the list. Requires shard < shards.
std::vector<size_t> shardEpisodesByScene(const std::vector<std::string>& scene_ids, size_t shard, size_t shards);

/// One scene's share of a shard when every scene has the same number of items: the items
/// first, first + step, ... below end (none when first >= end).
struct ShardShare {
  size_t first = 0;
  size_t step = 1;
  size_t end = 0;
  size_t count() const { return first >= end ? 0 : (end - first + step - 1) / step; }
  bool contains(size_t i) const { return i >= first && i < end && (i - first) % step == 0; }
};

/// shardEpisodesByScene for `scenes` (distinct ids, in order) of `per_scene` items each, without
/// listing the scenes x per_scene items: the same assignment (whole scenes, largest first to the
/// least loaded shard, when there are at least as many scenes as shards; else items dealt round-robin
/// in order), as one ShardShare per scene, in O(scenes) memory. @throws InvalidArgument when two
/// scene ids are equal.
std::vector<ShardShare> shardEqualScenes(const std::vector<std::string>& scenes, size_t per_scene, size_t shard,
                                         size_t shards);

}  // namespace aonav::sim
