// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/metrics.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "support/error_message.hpp"
#include "support/shared_data.hpp"

namespace aonav::sim {
namespace {

double euclid(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); }

Episode straightEpisode() {
  Episode e;
  e.episode_id = "1";
  e.start.p_WB = Eigen::Vector3d::Zero();
  e.goals.push_back({Eigen::Vector3d(10, 0, 0), 3.0});
  e.reference_path = {{0, 0, 0}, {5, 0, 0}, {10, 0, 0}};
  e.geodesic_distance = 10.0;
  return e;
}

TEST(Metrics, HandComputedStraightRun) {
  const Episode e = straightEpisode();
  Trajectory t;
  t.positions = {{0, 0, 0}, {4, 0, 0}, {4, 0, 0}, {8, 0, 0}};
  t.called_stop = true;
  t.steps = 3;
  t.collisions = 1;
  const EpisodeMetrics m = computeMetrics(e, t, e.reference_path, euclid);
  EXPECT_DOUBLE_EQ(m.navigation_error, 2.0);
  EXPECT_DOUBLE_EQ(m.success, 1.0);
  EXPECT_DOUBLE_EQ(m.success_without_stop, 1.0);
  EXPECT_DOUBLE_EQ(m.oracle_success, 1.0);
  EXPECT_DOUBLE_EQ(m.path_length, 8.0);
  EXPECT_DOUBLE_EQ(m.spl, 1.0);  // l = 10 >= p = 8
  // DTW over P = (0, 4, 8) (repeat dropped) and R = (0, 5, 10): 0 + 1 + |8-10| = 3.
  EXPECT_NEAR(m.ndtw, std::exp(-3.0 / (3 * 3.0)), 1e-12);
  EXPECT_NEAR(m.sdtw, m.ndtw, 1e-12);
  EXPECT_DOUBLE_EQ(m.collisions, 1);
  EXPECT_NEAR(m.collision_rate, 1.0 / 3.0, 1e-12);
}

TEST(Metrics, NoStopMeansNoSuccessButTheOfflineRuleCounts) {
  const Episode e = straightEpisode();
  Trajectory t;
  t.positions = {{0, 0, 0}, {7, 0, 0}, {9, 0, 0}, {12, 0, 0}, {14, 0, 0}};
  t.called_stop = false;
  const EpisodeMetrics m = computeMetrics(e, t, e.reference_path, euclid);
  EXPECT_DOUBLE_EQ(m.navigation_error, 4.0);
  EXPECT_DOUBLE_EQ(m.success, 0.0);
  EXPECT_DOUBLE_EQ(m.success_without_stop, 0.0);
  EXPECT_DOUBLE_EQ(m.oracle_success, 1.0) << "passed within 3 m at x = 9 and 12";
  EXPECT_DOUBLE_EQ(m.spl, 0.0);
  EXPECT_DOUBLE_EQ(m.sdtw, 0.0);
}

TEST(Metrics, SplPenalisesDetours) {
  const Episode e = straightEpisode();
  Trajectory t;
  t.positions = {{0, 0, 0}, {0, 5, 0}, {10, 5, 0}, {10, 0, 0}};
  t.called_stop = true;
  const EpisodeMetrics m = computeMetrics(e, t, e.reference_path, euclid);
  EXPECT_DOUBLE_EQ(m.path_length, 20.0);
  EXPECT_DOUBLE_EQ(m.spl, 0.5);
}

// Without info.geodesic_distance (RxR-CE), SPL's l is the start-goal distance of the episode, not
// of the prediction's first position (which may lie up to 0.5 m off the start).
TEST(Metrics, SplWithoutAStoredDistanceMeasuresFromTheEpisodeStart) {
  Episode e = straightEpisode();
  e.geodesic_distance = 0;
  Trajectory t;
  t.positions = {{0, 0.4, 0}, {0, 0.4, 0}, {9, 0.4, 0}};  // begins 0.4 m beside the start
  t.called_stop = true;
  const EpisodeMetrics m = computeMetrics(e, t, e.reference_path, euclid);
  // l = |(10, 0, 0) - (0, 0, 0)| = 10; p = 9; SPL = 1 * 10 / max(10, 9) = 1 (either way: p < l).
  EXPECT_DOUBLE_EQ(m.spl, 1.0);
  t.positions = {{0, 0.4, 0}, {0, 5.4, 0}, {9, 5.4, 0}, {9, 0.4, 0}};  // p = 5 + 9 + 5 = 19
  const EpisodeMetrics detour = computeMetrics(e, t, e.reference_path, euclid);
  EXPECT_NEAR(detour.spl, 10.0 / 19.0, 1e-12);  // not sqrt(100.16) / 19
}

TEST(Dtw, IdenticalPathsCostZeroAndAveragesWork) {
  const Path3 p = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_DOUBLE_EQ(dtw(p, p), 0.0);
  EXPECT_DOUBLE_EQ(dtw({{0, 0, 0}}, {{3, 4, 0}}), 5.0);
  EpisodeMetrics a, b;
  a.success = 1;
  a.collisions = 2;
  b.success = 0;
  b.collisions = 1;
  const EpisodeMetrics mean = averageMetrics({a, b});
  EXPECT_DOUBLE_EQ(mean.success, 0.5);
  EXPECT_DOUBLE_EQ(mean.collisions, 1.5);
}

// VLN-CE: success needs STOP and NE < 3 m (strictly); the offline variant is NE <= 3 m without STOP.
TEST(Metrics, SuccessIsStrictlyUnderThreeMetresWithStopAndTheOfflineVariantIncludesThree) {
  const Episode e = straightEpisode();  // goal (10, 0, 0), radius 3
  Trajectory t;
  t.positions = {{0, 0, 0}, {7, 0, 0}};  // NE = |10 - 7| = 3.0 exactly
  t.called_stop = true;
  t.steps = 1;
  const EpisodeMetrics at_three = computeMetrics(e, t, e.reference_path, euclid);
  EXPECT_DOUBLE_EQ(at_three.navigation_error, 3.0);
  EXPECT_DOUBLE_EQ(at_three.success, 0.0) << "3.0 < 3.0 is false";
  EXPECT_DOUBLE_EQ(at_three.success_without_stop, 1.0) << "3.0 <= 3.0";
  EXPECT_DOUBLE_EQ(at_three.oracle_success, 0.0) << "OSR also uses < 3 m";
  t.positions.back() = {7.5, 0, 0};  // NE 2.5
  EXPECT_DOUBLE_EQ(computeMetrics(e, t, e.reference_path, euclid).success, 1.0);
  t.called_stop = false;
  const EpisodeMetrics no_stop = computeMetrics(e, t, e.reference_path, euclid);
  EXPECT_DOUBLE_EQ(no_stop.success, 0.0);
  EXPECT_DOUBLE_EQ(no_stop.success_without_stop, 1.0);
}

// nDTW as VLN-CE's NDTW measure: the agent's repeats dropped, the ground truth kept as given and
// normalised by its count, threshold 3 m.
TEST(Metrics, NdtwKeepsTheReferenceAsGivenAndNormalisesByItsLength) {
  Episode e;
  e.episode_id = "2";
  e.goals.push_back({Eigen::Vector3d(4, 0, 0), 3.0});
  e.geodesic_distance = 4.0;
  const Path3 reference = {{0, 0, 0}, {4, 0, 0}, {4, 0, 0}};  // a repeated ground-truth location
  Trajectory t;
  t.positions = {{0, 0, 0}, {3, 0, 0}, {3, 0, 0}};  // the agent's repeat is dropped: P = (0, 3)
  t.called_stop = true;
  t.steps = 2;
  const EpisodeMetrics m = computeMetrics(e, t, reference, euclid);
  // Point costs |p - r|: p0 = 0 -> (0, 4, 4); p1 = 3 -> (3, 1, 1).
  // DTW table D[i][j] = cost + min(D[i-1][j], D[i][j-1], D[i-1][j-1]):
  //   row p0: 0, 4, 8;  row p1: 3, 1 + min(4, 3, 0) = 1, 1 + min(8, 1, 4) = 2.  DTW = 2, |R| = 3.
  // nDTW = exp(-2 / (3 * 3)). (With R's repeat dropped it would be exp(-1 / (2 * 3)).)
  EXPECT_NEAR(m.ndtw, std::exp(-2.0 / 9.0), 1e-12);
  // NE = 1 < 3 with STOP: SDTW = 1 * nDTW.
  EXPECT_NEAR(m.sdtw, std::exp(-2.0 / 9.0), 1e-12);
  // A path 3 m off the reference at every point: DTW = 3 + 3 = 6 over |R| = 2 -> exp(-6 / 6) = e^-1.
  Trajectory off;
  off.positions = {{0, 3, 0}, {4, 3, 0}};
  off.called_stop = true;
  EXPECT_NEAR(computeMetrics(e, off, {{0, 0, 0}, {4, 0, 0}}, euclid).ndtw, std::exp(-1.0), 1e-12);
}

TEST(Metrics, CollisionsCountTheStepsFlaggedCollidedAsHabitatDoes) {
  // habitat's Collisions measure adds 1 for every step with previous_step_collided.
  const auto all = parsePredictions(
      R"({"1": [{"position": [0, 0, 0]}, {"position": [1, 0, 0]}, {"position": [1, 0, 0], "collided": true},
                {"position": [1, 0, 0], "collided": true}, {"position": [2, 0, 0], "collided": false, "stop": true}]})",
      "pred.json");
  const Trajectory& t = all.at("1");
  EXPECT_EQ(t.collisions, 2);
  EXPECT_EQ(t.collision_steps, (std::vector<int>{2, 3}));
  EXPECT_EQ(t.steps, 4);
  const EpisodeMetrics m = computeMetrics(straightEpisode(), t, straightEpisode().reference_path, euclid);
  EXPECT_DOUBLE_EQ(m.collisions, 2.0);
  // Distinct positions (0, 1, 2 along x): 3, so the rate is 2 / 3.
  EXPECT_NEAR(m.collision_rate, 2.0 / 3.0, 1e-12);
}

