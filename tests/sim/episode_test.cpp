// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/episode.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/episode_ids.hpp"
#include "support/error_message.hpp"
#include "support/shared_data.hpp"

namespace aonav::sim {
namespace {

namespace fs = std::filesystem;

TEST(HabitatFrames, YawZeroFacesMinusZAndTurnsCounterClockwise) {
  // Identity rotation: Habitat forward -z is +y in W (yaw pi/2).
  EXPECT_NEAR(habitatRotationToYaw({0, 0, 0, 1}), kPi / 2, 1e-12);
  // +90 deg about Habitat's +y (counter-clockwise seen from above) faces -x: yaw pi.
  const double s = std::sin(kPi / 4), c = std::cos(kPi / 4);
  EXPECT_NEAR(std::fabs(habitatRotationToYaw({0, s, 0, c})), kPi, 1e-12);
  for (double yaw : {-3.0, -1.0, 0.0, 0.5, 2.9}) {
    EXPECT_NEAR(wrapToPi(habitatRotationToYaw(yawToHabitatRotation(yaw)) - yaw), 0.0, 1e-12);
  }
  // Positions: Habitat (x, y_up, z) -> W (x, -z, y).
  EXPECT_TRUE(yUpToZUp({1, 2, 3}).isApprox(Eigen::Vector3d(1, -3, 2)));
  EXPECT_TRUE(zUpToYUp(yUpToZUp({1, 2, 3})).isApprox(Eigen::Vector3d(1, 2, 3)));
}

EpisodeSet sampleSet() {
  EpisodeSet set;
  Episode e;
  e.episode_id = "7";
  e.trajectory_id = "70";
  e.scene_id = "mp3d/abc/abc.glb";
  e.start.p_WB = Eigen::Vector3d(1, 2, 0.1);
  e.start.yaw = 0.3;
  e.goals.push_back({Eigen::Vector3d(4, 5, 0.1), 3.0});
  e.reference_path = {e.start.p_WB, {2, 3, 0.1}, e.goals[0].position};
  e.instruction = "Walk past the sofa and stop.";
  e.instruction_tokens = {1, 2, 3};
  e.geodesic_distance = 4.5;
  e.extra_json = R"({"custom": [1, 2]})";
  set.episodes.push_back(e);
  set.extra_json = R"({"instruction_vocab": {"num_vocab": 3}})";
  return set;
}

TEST(EpisodeFile, RoundTripsJsonAndGzipKeepingUnknownFields) {
  for (const char* name : {"aonav_eps.json", "aonav_eps.json.gz"}) {
    const std::string file = (fs::temp_directory_path() / name).string();
    writeEpisodes(sampleSet(), file);
    const EpisodeSet back = readEpisodes(file);
    ASSERT_EQ(back.episodes.size(), 1u);
    const Episode& e = back.episodes[0];
    EXPECT_EQ(e.episode_id, "7");
    EXPECT_EQ(e.trajectory_id, "70");
    EXPECT_TRUE(e.start.p_WB.isApprox(Eigen::Vector3d(1, 2, 0.1)));
    EXPECT_NEAR(e.start.yaw, 0.3, 1e-9);
    EXPECT_TRUE(e.goals[0].position.isApprox(Eigen::Vector3d(4, 5, 0.1)));
    EXPECT_EQ(e.reference_path.size(), 3u);
    EXPECT_EQ(e.instruction, "Walk past the sofa and stop.");
    EXPECT_EQ(e.instruction_tokens, (std::vector<int>{1, 2, 3}));
    EXPECT_DOUBLE_EQ(e.geodesic_distance, 4.5);
    EXPECT_NE(e.extra_json.find("custom"), std::string::npos);
    EXPECT_NE(back.extra_json.find("instruction_vocab"), std::string::npos);
    fs::remove(file);
  }
}

// Issue 27: an episode file did not say at which scale and up axis its scene was loaded, so the
// same file ran silently on the scene loaded another way.
TEST(EpisodeFile, SaysHowItsScenesWereLoadedAndRefusesABadRecordNamingFileFieldAndValue) {
  const std::string file = (fs::temp_directory_path() / "aonav_frames.json.gz").string();
  EpisodeSet set = sampleSet();
  EXPECT_TRUE(sceneFrames(set, "set").empty()) << "an R2R-CE file has none";
  setSceneFrame(set, "mp3d/abc/abc.glb", {0.0254, "y"});
  writeEpisodes(set, file);
  const EpisodeSet back = readEpisodes(file);
  const auto frames = sceneFrames(back, file);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames.at("mp3d/abc/abc.glb").scale, 0.0254);
  EXPECT_EQ(frames.at("mp3d/abc/abc.glb").up, "y");
  EXPECT_NE(back.extra_json.find("instruction_vocab"), std::string::npos) << "the other top-level fields stay";
  EXPECT_THROW(setSceneFrame(set, "x", {-1.0, "z"}), InvalidArgument);
  EXPECT_THROW(setSceneFrame(set, "x", {1.0, "x"}), InvalidArgument);
  // A builtin scene is metres and z up whatever the load parameters say.
  MeshLoadParams inches;
  inches.scale = 0.0254;
  inches.up = UpAxis::kY;
  EXPECT_EQ(sceneFrameOf("builtin:3", inches), (SceneFrame{1.0, "z"}));
  EXPECT_EQ(sceneFrameOf("home.dae", inches), (SceneFrame{0.0254, "y"}));

