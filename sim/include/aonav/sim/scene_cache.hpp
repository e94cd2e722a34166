// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <functional>
#include <list>
#include <memory>
#include <string>

#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {

/// Scenes loaded on demand and kept for reuse, at most `max_scenes` at a time (config
/// sim.max_cached_scenes): loading one more drops the least recently used. The bound counts scenes,
/// not bytes: a loaded scene holds its mesh, Embree BVH, navmesh and collision grid, several times
/// the size of its file (an MP3D scan takes a few hundred MB to 1 GB). A dropped scene is freed when
/// the last caller holding it lets go. Not thread-safe: one cache per thread.
class SceneCache {
 public:
  /// Builds a scene from a source (a mesh file or "builtin:K") and its load parameters.
  using Loader = std::function<std::shared_ptr<const Scene>(const std::string& source, const MeshLoadParams& load)>;

  /// @param max_scenes in [1, kMaxScenes]. @param loader Scene::load (2 threads) when empty.
  /// @throws InvalidArgument naming sim.max_cached_scenes.
  explicit SceneCache(int max_scenes, Loader loader = {});

  /// The scene of `source` loaded with `load` (the key is the source, the up axis and the scale):
  /// from the cache, else loaded now. When the cache is full its least recently used scene is
  /// dropped before the load (so at most max_scenes are held during it). Loader errors propagate.
  std::shared_ptr<const Scene> get(const std::string& source, const MeshLoadParams& load);

  /// How many times the loader ran.
  size_t loads() const { return loads_; }
  /// Scenes held now.
  size_t size() const { return entries_.size(); }

  static constexpr int kMaxScenes = kMaxCachedScenes;

 private:
  struct Entry {
    std::string source;
    UpAxis up;
    double scale;
    std::shared_ptr<const Scene> scene;
  };
  size_t max_scenes_;
  Loader loader_;
  std::list<Entry> entries_;  // most recently used first
  size_t loads_ = 0;
};

}  // namespace aonav::sim