TEST(Metrics, AnEpisodeEndsAfterMaxStepsSoALaterStopDoesNotCount) {
  Trajectory t;  // 6 actions, STOP last, collisions at actions 2 and 5
  t.positions = {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {3, 0, 0}, {3, 0, 0}};
  t.called_stop = true;
  t.steps = 6;
  t.collision_steps = {2, 5};
  t.collisions = 2;
  const Trajectory cut = capSteps(t, 4);
  EXPECT_EQ(cut.steps, 4);
  ASSERT_EQ(cut.positions.size(), 5u) << "the start and the positions after actions 1..4";
  EXPECT_EQ(cut.positions.back(), Eigen::Vector3d(3, 0, 0));
  EXPECT_FALSE(cut.called_stop) << "the STOP was action 6, after the episode had ended";
  EXPECT_EQ(cut.collisions, 1) << "only action 2 of the kept ones collided";
  // Exactly max_steps actions (the 500th may be the STOP): unchanged.
  const Trajectory kept = capSteps(t, 6);
  EXPECT_TRUE(kept.called_stop);
  EXPECT_EQ(kept.positions.size(), 7u);
  EXPECT_EQ(kept.collisions, 2);
  // The cut trajectory ends 7 m from the goal (10, 0, 0) without STOP: SR 0.
  EXPECT_DOUBLE_EQ(computeMetrics(straightEpisode(), cut, straightEpisode().reference_path, euclid).success, 0.0);
  EXPECT_THROW(capSteps(t, 0), InvalidArgument);
}

