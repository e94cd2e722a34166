// SPDX-License-Identifier: Apache-2.0
// Resolving an episode's scene_id under a scene dataset folder, as habitat-lab does.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/scene_catalog.hpp"
#include "support/file_size_cap.hpp"

namespace aonav::sim {
namespace {

namespace fs = std::filesystem;

void touch(const fs::path& file) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << "x";
}

class SceneCatalog : public testing::ScratchFolderTest {
 protected:
  SceneCatalog() : ScratchFolderTest("aonav_scene_catalog") {}
  const fs::path& scratch() const { return folder_; }
};

TEST_F(SceneCatalog, ResolvesHabitatIdsUnderTheDatasetsFolderOrTheDatasetFolderItself) {
  const fs::path root = scratch() / "scene_datasets";
  touch(root / "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb");
  EXPECT_EQ(resolveSceneId("mp3d/17DRP5sb8fy/17DRP5sb8fy.glb", root.string()),
            (root / "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb").string());
  // habitat-lab drops this prefix before joining SCENES_DIR.
  EXPECT_EQ(resolveSceneId("data/scene_datasets/mp3d/17DRP5sb8fy/17DRP5sb8fy.glb", root.string()),
            (root / "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb").string());
  // The user gave .../mp3d itself.
  EXPECT_EQ(resolveSceneId("mp3d/17DRP5sb8fy/17DRP5sb8fy.glb", (root / "mp3d").string()),
            (root / "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb").string());
}

TEST_F(SceneCatalog, AMissingSceneNamesTheIdTheFolderAndEveryPathTried) {
  const fs::path root = scratch() / "scene_datasets";
  fs::create_directories(root);
  try {
    resolveSceneId("mp3d/zsNo4HB9uLZ/zsNo4HB9uLZ.glb", root.string());
    FAIL() << "resolved a missing scene";
  } catch (const InvalidArgument& e) {
    const std::string why = e.what();
    EXPECT_NE(why.find("mp3d/zsNo4HB9uLZ/zsNo4HB9uLZ.glb"), std::string::npos) << why;
    EXPECT_NE(why.find("sim.scenes_dir"), std::string::npos) << why;
    EXPECT_NE(why.find((root / "zsNo4HB9uLZ/zsNo4HB9uLZ.glb").string()), std::string::npos) << why;
  }
  EXPECT_THROW(resolveSceneId("../../etc/passwd", root.string()), InvalidArgument);
  EXPECT_THROW(resolveSceneId("", root.string()), InvalidArgument);
  fs::create_directories(root / "mp3d/folder.glb");  // a folder is no mesh
  EXPECT_THROW(resolveSceneId("mp3d/folder.glb", root.string()), InvalidArgument);
}

TEST(SceneIds, DatasetsAndScanNames) {
  EXPECT_TRUE(isHabitatDatasetSceneId("mp3d/17DRP5sb8fy/17DRP5sb8fy.glb"));
  EXPECT_TRUE(isHabitatDatasetSceneId("data/scene_datasets/hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"));
  EXPECT_TRUE(isHabitatDatasetSceneId("gibson/Allensville.glb"));
  EXPECT_FALSE(isHabitatDatasetSceneId("meshes/home.dae"));
  EXPECT_FALSE(isHabitatDatasetSceneId("builtin:1"));
  EXPECT_EQ(sceneScanName("mp3d/17DRP5sb8fy/17DRP5sb8fy.glb"), "17DRP5sb8fy");
  EXPECT_EQ(sceneScanName("hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"), "TEEsavR23oF");
}

}  // namespace
}  // namespace aonav::sim