  const std::string plain = (fs::temp_directory_path() / "aonav_bad_frames.json").string();
  const std::string episode = R"({"episode_id": 1, "scene_id": "x", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1]})";
  for (const auto& [scene_load, expected] : std::vector<std::pair<std::string, std::string>>{
           {R"({"x": {"scale": -2, "up": "z"}})", R"(scene_load["x"].scale = -2)"},
           {R"({"x": {"scale": 1, "up": "w"}})", R"(scene_load["x"].up = "w")"},
           {R"({"x": {"up": "z"}})", R"(scene_load["x"] = {"up":"z"})"},
           {R"([1])", "scene_load = [1]"}}) {
    std::ofstream(plain) << R"({"episodes": [)" << episode << R"(], "scene_load": )" << scene_load << "}";
    try {
      readEpisodes(plain);
      ADD_FAILURE() << scene_load << " was accepted";
    } catch (const InvalidArgument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(plain), std::string::npos) << what;
      EXPECT_NE(what.find(expected), std::string::npos) << what;
    }
  }
  fs::remove(file);
  fs::remove(plain);
}

TEST(EpisodeFile, MalformedEpisodesNameIndexAndField) {
  const std::string file = (fs::temp_directory_path() / "aonav_bad_eps.json").string();
  std::ofstream(file) << R"({"episodes": [{"episode_id": 1, "scene_id": "x", "start_position": [0, 0],
                             "start_rotation": [0, 0, 0, 1]}]})";
  try {
    readEpisodes(file);
    FAIL();
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("episodes[0].start_position"), std::string::npos) << what;
  }
  std::ofstream(file) << R"({"episodes": [{"episode_id": 1}]})";
  EXPECT_THROW(readEpisodes(file), InvalidArgument);
  std::ofstream(file) << "{not json";
  EXPECT_THROW(readEpisodes(file), InvalidArgument);
  fs::remove(file);
  EXPECT_THROW(readEpisodes("/nonexistent/e.json.gz"), InvalidArgument);
}

// Found by the hostile-input campaign: an id of "/../../x" put a run's pictures outside --out.
TEST(EpisodeFile, IdsThatCouldLeaveAFolderAreRefusedByName) {
  const std::string file = (fs::temp_directory_path() / "aonav_id_eps.json").string();
  const auto episodeWithId = [](const std::string& id_json) {
    return R"({"episodes": [{"episode_id": )" + id_json +
           R"(, "scene_id": "x", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1],
               "goals": [{"position": [1, 0, 0], "radius": 3.0}], "instruction": {"instruction_text": "go"},
               "reference_path": [[0, 0, 0], [1, 0, 0]], "info": {"geodesic_distance": 1.0}}]})";
  };
  for (const char* id : {R"("/../../../tmp/x")", R"("a/b")", R"("..")", R"("a\nb")", R"("")", R"("a b")"}) {
    std::ofstream(file) << episodeWithId(id);
    try {
      readEpisodes(file);
      ADD_FAILURE() << id << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("episodes[0].episode_id"), std::string::npos) << e.what();
    }
  }
  for (const char* id : {"7", R"("4c2a-b_1.v2")"}) {
    std::ofstream(file) << episodeWithId(id);
    EXPECT_NO_THROW(readEpisodes(file)) << id;
  }
  fs::remove(file);
}