TEST(Metrics, AMissingPredictionIsAFailureAtTheStart) {
  const EpisodeMetrics m = missingPredictionMetrics(7.5);
  EXPECT_DOUBLE_EQ(m.navigation_error, 7.5);
  for (const double v : {m.success, m.success_without_stop, m.oracle_success, m.spl, m.ndtw, m.sdtw, m.path_length,
                         m.collisions, m.collision_rate, m.steps}) {
    EXPECT_DOUBLE_EQ(v, 0.0);
  }
  // Averaged with a perfect episode: SR (1 + 0) / 2 = 0.5, NE (0 + 7.5) / 2 = 3.75.
  EpisodeMetrics perfect;
  perfect.success = 1;
  const EpisodeMetrics mean = averageMetrics({perfect, m});
  EXPECT_DOUBLE_EQ(mean.success, 0.5);
  EXPECT_DOUBLE_EQ(mean.navigation_error, 3.75);
}

TEST(Metrics, EuclideanDistanceIsTheStraightLine) {
  EXPECT_DOUBLE_EQ(euclideanDistance({0, 0, 0}, {3, 4, 0}), 5.0);
  EXPECT_DOUBLE_EQ(euclideanDistance({1, 1, 1}, {1, 1, 3}), 2.0);
}

TEST(SceneCheck, ScenesMatchByBuiltinIdOrMeshFileName) {
  EXPECT_TRUE(sceneMatches("mp3d/abc/abc.glb", "/data/meshes/abc.glb"));
  EXPECT_TRUE(sceneMatches("mp3d/abc/abc.glb", "mp3d/abc/abc.glb"));
  EXPECT_FALSE(sceneMatches("mp3d/abc/abc.glb", "/data/meshes/abd.glb"));
  EXPECT_FALSE(sceneMatches("mp3d/abc/abc.glb", "/data/meshes/abc.ply"));
  EXPECT_TRUE(sceneMatches("builtin:2", "builtin:2"));
  EXPECT_FALSE(sceneMatches("builtin:2", "builtin:3"));
  EXPECT_FALSE(sceneMatches("mp3d/abc/abc.glb", "builtin:2"));
  Episode e = straightEpisode();
  e.episode_id = "42";
  e.scene_id = "mp3d/abc/abc.glb";
  try {
    requireSceneMatches(e, "/data/meshes/other.glb");
    ADD_FAILURE() << "a mismatched scene was accepted";
  } catch (const InvalidArgument& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("episode 42"), std::string::npos) << message;
    EXPECT_NE(message.find("mp3d/abc/abc.glb"), std::string::npos) << message;
    EXPECT_NE(message.find("/data/meshes/other.glb"), std::string::npos) << message;
  }
}

