// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace aonav::distill {

/// One scene of a labelling run: `--scene` (its folder is OUT itself) or a mesh under
/// `--scenes-dir` (its folder is OUT/scenes/REL, REL its path under the dataset folder).
struct LabelScene {
  std::string rel;       ///< path under --scenes-dir; "" for --scene
  std::string source;    ///< what sim::Scene::load opens (records' "scene")
  std::string scene_id;  ///< for the up axis: a Habitat dataset id ("mp3d/X/X.glb") loads y up
                         ///< under sim.up auto
  std::string folder;    ///< its labels.jsonl and locations.json
  std::string real;      ///< the file, links resolved (two paths to one mesh are one scene)
};

/// OUT/scenes.json: the scene list of a multi-scene labels folder.
inline constexpr const char* kScenesFile = "scenes.json";

/// A mesh file to label: .glb .gltf .ply .obj .dae .off (any case), not Habitat's semantic meshes
/// (names holding "semantic").
bool isSceneMesh(const std::filesystem::path& file);

/// The dataset folder as one spelling: absolute, normalised, without a trailing separator (so that
/// "ds", "./ds/" and "/abs/ds" are the same folder, and ".../mp3d/" still names the dataset mp3d).
std::string datasetFolder(const std::string& dir);

/// The scenes under `dir` (datasetFolder's spelling), every mesh file at any depth, sorted by
/// relative path, each with its folder under `out`. Folder symlinks are followed (Habitat's
/// data/scene_datasets/mp3d is often one), and each real folder (device and inode) is walked once,
/// under its first path in sorted order: a link loop ends, and a folder reached by many paths costs
/// one listing. The same mesh reached by two paths is one scene (the first path).
/// @throws InvalidArgument naming --scenes-dir when it is missing, a file, unreadable or holds no
/// mesh.
std::vector<LabelScene> scenesUnder(const std::string& dir, const std::string& out);

/// Writes OUT/scenes.json the first time; a rerun over another scene list is refused.
/// @throws InvalidArgument naming the file and both lists' sizes.
void checkSceneList(const std::vector<LabelScene>& scenes, const std::string& dir,
                    const std::string& out);

/// The labels files a LABELS argument names: a labels.jsonl, a `--scene` folder (its labels.jsonl),
/// or a `--scenes-dir` folder (the labels.jsonl of each scene its scenes.json lists that has one).
/// @throws InvalidArgument for a scenes.json that is not a scene list.
std::vector<std::string> labelsFilesOf(const std::string& path);

}  // namespace aonav::distill
