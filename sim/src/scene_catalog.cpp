// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/scene_catalog.hpp"

#include <filesystem>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim {

namespace fs = std::filesystem;

namespace {

constexpr const char* kHabitatPrefix = "data/scene_datasets/";

std::string withoutHabitatPrefix(const std::string& scene_id) {
  const std::string prefix = kHabitatPrefix;
  return scene_id.rfind(prefix, 0) == 0 ? scene_id.substr(prefix.size()) : scene_id;
}

}  // namespace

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

bool isHabitatDatasetSceneId(const std::string& scene_id) {
  const std::string id = withoutHabitatPrefix(scene_id);
  for (const char* dataset : {"mp3d/", "hm3d/", "gibson/"}) {
    if (id.rfind(dataset, 0) == 0) return true;
  }
  return false;
}

std::string sceneScanName(const std::string& scene_id) {
  std::string name = fs::path(scene_id).filename().string();
  const size_t dot = name.find('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

}  // namespace aonav::sim
