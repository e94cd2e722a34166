// SPDX-License-Identifier: Apache-2.0
// A fake Habitat scene dataset (scenes/mp3d/{scan}/{scan}.glb, written y-up with assimp's exporter
// from builtin apartments) run end to end by the CLI with sim.scenes_dir: every episode of every arm
// has a row, each scene is loaded once per arm, and shards split the episodes by whole scenes.
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/scene.hpp"
#include "robustness/command_runner.hpp"
#include "support/result_files.hpp"

// In aonav::testing, as the robustness tests that share this command runner: its names read unqualified.
namespace aonav::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kScans = {"fakeScanAAA", "fakeScanBBB", "fakeScanCCC"};
constexpr int kEpisodesPerScan = 2;

std::string sceneId(const std::string& scan) { return "mp3d/" + scan + "/" + scan + ".glb"; }

// The mesh in Habitat's file frame (y up): the inverse of the loader's y-up to W transform.
sim::TriangleMesh toYUp(sim::TriangleMesh mesh) {
  sim::MeshLoadParams y_up;
  y_up.up = sim::UpAxis::kY;
  const Eigen::Affine3f W_to_file = sim::fileToWorld(y_up).inverse().cast<float>();
  for (auto& v : mesh.vertices) v = W_to_file * v;
  return mesh;
}

// Writes `mesh` (already in the file's frame) as a binary glTF: OBJ with aonav's writer, then
// assimp's importer and its glb2 exporter.
void writeGlb(const sim::TriangleMesh& mesh, const fs::path& glb, const fs::path& scratch) {
  const fs::path obj = scratch / (glb.stem().string() + ".obj");
  sim::writeMesh(mesh, obj.string());
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(obj.string(), aiProcess_Triangulate);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  fs::create_directories(glb.parent_path());
  Assimp::Exporter exporter;
  ASSERT_EQ(exporter.Export(scene, "glb2", glb.string()), AI_SUCCESS) << exporter.GetErrorString();
}

// Rows of a results.jsonl: episode_id -> row.
std::map<std::string, json> rowsOf(const fs::path& results) {
  std::map<std::string, json> rows;
  std::istringstream lines(testing::readWholeFile(results));
  std::string line;
  while (std::getline(lines, line)) {
    const json row = json::parse(line);
    EXPECT_TRUE(rows.emplace(row["episode_id"].get<std::string>(), row).second) << "two rows of " << row["episode_id"];
  }
  return rows;
}

// Small and quick: 64 px views, two decisions, 40 actions at most.
const std::vector<std::string> kQuick = {"--set", "sim.view_size=64", "--set", "executive.max_decisions=2",
                                         "--set", "sim.max_steps=40"};

std::vector<std::string> with(std::vector<std::string> args, const std::vector<std::string>& more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

class FakeSceneDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    // Episodes interleaved across scans in the file (A1 B1 C1 A2 B2 C2): the run must group them.
    std::vector<std::vector<sim::Episode>> per_scan;
    for (size_t k = 0; k < kScans.size(); ++k) {
      const auto scene = sim::Scene::load("builtin:" + std::to_string(k + 1));
      const fs::path glb = dir_.path() / "scenes" / sceneId(kScans[k]);
      ASSERT_NO_FATAL_FAILURE(writeGlb(toYUp(scene->mesh()), glb, dir_.path()));
      // Read back y-up, the file is the apartment in W again (the dataset is faithful).
      sim::MeshLoadParams y_up;
      y_up.up = sim::UpAxis::kY;
      const sim::TriangleMesh back = sim::loadMesh(glb.string(), y_up);
      ASSERT_EQ(back.triangles.size(), scene->mesh().triangles.size());
      ASSERT_TRUE(back.bounds().min().isApprox(scene->mesh().bounds().min(), 1e-5)) << back.bounds().min().transpose();
      ASSERT_TRUE(back.bounds().max().isApprox(scene->mesh().bounds().max(), 1e-5)) << back.bounds().max().transpose();
      sim::EpisodeGenParams gen;
      gen.count = kEpisodesPerScan;
      gen.seed = 3;
      gen.min_geodesic = 2.0;
      gen.max_geodesic = 5.0;
      per_scan.push_back(sim::generateEpisodes(*scene, gen));
    }
    for (int i = 0; i < kEpisodesPerScan; ++i) {
      for (size_t k = 0; k < kScans.size(); ++k) {
        sim::Episode e = per_scan[k][static_cast<size_t>(i)];
        e.scene_id = sceneId(kScans[k]);
        e.episode_id = std::to_string(set_.episodes.size() + 1);
        scene_of_[e.episode_id] = e.scene_id;
        set_.episodes.push_back(e);
      }
    }
    sim::writeEpisodes(set_, episodes_);
  }

  ScratchDirectory dir_;
  const std::string episodes_ = dir_ / "val_fake.json.gz";
  const std::string scenes_dir_ = dir_ / "scenes";
  sim::EpisodeSet set_;
  std::map<std::string, std::string> scene_of_;  // episode_id -> scene_id
};

