// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <string>

namespace aonav {

// How scenes and episode files load (config section sim): plain parameters that the runtime's
// configuration holds and the simulator (sim/, which keeps these names) loads with.

/// Which axis of a scene file points up.
enum class UpAxis {
  kY,  ///< Habitat / MP3D GLB, glTF
  kZ,  ///< scans such as Replica, SketchUp/COLLADA exports
};

/// Parses "y" | "z". @throws InvalidArgument.
UpAxis parseUpAxis(const std::string& name);

struct MeshLoadParams {
  UpAxis up = UpAxis::kZ;
  double scale = 1.0;  ///< file units to metres (0.0254 for inches, 0.01 for cm), in (0, 1000]
  /// Largest scene file (bytes); config sim.max_mesh_bytes. An HM3D GLB is 100-300 MB.
  std::uint64_t max_file_bytes = 2ull << 30;
  /// Most vertices (counting every instanced copy); config sim.max_mesh_vertices, at most 2^32 - 1.
  std::uint64_t max_vertices = 50'000'000;
  /// Most triangles (counting every instanced copy); config sim.max_mesh_triangles.
  std::uint64_t max_triangles = 50'000'000;
  /// Most texels of a scene's base colour textures, every distinct texture used counted once (3 bytes
  /// each in memory); config sim.max_texture_pixels. Checked against each image's header before it is
  /// decoded.
  std::uint64_t max_texture_pixels = 1ull << 29;
  /// Receives each warning (a texture missing or unreadable, whose material colour is used instead).
  /// When empty, warnings go to stderr as "aonav: warning: ...".
  std::function<void(const std::string&)> warn;
  /// @throws InvalidArgument naming the field (by its config key for the limits).
  void validate() const;
};

/// `scene_id` without Habitat's "data/scene_datasets/" prefix (unchanged when it has none).
std::string withoutHabitatPrefix(const std::string& scene_id);

/// True for scene ids of Habitat's datasets (mp3d/, hm3d/, gibson/, after the optional
/// "data/scene_datasets/" prefix), whose GLB files are y-up.
bool isHabitatDatasetSceneId(const std::string& scene_id);

/// How the mesh of `scene_id` loads: `base`, with y up for a Habitat dataset id when the up axis is
/// automatic (`up_auto`: sim.up auto, or metrics without --up), as Habitat's GLBs are y up.
MeshLoadParams sceneLoadParams(const std::string& scene_id, MeshLoadParams base, bool up_auto);

/// Default limit on an episode or ground-truth file's bytes after gunzip (config
/// sim.max_episode_file_bytes): 1 GiB, about 1000 times R2R-CE val_seen (1.0 MB inflated).
inline constexpr std::uint64_t kDefaultMaxEpisodeFileBytes = 1ull << 30;

/// Most scenes a run holds loaded at once (config sim.max_cached_scenes is in [1, this]).
inline constexpr int kMaxCachedScenes = 64;

}  // namespace aonav