// The real val_seen split scored without a mesh: predictions that follow the ground-truth
// locations (y up, STOP at the end) have nDTW exactly 1 (DTW 0) and end within 3 m of the goal.
TEST(Metrics, GroundTruthPathsOfTheRealValSeenSplitScoreNdtwOne) {
  AONAV_REQUIRE_SHARED_DATA(episodes_file, "r2r_ce/val_seen/val_seen.json.gz");
  AONAV_REQUIRE_SHARED_DATA(gt_file, "r2r_ce/preprocessed_gt/val_seen_gt.json.gz");
  const EpisodeSet set = readEpisodes(episodes_file);
  const auto gt = readGroundTruth(gt_file);
  ASSERT_EQ(set.episodes.size(), 778u);
  std::ostringstream text;
  text << std::setprecision(17) << "{";
  bool first_episode = true;
  for (const auto& [id, g] : gt) {
    text << (first_episode ? "" : ",") << "\"" << id << "\": [";
    first_episode = false;
    for (size_t i = 0; i < g.locations.size(); ++i) {
      const Eigen::Vector3d h = zUpToYUp(g.locations[i]);
      text << (i ? "," : "") << "{\"position\": [" << h.x() << ", " << h.y() << ", " << h.z() << "], \"stop\": "
           << (i + 1 == g.locations.size() ? "true" : "false") << "}";
    }
    text << "]";
  }
  text << "}";
  const auto predictions = parsePredictions(text.str(), "gt-as-predictions");
  ASSERT_EQ(predictions.size(), set.episodes.size());
  for (const Episode& e : set.episodes) {
    const Trajectory& t = predictions.at(e.episode_id);
    const EpisodeMetrics m = computeMetrics(e, t, gt.at(e.episode_id).locations, euclideanDistance);
    EXPECT_DOUBLE_EQ(m.ndtw, 1.0) << "episode " << e.episode_id;
    EXPECT_DOUBLE_EQ(m.success, 1.0) << "episode " << e.episode_id << " NE_euclidean " << m.navigation_error;
  }
  // The first episode is in scan s8pcmisQ38h: another mesh's name is refused, naming the episode.
  const Episode* one = set.find("1");
  ASSERT_NE(one, nullptr);
  EXPECT_NO_THROW(requireSceneMatches(*one, "/scans/s8pcmisQ38h.glb"));
  try {
    requireSceneMatches(*one, "/scans/17DRP5sb8fy.glb");
    ADD_FAILURE() << "episode 1 accepted another scan's mesh";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("episode 1:"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("s8pcmisQ38h"), std::string::npos) << error.what();
  }
}

// The message parsePredictions throws for `text`, or "" when it accepts it.
std::string predictionRefusal(const std::string& text) {
  return aonav::testing::message([&] { parsePredictions(text, "pred.json"); });
}