TEST_F(FakeSceneDataset, CompareRunsEveryEpisodeOfEveryArmLoadingEachSceneOncePerArm) {
  const std::string out = dir_ / "compare";
  const CommandResult result = runAonav(with({"compare", "--episodes", episodes_, "--set",
                                              "sim.scenes_dir=" + scenes_dir_, "--arms", "off,repair", "--out", out},
                                             kQuick),
                                        CommandLimits{240.0});
  ASSERT_EQ(result.exit_code, 0) << result.describe();
  for (const std::string arm : {"off", "repair"}) {
    const auto rows = rowsOf(fs::path(out) / arm / "results.jsonl");
    EXPECT_EQ(rows.size(), scene_of_.size()) << arm;
    for (const auto& [id, scene_id] : scene_of_) {
      ASSERT_TRUE(rows.count(id)) << arm << ": no row of episode " << id;
      EXPECT_EQ(rows.at(id)["scene_id"], scene_id) << arm << ", episode " << id;
      EXPECT_EQ(rows.at(id)["arm"], arm);
    }
    // Once per arm, and y up by default for mp3d/ ids (Habitat's GLB convention).
    for (const std::string& scan : kScans) {
      EXPECT_EQ(testing::occurrences(result.err, "arm " + arm + ": loaded scene " + sceneId(scan) + " ("), 1u) << arm << ", " << scan
                                                                                                << ": " << result.err;
    }
    EXPECT_EQ(testing::occurrences(result.err, "arm " + arm + ": loaded scene "), kScans.size()) << result.err;
    EXPECT_EQ(testing::occurrences(result.err, "y up, for " + std::to_string(kEpisodesPerScan) + " episode(s)"), 2 * kScans.size())
        << result.err;
    EXPECT_NE(result.err.find("arm " + arm + ": 3 scene load(s) for 3 scene(s)"), std::string::npos) << result.err;

    // The arm's predictions.json, rescored by `metrics` under the same dataset folder, gives each
    // row's metrics: the executive scored its own trajectory; metrics reloads the three scenes.
    const std::string predictions = (fs::path(out) / arm / "predictions.json").string();
    const CommandResult scored = runAonav({"metrics", "--episodes", episodes_, "--pred", predictions, "--scenes-dir",
                                           scenes_dir_},
                                          CommandLimits{120.0});
    ASSERT_EQ(scored.exit_code, 0) << scored.describe();
    const json answer = json::parse(scored.out);
    EXPECT_EQ(answer["distance"], "geodesic");
    EXPECT_EQ(answer["missing_episodes"]["count"], 0);
    for (const auto& [id, scene_id] : scene_of_) {
      const json& row = rows.at(id)["metrics"];
      const json& m = answer["per_episode"][id];
      for (const char* metric : {"sr", "spl", "ndtw", "ne", "path_length"}) {
        EXPECT_NEAR(m[metric].get<double>(), row[metric].get<double>(), 1e-6) << arm << ", episode " << id << ", " << metric;
      }
    }
    // One prediction fewer: that episode is a failure (SR 0) in the mean, and listed.
    json fewer = json::parse(testing::readWholeFile(predictions));
    fewer.erase("1");
    const std::string fewer_file = dir_ / ("fewer_" + arm + ".json");
    testing::writeWholeFile(fewer_file, fewer.dump());
    const CommandResult partial = runAonav({"metrics", "--episodes", episodes_, "--pred", fewer_file, "--scenes-dir",
                                            scenes_dir_},
                                           CommandLimits{120.0});
    ASSERT_EQ(partial.exit_code, 0) << partial.describe();
    const json partial_answer = json::parse(partial.out);
    EXPECT_EQ(partial_answer["missing_episodes"]["count"], 1);
    double sr_sum = 0;
    for (const auto& [id, scene_id] : scene_of_) sr_sum += id == "1" ? 0.0 : rows.at(id)["metrics"]["sr"].get<double>();
    EXPECT_NEAR(partial_answer["aggregate"]["sr"].get<double>(), sr_sum / static_cast<double>(scene_of_.size()), 1e-9);
    // The missing episode is scored (not dropped): no prediction, NE = its start-goal geodesic (the
    // episode file's info.geodesic_distance), and the aggregate NE is the mean over all six.
    const json& missing = partial_answer["per_episode"]["1"];
    ASSERT_TRUE(missing.is_object()) << partial.out;
    EXPECT_EQ(missing["predicted"], false);
    EXPECT_EQ(missing["sr"], 0.0);
    EXPECT_NEAR(missing["ne"].get<double>(), set_.find("1")->geodesic_distance, 1e-6);
    double ne_sum = missing["ne"].get<double>();
    for (const auto& [id, scene_id] : scene_of_) ne_sum += id == "1" ? 0.0 : rows.at(id)["metrics"]["ne"].get<double>();
    EXPECT_NEAR(partial_answer["aggregate"]["ne"].get<double>(), ne_sum / static_cast<double>(scene_of_.size()), 1e-6);
  }
  // One scan's mesh given as --scene for episodes of three scans: refused, naming an episode of another scan.
  const CommandResult mismatch =
      runAonav({"metrics", "--episodes", episodes_, "--pred", (fs::path(out) / "off" / "predictions.json").string(),
                "--scene", (fs::path(scenes_dir_) / sceneId(kScans[0])).string()},
               CommandLimits{60.0});
  EXPECT_EQ(mismatch.exit_code, 2) << mismatch.describe();
  EXPECT_NE(mismatch.err.find(kScans[1]), std::string::npos) << mismatch.err;
}