// What a hostile file may cost is bounded: inflation stops at the limit (naming it), JSON nests at
// most kMaxJsonNesting deep, and integers out of int's range are named errors, not casts.
TEST(EpisodeFile, HostileFilesAreBoundedNamedErrors) {
  const std::string gz = (fs::temp_directory_path() / "aonav_zeros.json.gz").string();
  writeMaybeGzip(std::string(1 << 20, ' '), gz);
  EXPECT_LT(fs::file_size(gz), 100000u);
  try {
    readMaybeGzip(gz, 4096);
    FAIL() << "inflated past the limit";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("sim.max_episode_file_bytes = 4096"), std::string::npos) << e.what();
  }
  EXPECT_EQ(readMaybeGzip(gz, 1 << 20).size(), 1u << 20);  // exactly at the limit is fine
  fs::remove(gz);

  const std::string file = (fs::temp_directory_path() / "aonav_hostile_eps.json").string();
  std::ofstream(file) << R"({"episodes": [], "vocab": )" << std::string(600, '[') << std::string(600, ']') << "}";
  EXPECT_THROW(readEpisodes(file), InvalidArgument);
  std::ofstream(file) << R"({"episodes": [{"episode_id": 1, "scene_id": "x", "start_position": [0, 0, 0],
                             "start_rotation": [0, 0, 0, 1], "instruction": {"instruction_tokens": [1, 1e300]}}]})";
  try {
    readEpisodes(file);
    FAIL() << "a token of 1e300 was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("instruction_tokens[1]"), std::string::npos) << e.what();
  }
  std::ofstream(file) << R"({"1": {"locations": [[0, 0, 0]], "forward_steps": 99999999999}})";
  EXPECT_THROW(readGroundTruth(file), InvalidArgument);
  fs::remove(file);
  EXPECT_THROW(readEpisodes(fs::temp_directory_path().string()), InvalidArgument);  // a directory
}

// RxR-CE's layout (VLN-CE RxRVLNCEDatasetV1): string ids, info without geodesic_distance, and an
// instruction with language, instruction_id, annotator_id, edit_distance and timed_instruction but
// no instruction_tokens; its {split}_{role}_gt.json.gz has R2R-CE's keys.
TEST(EpisodeFile, ReadsRxrCeEpisodesWithTheirLanguage) {
  const fs::path dir = fs::temp_directory_path() / ("aonav_rxr_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string file = (dir / "val_seen_guide.json").string();
  std::ofstream(file) << R"({"episodes": [
    {"episode_id": "1", "trajectory_id": "0", "scene_id": "mp3d/SN83YJsR3w2/SN83YJsR3w2.glb",
     "info": {"role": "guide"},
     "instruction": {"instruction_id": "0", "instruction_text": "Walk to the sink.", "language": "hi-IN",
                     "annotator_id": "0", "edit_distance": 0.07,
                     "timed_instruction": [{"word": "Walk", "start_time": 1.0, "end_time": 1.5}]},
     "reference_path": [[1, 2, 3], [1, 2, 5]],
     "start_position": [1, 2, 3], "start_rotation": [0, 0, 0, 1],
     "goals": [{"position": [1, 2, 5], "radius": 3.0}]},
    {"episode_id": "2", "trajectory_id": "0", "scene_id": "mp3d/SN83YJsR3w2/SN83YJsR3w2.glb",
     "info": {"role": "guide"}, "instruction": {"instruction_text": "Turn left.", "language": "en-US"},
     "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1], "goals": [{"position": [0, 0, 1]}]}]})";
  const EpisodeSet set = readEpisodes(file);
  ASSERT_EQ(set.episodes.size(), 2u);
  const Episode& e = set.episodes[0];
  EXPECT_EQ(e.episode_id, "1");
  EXPECT_EQ(e.language, "hi-IN");
  EXPECT_EQ(e.instruction, "Walk to the sink.");
  EXPECT_TRUE(e.instruction_tokens.empty());
  EXPECT_DOUBLE_EQ(e.geodesic_distance, 0.0) << "RxR-CE's info has no geodesic_distance";
  // Habitat (1, 2, 5) y up -> W (1, -5, 2).
  EXPECT_TRUE(e.goals[0].position.isApprox(Eigen::Vector3d(1, -5, 2)));
  EXPECT_EQ(set.episodes[1].language, "en-US");
  // A language that is not a string is named.
  std::ofstream(file) << R"({"episodes": [{"episode_id": "1", "scene_id": "s", "start_position": [0, 0, 0],
    "start_rotation": [0, 0, 0, 1], "instruction": {"instruction_text": "x", "language": 7}}]})";
  try {
    readEpisodes(file);
    ADD_FAILURE() << "a numeric language was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("episodes[0].instruction.language = 7"), std::string::npos) << error.what();
  }
  const std::string gt_file = (dir / "val_seen_guide_gt.json").string();
  std::ofstream(gt_file) << R"({"1": {"locations": [[1, 2, 3], [1, 2, 3.25]], "actions": [1, 0], "forward_steps": 1}})";
  const auto gt = readGroundTruth(gt_file);
  ASSERT_EQ(gt.count("1"), 1u);
  EXPECT_TRUE(gt.at("1").locations[1].isApprox(Eigen::Vector3d(1, -3.25, 2)));
  EXPECT_EQ(gt.at("1").forward_steps, 1);
  fs::remove_all(dir);
}