TEST(Predictions, ReadsVlnCeStepsInTheHabitatFrame) {
  const auto all = parsePredictions(
      R"({"7": [{"position": [1, 2, 3], "heading": 0.5, "stop": false},
                {"position": [4, 5, 6], "stop": true, "collided": true, "extra": "ignored"}]})",
      "pred.json");
  ASSERT_EQ(all.size(), 1u);
  const Trajectory& t = all.at("7");
  ASSERT_EQ(t.positions.size(), 2u);
  EXPECT_EQ(t.positions[0], Eigen::Vector3d(1, -3, 2));  // y up -> z up
  EXPECT_TRUE(t.called_stop);
  EXPECT_EQ(t.collisions, 1);
  EXPECT_EQ(t.steps, 1);
}

TEST(Predictions, WrongTypesAreNamedByEpisodeStepAndField) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"7": [{"position": [0, 0, 0], "stop": "yes"}]})", "\"7\"[0].stop = \"yes\""},
      {R"({"7": [{"position": [0, 0, 0], "collided": 1}]})", "\"7\"[0].collided = 1"},
      {R"({"7": [{"position": [0, 0, 0], "heading": "north"}]})", "\"7\"[0].heading"},
      {R"({"7": [{"position": [0, 0, 0]}, {"position": ["a", 0, 0]}]})", "\"7\"[1].position"},
      {R"({"7": [{"position": [0, 0]}]})", "\"7\"[0].position = [0,0]"},
      {R"({"7": [{"heading": 0}]})", "\"7\"[0].position: missing"},
      {R"({"7": ["step"]})", "\"7\"[0] = \"step\""},
      {R"({"7": []})", "\"7\" = []"},
      {R"({"7": {"position": [0, 0, 0]}})", "\"7\" = {"},
      {R"([1, 2])", "pred.json = [1,2]"},
      {R"({"7": [{"position": [1e400, 0, 0]}]})", "pred.json: not valid JSON"},
      {"{\"7\": " + std::string(1000, '[') + std::string(1000, ']') + "}", "nests deeper"},
      // Found by the hostile-input campaign: steps after a STOP were scored (STOP at the start, then
      // a step at the goal, gave SR 1).
      {R"({"7": [{"position": [0, 0, 0], "stop": true}, {"position": [1, 0, 0]}]})",
       "\"7\"[1]: a step after the STOP at step 0"},
  };
  for (const auto& [text, needle] : cases) {
    const std::string message = predictionRefusal(text);
    EXPECT_NE(message.find(needle), std::string::npos) << text.substr(0, 80) << " -> " << message;
    EXPECT_EQ(message.find("pred.json"), 0u) << message;
  }
}

// Issue 27: two predictions for one episode (two files joined by hand) scored the last one, exit 0.
TEST(Predictions, AnEpisodeIdGivenTwiceIsRefusedNamingTheFileAndTheId) {
  const std::string message = predictionRefusal(
      R"({"7": [{"position": [0, 0, 0], "stop": true}], "8": [{"position": [0, 0, 0]}],
          "7": [{"position": [5, 0, 0], "stop": true}]})");
  EXPECT_EQ(message.find("pred.json: episode \"7\" has two predictions"), 0u) << message;
}

TEST(Predictions, AKeyRepeatedInOneStepIsRefusedNamingTheEpisodeAndStep) {
  const std::string message = predictionRefusal(
      R"({"7": [{"position": [0, 0, 0]}, {"position": [1, 0, 0], "stop": false, "stop": true}]})");
  EXPECT_EQ(message.find("pred.json: \"7\"[1]: the key \"stop\" appears twice"), 0u) << message;
}

TEST(Predictions, EqualKeysInDifferentStepsOrEpisodesAreFine) {
  EXPECT_EQ(predictionRefusal(R"({"7": [{"position": [0, 0, 0], "heading": 1}, {"position": [1, 0, 0], "heading": 1}],
                                  "8": [{"position": [0, 0, 0], "heading": 1}]})"),
            "");
}

TEST(Predictions, AHostileEpisodeIdIsQuotedShortened) {
  const std::string id(5000, 'x');
  const std::string message = predictionRefusal("{\"" + id + "\": []}");
  EXPECT_NE(message.find("5000 bytes"), std::string::npos) << message.substr(0, 200);
  EXPECT_LT(message.size(), 400u);
}

}  // namespace
}  // namespace aonav::sim