TEST_F(FakeSceneDataset, TwoShardsCoverEveryEpisodeOnceAndShareNoScene) {
  std::map<std::string, int> runs_of_episode;
  std::set<std::string> scenes_seen;
  // Three scenes of two episodes each, taken in id order: A -> shard 0, B -> shard 1, C -> shard 0
  // (both shards hold 2 episodes then: the lower one).
  const std::map<std::string, std::set<std::string>> expected = {
      {"0/2", {sceneId(kScans[0]), sceneId(kScans[2])}}, {"1/2", {sceneId(kScans[1])}}};
  for (const std::string shard : {"0/2", "1/2"}) {
    const std::string out = dir_ / ("shard" + shard.substr(0, 1));
    const CommandResult result =
        runAonav(with({"run", "--episodes", episodes_, "--set", "sim.scenes_dir=" + scenes_dir_, "--safety", "off",
                       "--shard", shard, "--out", out},
                      kQuick),
                 CommandLimits{240.0});
    ASSERT_EQ(result.exit_code, 0) << result.describe();
    std::set<std::string> mine;
    for (const auto& [id, row] : rowsOf(fs::path(out) / "results.jsonl")) {
      ++runs_of_episode[id];
      EXPECT_EQ(row["scene_id"], scene_of_.at(id));
      mine.insert(row["scene_id"].get<std::string>());
    }
    // A shard holds whole scenes: every episode of each of its scenes.
    for (const auto& [id, scene_id] : scene_of_) {
      if (mine.count(scene_id)) {
        EXPECT_EQ(runs_of_episode.count(id), 1u) << shard << " lacks episode " << id;
      }
    }
    EXPECT_EQ(mine, expected.at(shard)) << shard;
    for (const std::string& scene : mine) EXPECT_TRUE(scenes_seen.insert(scene).second) << scene << " in both shards";
    const json answer = json::parse(result.out);
    EXPECT_EQ(answer["scenes_loaded"], mine.size()) << result.out;
  }
  EXPECT_EQ(runs_of_episode.size(), scene_of_.size());
  for (const auto& [id, n] : runs_of_episode) EXPECT_EQ(n, 1) << "episode " << id;
  EXPECT_EQ(scenes_seen.size(), kScans.size());
}

