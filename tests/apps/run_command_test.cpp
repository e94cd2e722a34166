// SPDX-License-Identifier: Apache-2.0
// `aonav run` goes on after an episode that failed with an exception (its scene, the environment, a
// node or the tree's tick budget): the episode's row records the error and counts as a failure, the
// next episode still runs and gets its row, and the exit status and the summary say how many failed.
// Runs the built aonav as a child.
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/scene.hpp"
#include "robustness/command_runner.hpp"

namespace aonav {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::CommandLimits;
using testing::CommandResult;
using testing::runAonav;
using testing::ScratchDirectory;

// Rows of a results.jsonl in file order.
std::vector<json> rowsOf(const fs::path& results) {
  std::vector<json> rows;
  std::istringstream lines(testing::readWholeFile(results));
  for (std::string line; std::getline(lines, line);) rows.push_back(json::parse(line));
  return rows;
}

size_t count(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++n;
  return n;
}

// `n` short episodes on builtin:1, ids "1".."n".
sim::EpisodeSet episodes(int n) {
  const auto scene = sim::Scene::load("builtin:1");
  sim::EpisodeGenParams gen;
  gen.count = n;
  gen.seed = 3;
  gen.min_geodesic = 2.0;
  gen.max_geodesic = 4.0;
  sim::EpisodeSet set;
  set.episodes = sim::generateEpisodes(*scene, gen);
  for (size_t i = 0; i < set.episodes.size(); ++i) set.episodes[i].episode_id = std::to_string(i + 1);
  return set;
}

CommandResult run(const std::string& episodes_file, const std::string& out, const std::vector<std::string>& sets = {}) {
  std::vector<std::string> args{"run", "--episodes", episodes_file, "--out", out, "--set", "sim.view_size=64",
                                "--set", "executive.max_decisions=2", "--set", "sim.max_steps=40"};
  for (const std::string& s : sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  return runAonav(args, CommandLimits{240.0});
}

// The middle episode starts 100 m away from the navmesh: the environment refuses its reset inside
// the episode. Its row says so and the third episode still runs.
TEST(FailedEpisodes, AnEpisodeWhoseEnvironmentThrowsIsRecordedAndTheNextOneStillRuns) {
  ScratchDirectory dir;
  sim::EpisodeSet set = episodes(3);
  set.episodes[1].start.p_WB += Eigen::Vector3d(100, 0, 0);
  const std::string file = dir / "three.json.gz";
  sim::writeEpisodes(set, file);
  const std::string out = dir / "run";
  const CommandResult r = run(file, out);
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  EXPECT_NE(r.err.find("1 of 3 episode(s)"), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find("episode 2"), std::string::npos) << r.describe();
  const std::vector<json> rows = rowsOf(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 3u) << r.describe();
  EXPECT_EQ(rows[0]["episode_id"], "1");
  EXPECT_EQ(rows[1]["episode_id"], "2");
  EXPECT_EQ(rows[2]["episode_id"], "3");
  EXPECT_NE(rows[0]["status"], "error");
  EXPECT_NE(rows[2]["status"], "error") << "the episode after the failed one ran";
  EXPECT_GT(rows[2]["metrics"]["steps"].get<double>(), 0.0);
  const json& failed = rows[1];
  EXPECT_EQ(failed["status"], "error");
  EXPECT_EQ(failed["tree_status"], "error");
  const std::string error = failed["error"].get<std::string>();
  EXPECT_NE(error.find("episode 2.start_position"), std::string::npos) << error;
  EXPECT_NE(error.find("navmesh"), std::string::npos) << error;
  // A failure, never a success: SR 0 and NE the start's distance to the goal (it never moved).
  EXPECT_EQ(failed["metrics"]["sr"], 0.0);
  EXPECT_EQ(failed["metrics"]["spl"], 0.0);
  EXPECT_NEAR(failed["metrics"]["ne"].get<double>(), set.episodes[1].geodesic_distance, 1e-9);
  // The answer and the summary count it, and average over all three rows.
  const json answer = json::parse(r.out);
  EXPECT_EQ(answer["failed_episodes"], 1);
  const json& summary = answer["summary"]["repair"];
  EXPECT_EQ(summary["episodes"], 3);
  EXPECT_EQ(summary["failed_episodes"], 1);
  const double sr = (rows[0]["metrics"]["sr"].get<double>() + rows[2]["metrics"]["sr"].get<double>()) / 3.0;
  EXPECT_NEAR(summary["sr"].get<double>(), sr, 1e-12);
  // A rerun resumes: the failed episode's row counts as done, nothing runs twice.
  const CommandResult again = run(file, out);
  EXPECT_EQ(again.exit_code, 2) << again.describe();
  EXPECT_NE(again.err.find("0 episode(s) to run"), std::string::npos) << again.describe();
  EXPECT_EQ(rowsOf(fs::path(out) / "results.jsonl").size(), 3u);
}

// A tree that decides once and then runs away throws in the middle of every episode (at the tick
// budget): each episode gets its error row, the run does not stop at the first.
TEST(FailedEpisodes, AnEpisodeThatThrowsMidEpisodeDoesNotStopTheRun) {
  ScratchDirectory dir;
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(episodes(2), file);
  const std::string tree = dir / "tree.xml";
  std::ofstream(tree) << R"(<root BTCPP_format="4" main_tree_to_execute="Navigate"><BehaviorTree ID="Navigate">
    <Sequence><UpdateMap/><Propose/><RetryUntilSuccessful num_attempts="-1"><AlwaysFailure/></RetryUntilSuccessful>
    </Sequence></BehaviorTree></root>)";
  const std::string out = dir / "run";
  const CommandResult r = run(file, out, {"executive.tree=" + tree, "executive.max_ticks_per_step=500"});
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  EXPECT_NE(r.err.find("2 of 2 episode(s)"), std::string::npos) << r.describe();
  const std::vector<json> rows = rowsOf(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 2u) << r.describe();
  for (const json& row : rows) {
    EXPECT_EQ(row["status"], "error");
    EXPECT_NE(row["error"].get<std::string>().find("executive.max_ticks_per_step"), std::string::npos) << row.dump();
  }
  // Both episodes began, and each ended with an error marker in the transition log.
  const std::string log = testing::readWholeFile(fs::path(out) / "bt_transitions.log");
  EXPECT_EQ(count(log, " begins ==="), 2u);
  EXPECT_EQ(count(log, " ends: error ==="), 2u);
  EXPECT_NE(log.find("Propose"), std::string::npos) << "the first decision was taken before the throw";
}

// A scene whose mesh cannot be loaded fails its episode, not the run: the next episode, on another
// scene, runs.
TEST(FailedEpisodes, AnEpisodeWhoseSceneThrowsIsRecordedAndTheNextSceneRuns) {
  ScratchDirectory dir;
  const std::string broken = dir / "broken.ply";
  std::ofstream(broken) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n";
  sim::EpisodeSet set = episodes(2);
  set.episodes[0].scene_id = broken;
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(set, file);
  const std::string out = dir / "run";
  const CommandResult r = run(file, out);
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  std::map<std::string, json> rows;
  for (const json& row : rowsOf(fs::path(out) / "results.jsonl")) rows[row["episode_id"].get<std::string>()] = row;
  ASSERT_EQ(rows.size(), 2u) << r.describe();
  EXPECT_EQ(rows["1"]["status"], "error");
  EXPECT_NE(rows["1"]["error"].get<std::string>().find("broken.ply"), std::string::npos) << rows["1"].dump();
  EXPECT_NE(rows["2"]["status"], "error") << rows["2"].dump();
  EXPECT_GT(rows["2"]["metrics"]["steps"].get<double>(), 0.0);
}

}  // namespace
}  // namespace aonav
