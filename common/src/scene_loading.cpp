// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/scene_loading.hpp"

#include <cmath>

#include "aonav/common/errors.hpp"

namespace aonav {

UpAxis parseUpAxis(const std::string& name) {
  if (name == "y") return UpAxis::kY;
  if (name == "z") return UpAxis::kZ;
  throwInvalid("up", name, "expected y or z");
}

void MeshLoadParams::validate() const {
  requireParam(std::isfinite(scale) && scale > 0.0 && scale <= 1000.0, "scale", scale,
               "must be in (0, 1000]");
  requireParam(max_file_bytes > 0, "sim.max_mesh_bytes", max_file_bytes, "must be positive");
  requireParam(max_vertices > 0 && max_vertices <= 0xffffffffull, "sim.max_mesh_vertices", max_vertices,
               "must be in [1, 2^32 - 1]");
  requireParam(max_triangles > 0, "sim.max_mesh_triangles", max_triangles, "must be positive");
  requireParam(max_texture_pixels > 0, "sim.max_texture_pixels", max_texture_pixels, "must be positive");
}

std::string withoutHabitatPrefix(const std::string& scene_id) {
  const std::string prefix = "data/scene_datasets/";
  return scene_id.rfind(prefix, 0) == 0 ? scene_id.substr(prefix.size()) : scene_id;
}

bool isHabitatDatasetSceneId(const std::string& scene_id) {
  const std::string id = withoutHabitatPrefix(scene_id);
  for (const char* dataset : {"mp3d/", "hm3d/", "gibson/"}) {
    if (id.rfind(dataset, 0) == 0) return true;
  }
  return false;
}

MeshLoadParams sceneLoadParams(const std::string& scene_id, MeshLoadParams base, bool up_auto) {
  if (up_auto && isHabitatDatasetSceneId(scene_id)) base.up = UpAxis::kY;
  return base;
}

}  // namespace aonav