TEST_F(FakeSceneDataset, WithoutScenesDirAnEpisodeNamingAnExistingMeshFileRunsWithoutSimScene) {
  // A z-up OBJ named by its path, absolute for one episode and relative to the current folder for another.
  const auto scene = sim::Scene::load("builtin:1");
  const fs::path mesh = dir_.path() / "meshes" / "apartment.obj";
  fs::create_directories(mesh.parent_path());
  sim::writeMesh(scene->mesh(), mesh.string());
  sim::EpisodeGenParams gen;
  gen.count = 2;
  gen.min_geodesic = 2.0;
  gen.max_geodesic = 5.0;
  sim::EpisodeSet set;
  set.episodes = sim::generateEpisodes(*scene, gen);
  set.episodes[0].scene_id = mesh.string();
  set.episodes[1].scene_id = fs::relative(mesh, fs::current_path()).string();
  ASSERT_TRUE(fs::path(set.episodes[1].scene_id).is_relative());
  const std::string episodes = dir_ / "own_mesh.json.gz";
  sim::writeEpisodes(set, episodes);
  const std::string out = dir_ / "own";
  const CommandResult result =
      runAonav(with({"run", "--episodes", episodes, "--safety", "off", "--out", out}, kQuick), CommandLimits{120.0});
  ASSERT_EQ(result.exit_code, 0) << result.describe();
  const auto rows = rowsOf(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows.at(set.episodes[0].episode_id)["scene_id"], set.episodes[0].scene_id);
  EXPECT_EQ(rows.at(set.episodes[1].episode_id)["scene_id"], set.episodes[1].scene_id);
  EXPECT_EQ(testing::occurrences(result.err, "z up"), 2u) << result.err;  // not a Habitat id: z up under sim.up auto
}

TEST_F(FakeSceneDataset, AMissingSceneIsRefusedBeforeAnyEpisodeRunsNamingTheIdAndThePathsTried) {
  fs::remove_all(fs::path(scenes_dir_) / "mp3d" / kScans[2]);
  const std::string out = dir_ / "missing";
  const CommandResult result = runAonav(
      with({"run", "--episodes", episodes_, "--set", "sim.scenes_dir=" + scenes_dir_, "--safety", "off", "--out", out},
           kQuick));
  EXPECT_REFUSED(result, sceneId(kScans[2]));
  EXPECT_NE(result.err.find(scenes_dir_), std::string::npos) << result.err;
  EXPECT_FALSE(fs::exists(fs::path(out) / "results.jsonl")) << "episodes ran before the missing scene was found";
}

// A dry run resolves every scene of its episodes as the run does before its first episode: a split
// whose meshes are missing is refused (exit 2, each missing scene named), not priced.
TEST_F(FakeSceneDataset, ADryRunOfRunOrCompareRefusesMissingScenesAsTheRunDoesNamingEach) {
  const std::vector<std::string> scenes = {"--set", "sim.scenes_dir=" + scenes_dir_};
  const std::vector<std::string> run = with({"run", "--episodes", episodes_, "--safety", "off", "--dry-run"}, scenes);
  const std::vector<std::string> compare =
      with({"compare", "--episodes", episodes_, "--arms", "off,repair", "--dry-run"}, scenes);
  // Every scene present: both price the split.
  ASSERT_EQ(runAonav(with(run, {"--out", dir_ / "dry"})).exit_code, 0);
  ASSERT_EQ(runAonav(with(compare, {"--out", dir_ / "dry"})).exit_code, 0);
  fs::remove_all(fs::path(scenes_dir_) / "mp3d" / kScans[1]);
  fs::remove_all(fs::path(scenes_dir_) / "mp3d" / kScans[2]);
  for (const auto& command : {run, compare}) {
    const CommandResult result = runAonav(with(command, {"--out", dir_ / "dry"}));
    EXPECT_REFUSED(result, sceneId(kScans[1]));
    EXPECT_NE(result.err.find(sceneId(kScans[2])), std::string::npos) << result.describe();
    EXPECT_NE(result.err.find("2 of 3"), std::string::npos) << result.describe();
    EXPECT_EQ(result.err.find(sceneId(kScans[0])), std::string::npos) << "scene A is there: " << result.describe();
    EXPECT_FALSE(fs::exists(dir_ / "dry")) << "a dry run writes nothing";
  }
  // Like the run, a shard resolves its own scenes only: the shard of scene A is priced, those of
  // B and C are refused (shards split the episodes by whole scenes).
  int refused = 0;
  for (int shard = 0; shard < 3; ++shard) {
    const CommandResult result =
        runAonav(with(run, {"--shard", std::to_string(shard) + "/3", "--out", dir_ / "dry"}));
    EXPECT_TRUE(result.exit_code == 0 || result.exit_code == 2) << result.describe();
    if (result.exit_code == 2) ++refused;
  }
  EXPECT_EQ(refused, 2);
}

// Generated episodes are not generated by a dry run, but the mesh the run would generate them in
// must exist.
TEST(DryRun, OfGeneratedEpisodesRefusesAMissingSimSceneAndPricesABuiltinOne) {
  ScratchDirectory dir;
  const std::string missing = dir / "no_such_scene.glb";
  for (const char* command : {"run", "compare"}) {
    const CommandResult refused =
        runAonav({command, "--dry-run", "--set", "sim.scene=" + missing, "--out", dir / "dry"});
    EXPECT_REFUSED(refused, missing);
    const CommandResult builtin = runAonav({command, "--dry-run", "--set", "sim.scene=builtin:2", "--out", dir / "dry"});
    EXPECT_EQ(builtin.exit_code, 0) << builtin.describe();
  }
}

