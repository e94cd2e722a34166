// SPDX-License-Identifier: Apache-2.0
// Episode files and meshes fail as named errors on a full disk, and a file already at the target
// stays whole (issue 11, item 1). The full disk is a file-size cap on this process (EFBIG).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "support/file_size_cap.hpp"
#include "support/scratch_folder.hpp"

namespace aonav::sim {
namespace {

namespace fs = std::filesystem;
using aonav::testing::failureUnderCap;
using aonav::testing::temporariesUnder;
using aonav::testing::contentOf;

class SimWrites : public aonav::testing::ScratchFolderTest {
 protected:
  SimWrites() : ScratchFolderTest("aonav_sim_writes") {}
};

EpisodeSet manyEpisodes(int count) {
  EpisodeSet set;
  for (int i = 0; i < count; ++i) {
    Episode e;
    e.episode_id = std::to_string(i + 1);
    e.scene_id = "builtin:1";
    e.start.p_WB = Eigen::Vector3d(0.01 * i, 1, 0.1);
    e.goals.push_back({Eigen::Vector3d(4, 0.003 * i, 0.1), 3.0});
    e.reference_path = {e.start.p_WB, e.goals[0].position};
    e.instruction = "Walk to the sofa number " + std::to_string(i * 7919 % 1000) + " and stop.";
    e.geodesic_distance = 4.0 + 0.001 * i;
    set.episodes.push_back(e);
  }
  return set;
}

TEST_F(SimWrites, AnEpisodeFileThatDoesNotFitIsANamedErrorAndTheOldFileStays) {
  const EpisodeSet set = manyEpisodes(300);
  for (const char* name : {"episodes.json", "episodes.json.gz"}) {
    const fs::path file = folder_ / name;
    const std::string old_content = "old";
    std::ofstream(file, std::ios::binary) << old_content;
    const std::string why = failureUnderCap(2000, [&] { writeEpisodes(set, file.string()); });
    EXPECT_NE(why.find(file.string()), std::string::npos) << name << ": \"" << why << "\"";
    EXPECT_NE(why.find(std::strerror(EFBIG)), std::string::npos) << why;
    EXPECT_EQ(contentOf(file), old_content) << name;
    EXPECT_TRUE(temporariesUnder(folder_).empty()) << name;
    writeEpisodes(set, file.string());
    EXPECT_EQ(readEpisodes(file.string()).episodes.size(), 300u) << name;
  }
}

TEST_F(SimWrites, AMeshThatDoesNotFitIsANamedErrorAndTheOldMeshStays) {
  const TriangleMesh mesh = loadSceneMesh("builtin:1", {});
  const fs::path obj = folder_ / "scene.obj";
  writeMesh(mesh, obj.string());
  const std::string old_obj = contentOf(obj), old_mtl = contentOf(folder_ / "scene.mtl");
  ASSERT_FALSE(old_mtl.empty()) << "the .mtl sits beside the .obj under the name the .obj gives it";
  EXPECT_NE(old_obj.find("mtllib scene.mtl"), std::string::npos);
  EXPECT_TRUE(temporariesUnder(folder_).empty());
  TriangleMesh other = mesh;
  for (auto& v : other.vertices) v.z() += 0.5f;
  const std::string why = failureUnderCap(old_mtl.size() + 10, [&] { writeMesh(other, obj.string()); });
  EXPECT_NE(why.find(obj.string()), std::string::npos) << why;
  EXPECT_NE(why.find(std::strerror(EFBIG)), std::string::npos) << why;
  EXPECT_EQ(contentOf(obj), old_obj);
  EXPECT_TRUE(temporariesUnder(folder_).empty());
}

}  // namespace
}  // namespace aonav::sim
