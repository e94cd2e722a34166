// SPDX-License-Identifier: Apache-2.0
// Resolving an episode's scene_id under a scene dataset folder, as habitat-lab does.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/scene_catalog.hpp"
#include "support/scratch_folder.hpp"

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

// Scenes A x5, B x3, C x3, D x1, interleaved; first appearance B, A, C, D.
const std::vector<std::string> kInterleaved = {"B", "A", "C", "A", "D", "B", "A", "C", "A", "B", "C", "A"};

TEST(ShardEpisodesByScene, OneShardRunsEveryEpisodeGroupedBySceneInOrderOfFirstAppearance) {
  EXPECT_EQ(shardEpisodesByScene(kInterleaved, 0, 1),
            (std::vector<size_t>{0, 5, 9, 1, 3, 6, 8, 11, 2, 7, 10, 4}));
}

TEST(ShardEpisodesByScene, WholeScenesGoLargestFirstToTheShardWithFewestEpisodes) {
  // A(5) -> 0; B(3) -> 1 (B before C: tie by id); C(3) -> 1 (3 < 5); D(1) -> 0 (5 < 6).
  EXPECT_EQ(shardEpisodesByScene(kInterleaved, 0, 2), (std::vector<size_t>{1, 3, 6, 8, 11, 4}));
  EXPECT_EQ(shardEpisodesByScene(kInterleaved, 1, 2), (std::vector<size_t>{0, 5, 9, 2, 7, 10}));
  // A -> 0, B -> 1, C -> 2, D -> 1 (shards 1 and 2 tie at 3 episodes: the lower one).
  EXPECT_EQ(shardEpisodesByScene(kInterleaved, 0, 3), (std::vector<size_t>{1, 3, 6, 8, 11}));
  EXPECT_EQ(shardEpisodesByScene(kInterleaved, 1, 3), (std::vector<size_t>{0, 5, 9, 4}));
  EXPECT_EQ(shardEpisodesByScene(kInterleaved, 2, 3), (std::vector<size_t>{2, 7, 10}));
}

TEST(ShardEpisodesByScene, FewerScenesThanShardsDealsTheGroupedEpisodesRoundRobin) {
  const std::vector<std::string> one_scene(5, "builtin:1");
  EXPECT_EQ(shardEpisodesByScene(one_scene, 0, 2), (std::vector<size_t>{0, 2, 4}));
  EXPECT_EQ(shardEpisodesByScene(one_scene, 1, 2), (std::vector<size_t>{1, 3}));
  // Grouped order X0 X2 Y1 Y3, positions dealt to shards 0 1 2 0.
  const std::vector<std::string> two_scenes = {"X", "Y", "X", "Y"};
  EXPECT_EQ(shardEpisodesByScene(two_scenes, 0, 3), (std::vector<size_t>{0, 3}));
  EXPECT_EQ(shardEpisodesByScene(two_scenes, 1, 3), (std::vector<size_t>{2}));
  EXPECT_EQ(shardEpisodesByScene(two_scenes, 2, 3), (std::vector<size_t>{1}));
  EXPECT_TRUE(shardEpisodesByScene({}, 0, 2).empty());
}

TEST(ShardEpisodesByScene, ShardsCoverEveryEpisodeOnceAndNoSceneIsInTwoShards) {
  std::mt19937 rng(7);
  for (int sample = 0; sample < 200; ++sample) {
    const size_t scenes = 1 + rng() % 12, shards = 1 + rng() % 6, episodes = rng() % 80;
    std::vector<std::string> ids;
    for (size_t i = 0; i < episodes; ++i) ids.push_back("s" + std::to_string(rng() % scenes));
    const size_t distinct = std::set<std::string>(ids.begin(), ids.end()).size();
    std::vector<int> seen(episodes, 0);
    std::map<std::string, std::set<size_t>> shards_of_scene;
    std::vector<size_t> sizes;
    for (size_t shard = 0; shard < shards; ++shard) {
      const auto mine = shardEpisodesByScene(ids, shard, shards);
      EXPECT_EQ(mine, shardEpisodesByScene(ids, shard, shards)) << "not deterministic";
      sizes.push_back(mine.size());
      for (const size_t i : mine) {
        ASSERT_LT(i, episodes);
        ++seen[i];
        shards_of_scene[ids[i]].insert(shard);
      }
    }
    for (size_t i = 0; i < episodes; ++i) EXPECT_EQ(seen[i], 1) << "sample " << sample << ", episode " << i;
    if (distinct >= shards) {
      for (const auto& [scene, in] : shards_of_scene) EXPECT_EQ(in.size(), 1u) << "sample " << sample << ", " << scene;
    } else {
      // Round-robin: shard sizes differ by at most one.
      EXPECT_LE(*std::max_element(sizes.begin(), sizes.end()) - *std::min_element(sizes.begin(), sizes.end()), 1u);
    }
  }
}

// Issue 27 item 4: pseudolabels' (scene, location) assignment without the scenes x locations list.
// Against shardEpisodesByScene on the listed items, over scene counts below, at and above the shard
// counts, scene names out of order, and counts that do not divide evenly.
TEST(ShardEqualScenes, GivesShardEpisodesBySceneAssignmentWithoutListingTheItems) {
  std::mt19937 rng(27);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const size_t scenes = 1 + rng() % 9, per_scene = 1 + rng() % 7, shards = 1 + rng() % 6;
    std::vector<std::string> names;
    for (size_t s = 0; s < scenes; ++s) names.push_back("scene_" + std::to_string(rng() % 1000) + "_" + std::to_string(s));
    std::vector<std::string> keys;
    for (const std::string& n : names) keys.insert(keys.end(), per_scene, n);
    for (size_t shard = 0; shard < shards; ++shard) {
      std::vector<std::vector<size_t>> listed(scenes);
      for (const size_t k : shardEpisodesByScene(keys, shard, shards)) listed[k / per_scene].push_back(k % per_scene);
      const std::vector<ShardShare> shares = shardEqualScenes(names, per_scene, shard, shards);
      ASSERT_EQ(shares.size(), scenes);
      for (size_t s = 0; s < scenes; ++s) {
        std::sort(listed[s].begin(), listed[s].end());
        std::vector<size_t> streamed;
        for (size_t i = shares[s].first; i < shares[s].end; i += shares[s].step) streamed.push_back(i);
        ASSERT_EQ(streamed, listed[s]) << "trial " << trial << ", shard " << shard << "/" << shards << ", scene " << s;
        EXPECT_EQ(shares[s].count(), listed[s].size());
        for (size_t i = 0; i < per_scene; ++i) {
          EXPECT_EQ(shares[s].contains(i), std::binary_search(listed[s].begin(), listed[s].end(), i));
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_THROW(shardEqualScenes({"a", "b", "a"}, 3, 0, 2), InvalidArgument);
}

}  // namespace
}  // namespace aonav::sim