// Label records of a pseudolabels folder: "scene\nlocation_id" -> record, without the timing fields.
std::map<std::string, json> labelRecords(const fs::path& file) {
  std::map<std::string, json> out;
  std::istringstream lines(testing::readWholeFile(file));
  std::string line;
  while (std::getline(lines, line)) {
    json r = json::parse(line);
    r.erase("seconds");
    r["cost"].erase("latency_s");
    const std::string key = r["scene"].get<std::string>() + "\n" + r["location_id"].get<std::string>();
    EXPECT_TRUE(out.emplace(key, r).second) << "two records of " << key;
  }
  return out;
}

// Small and quick labelling: 64 px views, repairs ended by iterations, not by the wall clock (so
// shards label exactly as the whole run does at any load).
const std::vector<std::string> kQuickLabels = {"--locations", "3", "--headings", "1", "--set", "sim.view_size=64",
                                               "--set", "repair.time_budget=10"};

TEST_F(FakeSceneDataset, PseudolabelsLabelEverySceneOfADatasetAndShardsSplitItByWholeScenes) {
  const std::string out = dir_ / "labels";
  const CommandResult result =
      runAonav(with({"pseudolabels", "--scenes-dir", scenes_dir_, "--out", out}, kQuickLabels), CommandLimits{300.0});
  ASSERT_EQ(result.exit_code, 0) << result.describe();
  const json answer = json::parse(result.out);
  ASSERT_EQ(answer["scenes"].size(), kScans.size()) << result.out;
  EXPECT_EQ(answer["records"], 3 * kScans.size());
  EXPECT_EQ(answer["locations_not_labelled"], 0);
  EXPECT_EQ(answer["export"]["locations"], 3 * kScans.size());
  std::map<std::string, json> all;
  for (size_t k = 0; k < kScans.size(); ++k) {
    const fs::path glb = fs::path(scenes_dir_) / sceneId(kScans[k]);
    EXPECT_EQ(answer["scenes"][k]["scene"], sceneId(kScans[k]));  // sorted by path under the folder
    EXPECT_EQ(testing::occurrences(result.err, "loading " + glb.string()), 1u) << result.err;
    const auto records = labelRecords(fs::path(out) / "scenes" / sceneId(kScans[k]) / "labels.jsonl");
    ASSERT_EQ(records.size(), 3u) << kScans[k];
    // Loaded y up (a Habitat id under sim.up auto): every location stands on the apartment's floor in W.
    const auto apartment = sim::Scene::load("builtin:" + std::to_string(k + 1));
    const Eigen::AlignedBox3d box = apartment->mesh().bounds().cast<double>();
    for (const auto& [key, r] : records) {
      EXPECT_EQ(r["scene"], glb.string());
      EXPECT_EQ(r["scene_id"], sceneId(kScans[k]));
      const std::vector<double> p = r["pose"]["position"].get<std::vector<double>>();
      EXPECT_TRUE(p[0] > box.min().x() && p[0] < box.max().x() && p[1] > box.min().y() && p[1] < box.max().y()) << key;
      EXPECT_NEAR(p[2], box.min().z(), 0.2) << key << ": not on the floor; the GLB was not read y up";
      all.emplace(key, r);
    }
  }
  // One export over all scenes, each row naming its scene, with the views of each scene in its own folder.
  const json index = json::parse(testing::readWholeFile(fs::path(out) / "export" / "index.json"));
  ASSERT_EQ(index["locations"].size(), all.size());
  for (const json& row : index["locations"]) {
    EXPECT_TRUE(all.count(row["scene"].get<std::string>() + "\n" + row["location_id"].get<std::string>())) << row;
  }

  // Rerun: nothing is labelled again.
  const CommandResult again =
      runAonav(with({"pseudolabels", "--scenes-dir", scenes_dir_, "--out", out}, kQuickLabels), CommandLimits{300.0});
  ASSERT_EQ(again.exit_code, 0) << again.describe();
  EXPECT_EQ(json::parse(again.out)["labelled_now"], 0);

  // Two shards: whole scenes (A and C to shard 0, B to shard 1), disjoint, joining to the whole run.
  std::map<std::string, json> joined;
  for (const std::string shard : {"0/2", "1/2"}) {
    const std::string shard_out = dir_ / ("labels" + shard.substr(0, 1));
    const CommandResult part =
        runAonav(with({"pseudolabels", "--scenes-dir", scenes_dir_, "--shard", shard, "--out", shard_out}, kQuickLabels),
                 CommandLimits{300.0});
    ASSERT_EQ(part.exit_code, 0) << part.describe();
    std::set<std::string> scenes;
    for (const std::string& scan : kScans) {
      const fs::path file = fs::path(shard_out) / "scenes" / sceneId(scan) / "labels.jsonl";
      if (!fs::exists(file)) continue;
      scenes.insert(scan);
      for (const auto& [key, r] : labelRecords(file)) {
        EXPECT_TRUE(joined.emplace(key, r).second) << key << " labelled by both shards";
        ASSERT_TRUE(all.count(key)) << key;
        EXPECT_EQ(r, all.at(key)) << key << ": a shard labelled it differently";
      }
    }
    EXPECT_EQ(scenes, (shard == "0/2" ? std::set<std::string>{kScans[0], kScans[2]} : std::set<std::string>{kScans[1]}))
        << shard;
  }
  EXPECT_EQ(joined.size(), all.size());

  // --evaluate over the folder: all three scenes, each loaded for the mesh oracle.
  const CommandResult evaluated = runAonav({"pseudolabels", "--evaluate", out, "--reference",
                                            (fs::path(out) / "export" / "reference.jsonl").string()},
                                           CommandLimits{300.0});
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.describe();
  const json e = json::parse(evaluated.out);
  EXPECT_EQ(e["locations"], all.size());
  EXPECT_EQ(e["scenes"].size(), kScans.size());
  EXPECT_EQ(e["locations_without_reference"], 0);
  EXPECT_EQ(e["safety_checked"]["truly_colliding"], 0) << e["safety_checked"];

  // A dataset that changed under the folder is refused before anything is labelled.
  fs::copy_file(fs::path(scenes_dir_) / sceneId(kScans[0]), fs::path(scenes_dir_) / "extra.glb");
  const CommandResult changed =
      runAonav(with({"pseudolabels", "--scenes-dir", scenes_dir_, "--out", out}, kQuickLabels), CommandLimits{60.0});
  EXPECT_REFUSED(changed, "scenes.json");
  EXPECT_EQ(labelRecords(fs::path(out) / "scenes" / sceneId(kScans[0]) / "labels.jsonl").size(), 3u);
}

