// SPDX-License-Identifier: Apache-2.0
#include "aonav/distill/label_scenes.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>
#include <system_error>
#include <utility>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/distill/label_records.hpp"
#include "aonav/sim/scene_catalog.hpp"

namespace aonav::distill {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// The entries of `folder` sorted by name (so the walk does not depend on the order the file system
// lists them in); a folder that cannot be listed has none, unless it is DIR itself.
std::vector<fs::path> sortedEntries(const fs::path& folder, const std::string& dir, bool is_dir) {
  std::vector<fs::path> entries;
  std::error_code ec;
  for (auto it = fs::directory_iterator(folder, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    entries.push_back(it->path());
  }
  if (ec && is_dir) throwInvalid("--scenes-dir", dir, "cannot be listed: " + ec.message());
  std::sort(entries.begin(), entries.end());
  return entries;
}

}  // namespace

bool isSceneMesh(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  static const std::set<std::string> kMeshes = {".glb", ".gltf", ".ply", ".obj", ".dae", ".off"};
  // Habitat's semantic meshes (MP3D's X_semantic.ply, HM3D's X.semantic.glb) are not scenes to walk
  // in.
  return kMeshes.count(ext) && file.filename().string().find("semantic") == std::string::npos;
}

std::string datasetFolder(const std::string& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  return p.string();
}

std::vector<LabelScene> scenesUnder(const std::string& dir, const std::string& out) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throwInvalid("--scenes-dir", dir, "no such folder");
  if (!fs::is_directory(dir, ec))
    throwInvalid("--scenes-dir", dir, "is a file, not a folder (give --scene FILE for one mesh)");
  struct stat root {};
  if (::stat(dir.c_str(), &root) != 0)
    throwInvalid("--scenes-dir", dir, std::string("cannot be read: ") + std::strerror(errno));
  std::set<std::pair<dev_t, ino_t>> visited = {{root.st_dev, root.st_ino}};
  // A depth-first walk in sorted order, with an explicit stack (a deep tree cannot overflow it).
  struct Folder {
    std::vector<fs::path> entries;
    size_t next = 0;
  };
  std::vector<Folder> stack;
  stack.push_back({sortedEntries(dir, dir, true)});
  std::vector<LabelScene> scenes;
  while (!stack.empty()) {
    if (stack.back().next == stack.back().entries.size()) {
      stack.pop_back();
      continue;
    }
    const fs::path path = stack.back().entries[stack.back().next++];
    struct stat entry {};
    if (::stat(path.c_str(), &entry) != 0) continue;  // a broken link
    if (S_ISDIR(entry.st_mode)) {
      if (visited.insert({entry.st_dev, entry.st_ino}).second)
        stack.push_back({sortedEntries(path, dir, false)});
      continue;
    }
    if (!S_ISREG(entry.st_mode) || !isSceneMesh(path)) continue;
    std::error_code entry_ec;
    const fs::path real = fs::canonical(path, entry_ec);
    if (entry_ec) continue;
    LabelScene scene;
    scene.real = real.string();
    // The path as walked (through links, never resolving them): always inside DIR and OUT/scenes.
    scene.rel = path.lexically_relative(dir).generic_string();
    if (scene.rel.empty() || *fs::path(scene.rel).begin() == "..") continue;
    scene.source = path.string();
    // An id as Habitat's episodes name it: the dataset folder itself given (".../mp3d") counts too.
    const std::string under_parent = (fs::path(dir).filename() / scene.rel).generic_string();
    scene.scene_id =
        !sim::isHabitatDatasetSceneId(scene.rel) && sim::isHabitatDatasetSceneId(under_parent)
            ? under_parent
            : scene.rel;
    scene.folder = (fs::path(out) / "scenes" / scene.rel).string();
    scenes.push_back(std::move(scene));
  }
  if (scenes.empty()) {
    throwInvalid("--scenes-dir", dir,
                 "holds no scene mesh (.glb, .gltf, .ply, .obj, .dae or .off, at any depth; names "
                 "with \"semantic\" are left out)");
  }
  std::sort(scenes.begin(), scenes.end(),
            [](const LabelScene& a, const LabelScene& b) { return a.rel < b.rel; });
  // The same mesh reached by two paths (a file link, a second folder link) is one scene: the first
  // path in sorted order.
  std::set<std::string> files;
  scenes.erase(std::remove_if(scenes.begin(), scenes.end(),
                              [&](const LabelScene& s) { return !files.insert(s.real).second; }),
               scenes.end());
  return scenes;
}

void checkSceneList(const std::vector<LabelScene>& scenes, const std::string& dir,
                    const std::string& out) {
  json wanted = {{"scenes_dir", dir}, {"scenes", json::array()}};
  for (const LabelScene& s : scenes)
    wanted["scenes"].push_back({{"rel", s.rel}, {"scene_id", s.scene_id}});
  const std::string file = (fs::path(out) / kScenesFile).string();
  if (fs::is_regular_file(file)) {
    const json saved = readSmallJson(file);
    if (saved != wanted) {
      throw InvalidArgument(
          file + ": the labels in " + out + " were made over another scene list (" +
          shortPrefix(saved.is_object() ? saved.value("scenes_dir", json()).dump() : "?") + ", " +
          std::to_string(saved.is_object() && saved.contains("scenes") ? saved["scenes"].size()
                                                                       : 0) +
          " scenes) than --scenes-dir " + dir + " (" + std::to_string(scenes.size()) +
          " scenes); label into a new --out");
    }
    return;
  }
  writeTextFileAtomic(file, wanted.dump(1) + "\n");
}

std::vector<std::string> labelsFilesOf(const std::string& path) {
  if (!fs::is_directory(path)) return {path};
  const fs::path list = fs::path(path) / kScenesFile;
  if (!fs::is_regular_file(list)) return {(fs::path(path) / "labels.jsonl").string()};
  const json saved = readSmallJson(list.string());
  if (!saved.is_object() || !saved.contains("scenes") || !saved["scenes"].is_array()) {
    throw InvalidArgument(list.string() + ": not a scene list written by aonav pseudolabels");
  }
  std::vector<std::string> files;
  for (const json& s : saved["scenes"]) {
    if (!s.is_object() || !s.contains("rel") || !s["rel"].is_string()) {
      throw InvalidArgument(list.string() + ": a scene without \"rel\"");
    }
    const std::string file =
        (fs::path(path) / "scenes" / s["rel"].get<std::string>() / "labels.jsonl").string();
    if (fs::is_regular_file(file)) files.push_back(file);
  }
  return files;
}

}  // namespace aonav::distill
