// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/metrics.hpp"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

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

// The message parsePredictions throws for `text`, or "" when it accepts it.
std::string predictionRefusal(const std::string& text) {
  try {
    parsePredictions(text, "pred.json");
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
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

TEST(Predictions, AHostileEpisodeIdIsQuotedShortened) {
  const std::string id(5000, 'x');
  const std::string message = predictionRefusal("{\"" + id + "\": []}");
  EXPECT_NE(message.find("5000 bytes"), std::string::npos) << message.substr(0, 200);
  EXPECT_LT(message.size(), 400u);
}

}  // namespace
}  // namespace aonav::sim