TEST_F(FakeSceneDataset, PseudolabelsGivenTheDatasetFolderItselfKeepHabitatIdsAndRefuseBadFolders) {
  // ".../scenes/mp3d" rather than its parent: the ids are still mp3d/X/X.glb (y up).
  const std::string out = dir_ / "own";
  const CommandResult result =
      runAonav({"pseudolabels", "--scenes-dir", (fs::path(scenes_dir_) / "mp3d").string(), "--locations", "1", "--headings", "1",
                "--set", "sim.view_size=64", "--shard", "0/3", "--out", out},
               CommandLimits{300.0});
  ASSERT_EQ(result.exit_code, 0) << result.describe();
  const auto records = labelRecords(fs::path(out) / "scenes" / kScans[0] / (kScans[0] + ".glb") / "labels.jsonl");
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records.begin()->second["scene_id"], sceneId(kScans[0]));

  // A trailing separator names the same dataset folder: still mp3d ids, and the same folder's labels.
  const CommandResult slash =
      runAonav({"pseudolabels", "--scenes-dir", (fs::path(scenes_dir_) / "mp3d").string() + "/", "--locations", "1",
                "--headings", "1", "--set", "sim.view_size=64", "--shard", "0/3", "--out", out},
               CommandLimits{300.0});
  ASSERT_EQ(slash.exit_code, 0) << slash.describe();
  EXPECT_EQ(json::parse(slash.out)["labelled_now"], 0) << "DIR/ was taken for another folder than DIR";

  // Habitat's data/scene_datasets/mp3d is often a link: followed, and a link loop ends the walk.
  const fs::path linked = fs::path(dir_.path()) / "linked";
  fs::create_directories(linked);
  fs::create_directory_symlink(fs::path(scenes_dir_) / "mp3d", linked / "mp3d");
  fs::create_directory_symlink(linked, linked / "loop");
  fs::create_symlink(fs::path(scenes_dir_) / sceneId(kScans[1]), linked / "alias.glb");  // a second path to B
  fs::create_directory_symlink(fs::path(scenes_dir_) / "mp3d", linked / "zz");             // a second path to all
  const CommandResult walked =
      runAonav({"pseudolabels", "--scenes-dir", linked.string(), "--dry-run", "--out", dir_ / "w"});
  ASSERT_EQ(walked.exit_code, 0) << walked.describe();
  EXPECT_EQ(json::parse(walked.out)["scenes"], kScans.size()) << walked.out;
  // Labelled through the link: the path as walked (inside OUT/scenes), still an mp3d id (y up).
  const std::string through = dir_ / "through";
  const CommandResult linked_run =
      runAonav({"pseudolabels", "--scenes-dir", linked.string(), "--locations", "1", "--headings", "1", "--set",
                "sim.view_size=64", "--shard", "0/3", "--out", through},
               CommandLimits{300.0});
  ASSERT_EQ(linked_run.exit_code, 0) << linked_run.describe();
  EXPECT_EQ(json::parse(linked_run.out)["scenes"][0]["scene"], "alias.glb") << linked_run.out;  // B, first in order
  const auto via = labelRecords(fs::path(through) / "scenes" / "alias.glb" / "labels.jsonl");
  ASSERT_EQ(via.size(), 1u);
  // Each mesh once, under its first path in sorted order, whatever order the folder lists them in.
  std::set<std::string> rels;
  const json listed = json::parse(testing::readWholeFile(fs::path(through) / "scenes.json"));
  for (const json& scene : listed["scenes"]) {
    rels.insert(scene["rel"].get<std::string>());
  }
  EXPECT_EQ(rels, (std::set<std::string>{"alias.glb", sceneId(kScans[0]), sceneId(kScans[2])}));
  for (const auto& entry : fs::recursive_directory_iterator(through)) {
    EXPECT_EQ(fs::relative(entry.path(), through).string().rfind("..", 0), std::string::npos) << entry.path();
  }

  const CommandResult missing = runAonav({"pseudolabels", "--scenes-dir", dir_ / "nowhere", "--out", dir_ / "x"});
  EXPECT_REFUSED(missing, "--scenes-dir");
  EXPECT_NE(missing.err.find("nowhere"), std::string::npos) << missing.err;
  fs::create_directories(fs::path(dir_.path()) / "empty");
  const CommandResult empty = runAonav({"pseudolabels", "--scenes-dir", dir_ / "empty", "--out", dir_ / "y"});
  EXPECT_REFUSED(empty, "holds no scene mesh");
  const CommandResult both =
      runAonav({"pseudolabels", "--scene", "builtin:1", "--scenes-dir", scenes_dir_, "--out", dir_ / "z"});
  EXPECT_REFUSED(both, "not both");
  const CommandResult blank = runAonav({"pseudolabels", "--scenes-dir", "", "--out", dir_ / "z"});
  EXPECT_REFUSED(blank, "--scenes-dir");
  EXPECT_FALSE(fs::exists(fs::path(dir_.path()) / "x") || fs::exists(fs::path(dir_.path()) / "y") ||
               fs::exists(fs::path(dir_.path()) / "z") || fs::exists(fs::path(dir_.path()) / "w"))
      << "a refused run wrote its folder";
}