TEST(EpisodeFile, ADuplicateEpisodeIdIsRefusedNamingBothEpisodes) {
  const fs::path file = fs::temp_directory_path() / ("aonav_dup_" + std::to_string(::getpid()) + ".json");
  std::ofstream(file) << R"({"episodes": [
    {"episode_id": 5, "scene_id": "s", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1]},
    {"episode_id": 6, "scene_id": "s", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1]},
    {"episode_id": "5", "scene_id": "s", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1]}]})";
  try {
    readEpisodes(file.string());
    ADD_FAILURE() << "two episodes with id 5 were accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("episodes[2].episode_id = 5: also the id of episodes[0]"), std::string::npos)
        << error.what();
  }
  fs::remove(file);
}

// The message parseEpisodeIds throws for `text`, or "" when it accepts it.
std::string idsRefusal(const std::string& text) {
  return aonav::testing::message([&] { parseEpisodeIds(text, "ids.txt"); });
}

TEST(EpisodeIds, ReadsOneIdPerLineWithCommentsOrAJsonList) {
  const EpisodeIdList lines = parseEpisodeIds("# the 3-episode subset\n\n7\n  12  # a comment\r\nabc_1\n", "ids.txt");
  EXPECT_EQ(lines.ids, (std::vector<std::string>{"7", "12", "abc_1"}));
  EXPECT_EQ(lines.where, (std::vector<std::string>{"line 3", "line 4", "line 5"}));
  const EpisodeIdList list = parseEpisodeIds(R"( [7, "12", 3])", "ids.json");
  EXPECT_EQ(list.ids, (std::vector<std::string>{"7", "12", "3"}));
  EXPECT_EQ(list.where[1], "[1]");
}

TEST(EpisodeIds, DuplicatesBadItemsAndEmptyListsAreRefusedByLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"7\n8\n7\n", "ids.txt line 3: episode 7 is given twice (first at line 1)"},
      {"7 8\n", "ids.txt line 1: \"7 8\" holds more than one id"},
      {"# nothing\n\n", "ids.txt: no episode id"},
      {"", "ids.txt: no episode id"},
      {"[]", "ids.txt: no episode id"},
      {"[1, 2.5]", "ids.txt [1] = 2.5: expected an episode id"},
      {"[1, [2]]", "ids.txt [1] = [2]"},
      {"[1, true]", "ids.txt [1] = true"},
      {R"(["1", 1])", "ids.txt [1]: episode 1 is given twice (first at [0])"},
      {R"([""])", "ids.txt [0]: empty episode id"},
      {"[1, 2", "ids.txt: not valid JSON"},
  };
  for (const auto& [text, needle] : cases) {
    const std::string message = idsRefusal(text);
    EXPECT_NE(message.find(needle), std::string::npos) << text << " -> " << message;
  }
}

