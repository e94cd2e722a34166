// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/scene_cache.hpp"

#include "aonav/common/demand.hpp"
#include "aonav/common/errors.hpp"

namespace aonav::sim {

SceneCache::SceneCache(int max_scenes, Loader loader) : loader_(std::move(loader)) {
  requireParam(max_scenes >= 1 && max_scenes <= kMaxScenes, "sim.max_cached_scenes", max_scenes,
               "must be in [1, " + std::to_string(kMaxScenes) + "]");
  max_scenes_ = static_cast<size_t>(max_scenes);
  if (!loader_) {
    loader_ = [](const std::string& source, const MeshLoadParams& load) { return Scene::load(source, load); };
  }
}

std::shared_ptr<const Scene> SceneCache::get(const std::string& source, const MeshLoadParams& load) {
  for (auto it = entries_.begin(); it != entries_.end(); ++it) {
    if (it->source == source && it->up == load.up && it->scale == load.scale) {
      entries_.splice(entries_.begin(), entries_, it);
      return entries_.front().scene;
    }
  }
  // Dropped before loading the next one, so that at most max_scenes are held by the cache at once.
  if (entries_.size() >= max_scenes_) entries_.pop_back();
  std::shared_ptr<const Scene> scene = loader_(source, load);
  ++loads_;
  AONAV_DEMAND(scene != nullptr, "a scene loader returned no scene");
  entries_.push_front({source, load.up, load.scale, scene});
  return scene;
}

}  // namespace aonav::sim