// A dataset run that ended with exit 2 for one failed scene: the error counts it and names it, and
// the answer lists every scene. Returns the answer.
json failedSceneAnswer(const CommandResult& result, const std::string& count, const std::string& scene, size_t scenes) {
  EXPECT_REFUSED(result, count);
  EXPECT_NE(result.err.find(scene), std::string::npos) << result.err;
  const json answer = json::parse(result.out);
  EXPECT_EQ(answer["scenes"].size(), scenes) << result.out;
  return answer;
}

TEST_F(FakeSceneDataset, PseudolabelsGoOnPastASceneTooSmallForTheLocations) {
  // A 1.5 m floor beside the apartments holds 2 points 1 m apart, not 4: named, the others labelled.
  testing::writeWholeFile(fs::path(scenes_dir_) / "tiny.ply",
                          "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                          "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1.5 0 0\n1.5 1.5 0\n"
                          "0 1.5 0\n3 0 1 2\n3 0 2 3\n");
  const std::string out = dir_ / "small";
  const CommandResult result =
      runAonav({"pseudolabels", "--scenes-dir", scenes_dir_, "--locations", "4", "--headings", "1", "--min-spacing", "1",
                "--set", "sim.view_size=64", "--out", out},
               CommandLimits{300.0});
  const json answer = failedSceneAnswer(result, "1 of 4 scene(s)", "tiny.ply", 4);
  ASSERT_EQ(answer["scenes"].size(), 4u);
  EXPECT_EQ(answer["scenes"][3]["scene"], "tiny.ply");
  EXPECT_EQ(answer["scenes"][3]["status"], "error");
  EXPECT_EQ(answer["records"], 12);
  EXPECT_EQ(answer["export"]["locations"], 12);
}