TEST(EpisodeIds, SelectionKeepsTheEpisodeFileOrderAndRefusesUnknownIds) {
  EpisodeSet set;
  set.extra_json = R"({"instruction_vocab":{}})";
  for (const char* id : {"1", "2", "3", "4"}) {
    Episode e;
    e.episode_id = id;
    set.episodes.push_back(e);
  }
  const EpisodeSet chosen = selectEpisodes(set, parseEpisodeIds("4\n2\n", "ids.txt"), "E.json.gz");
  ASSERT_EQ(chosen.episodes.size(), 2u);
  EXPECT_EQ(chosen.episodes[0].episode_id, "2");
  EXPECT_EQ(chosen.episodes[1].episode_id, "4");
  EXPECT_EQ(chosen.extra_json, set.extra_json);
  try {
    selectEpisodes(set, parseEpisodeIds("2\n# x\n99\n", "ids.txt"), "E.json.gz");
    ADD_FAILURE() << "an unknown id was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_STREQ(error.what(), "ids.txt line 3: episode 99 is not in E.json.gz");
  }
}

TEST(EpisodeIds, AFileIsReadAndAMissingOneNamed) {
  const fs::path file = fs::temp_directory_path() / ("aonav_ids_" + std::to_string(::getpid()) + ".txt");
  std::ofstream(file) << "5\n6\n";
  EXPECT_EQ(readEpisodeIds(file.string()).ids, (std::vector<std::string>{"5", "6"}));
  fs::remove(file);
  try {
    readEpisodeIds(file.string());
    ADD_FAILURE() << "a missing file was read";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find(file.string()), std::string::npos) << error.what();
  }
}

TEST(EpisodeFile, ReadsTheRealR2rCeValSeenSplit) {
  AONAV_REQUIRE_SHARED_DATA(file, "r2r_ce/val_seen/val_seen.json.gz");
  const EpisodeSet set = readEpisodes(file);
  ASSERT_EQ(set.episodes.size(), 778u);
  const Episode* e = set.find("1");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->scene_id, "mp3d/s8pcmisQ38h/s8pcmisQ38h.glb");
  EXPECT_NEAR(e->geodesic_distance, 10.3918, 1e-3);
  // Habitat start (5.58, -1.63, 2.82) y up -> W (5.58, -2.82, -1.63).
  EXPECT_TRUE(e->start.p_WB.isApprox(Eigen::Vector3d(5.58285, -2.81789, -1.62656), 1e-4));
  EXPECT_EQ(e->goals.size(), 1u);
  EXPECT_DOUBLE_EQ(e->goals[0].radius, 3.0);
  EXPECT_EQ(e->reference_path.size(), 6u);
  EXPECT_FALSE(e->instruction.empty());
  EXPECT_NE(set.extra_json.find("instruction_vocab"), std::string::npos);
  // The reference path starts at the start position and ends at the goal.
  EXPECT_TRUE(e->reference_path.front().isApprox(e->start.p_WB, 1e-6));
  EXPECT_TRUE(e->reference_path.back().isApprox(e->goals[0].position, 1e-6));
}

TEST(GroundTruthFile, ReadsTheRealValSeenGroundTruth) {
  AONAV_REQUIRE_SHARED_DATA(file, "r2r_ce/preprocessed_gt/val_seen_gt.json.gz");
  const auto gt = readGroundTruth(file);
  EXPECT_EQ(gt.size(), 778u);
  const GroundTruth& g = gt.begin()->second;
  EXPECT_GT(g.locations.size(), 5u);
  EXPECT_EQ(g.actions.back(), 0) << "ends with STOP";
  const auto forward = std::count(g.actions.begin(), g.actions.end(), 1);
  EXPECT_EQ(forward, g.forward_steps);
  // Consecutive forward locations are 0.25 m apart horizontally at most.
  for (size_t i = 1; i < g.locations.size(); ++i) {
    EXPECT_LE((g.locations[i] - g.locations[i - 1]).head<2>().norm(), 0.25 + 1e-3);
  }
}

}  // namespace
}  // namespace aonav::sim