TEST_F(FakeSceneDataset, PseudolabelsGoOnPastASceneThatFailsAndEndWithExit2NamingIt) {
  // A corrupt mesh sorted between two good scenes: they are labelled and exported, the run ends with
  // exit 2 naming it, and once the mesh is repaired a rerun labels it and nothing else.
  const fs::path broken = fs::path(scenes_dir_) / "mp3d" / "fakeScanBBB" / "fakeScanBBB.glb";
  const std::string good = testing::readWholeFile(broken);
  testing::writeWholeFile(broken, good.substr(0, good.size() / 2));
  const std::string out = dir_ / "partial";
  const std::vector<std::string> args = with({"pseudolabels", "--scenes-dir", scenes_dir_, "--out", out},
                                             {"--locations", "1", "--headings", "1", "--set", "sim.view_size=64"});
  const CommandResult first = runAonav(args, CommandLimits{300.0});
  const json answer = failedSceneAnswer(first, "1 of 3 scene(s)", "mp3d/fakeScanBBB/fakeScanBBB.glb", 3);
  ASSERT_EQ(answer["scenes"].size(), 3u);
  EXPECT_EQ(answer["scenes"][0]["status"], "ok");
  EXPECT_EQ(answer["scenes"][1]["status"], "error");
  EXPECT_EQ(answer["scenes"][2]["status"], "ok");
  EXPECT_EQ(answer["scenes_failed"], 1);
  EXPECT_EQ(answer["records"], 2);
  EXPECT_EQ(answer["locations_not_labelled"], 1);
  EXPECT_EQ(json::parse(testing::readWholeFile(fs::path(out) / "export" / "index.json"))["locations"].size(), 2u);

  testing::writeWholeFile(broken, good);
  const CommandResult second = runAonav(args, CommandLimits{300.0});
  ASSERT_EQ(second.exit_code, 0) << second.describe();
  const json again = json::parse(second.out);
  EXPECT_EQ(again["labelled_now"], 1);
  EXPECT_EQ(again["records"], 3);
  EXPECT_EQ(again["export"]["locations"], 3);

  // The folder's labels against a copy of one scene's labels made under another spelling of its
  // path: one scene on each side, joined by location id.
  const fs::path one = fs::path(out) / "scenes" / sceneId(kScans[0]) / "labels.jsonl";
  std::string copied;
  for (const auto& [key, r] : labelRecords(one)) {
    json moved = r;
    moved["scene"] = "elsewhere/" + kScans[0] + ".glb";
    copied += moved.dump() + "\n";
  }
  const std::string copy = dir_ / "copy.jsonl";
  testing::writeWholeFile(copy, copied);
  const CommandResult joined = runAonav({"pseudolabels", "--evaluate", one.string(), "--reference", copy},
                                        CommandLimits{120.0});
  ASSERT_EQ(joined.exit_code, 0) << joined.describe();
  // A labels file as the reference is its navmesh reference: the figures of the folder's own export.
  const CommandResult own = runAonav({"pseudolabels", "--evaluate", one.string(), "--reference",
                                      (fs::path(out) / "export" / "reference.jsonl").string()},
                                     CommandLimits{120.0});
  ASSERT_EQ(own.exit_code, 0) << own.describe();
  const json j = json::parse(joined.out), o = json::parse(own.out);
  EXPECT_EQ(j["locations"], 1) << joined.out;
  EXPECT_EQ(j["raw"]["chamfer_m"], o["raw"]["chamfer_m"]) << joined.out;
  EXPECT_EQ(j["safety_checked"], o["safety_checked"]) << joined.out;

  // Another scene's labels as the reference: the poses disagree, refused; a reference of no
  // labelled location: refused, not an empty answer.
  const fs::path other = fs::path(out) / "scenes" / sceneId(kScans[2]) / "labels.jsonl";
  EXPECT_REFUSED(runAonav({"pseudolabels", "--evaluate", one.string(), "--reference", other.string()}), "not the same locations");
  testing::writeWholeFile(copy, "");
  EXPECT_REFUSED(runAonav({"pseudolabels", "--evaluate", out, "--reference", copy}), "none of the 3 labelled locations");
}

}  // namespace
}  // namespace aonav::testing
