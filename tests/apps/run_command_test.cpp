// SPDX-License-Identifier: Apache-2.0
// `aonav run` goes on after an episode that failed with an exception (its scene, the environment, a
// node or the tree's tick budget): the episode's row records the error and counts as a failure, the
// next episode still runs and gets its row, and the exit status and the summary say how many failed.
// A model call that fails in any encoding fails only its step, the output folder's lock cannot be
// removed from under a run, and a resume under another setup is refused. Runs the built aonav as a child.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tinyxml2.h>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/scene.hpp"
#include "robustness/command_runner.hpp"
#include "support/builtin_scenes.hpp"
#include "support/fake_llm_server.hpp"
#include "support/result_files.hpp"

// In aonav::testing, as the robustness tests that share this command runner: its names read unqualified.
namespace aonav::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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

// episodes(n) with the first one on `scene` (a mesh file) instead of builtin:1.
sim::EpisodeSet firstEpisodeOn(const std::string& scene, int n) {
  sim::EpisodeSet set = episodes(n);
  set.episodes[0].scene_id = scene;
  return set;
}

CommandResult run(const std::string& episodes_file, const std::string& out, const std::vector<std::string>& sets = {},
                  const std::vector<std::string>& flags = {}) {
  std::vector<std::string> args{"run", "--episodes", episodes_file, "--out", out, "--set", "sim.view_size=64",
                                "--set", "executive.max_decisions=2", "--set", "sim.max_steps=40"};
  args.insert(args.end(), flags.begin(), flags.end());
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
  const std::vector<json> rows = testing::jsonLines(fs::path(out) / "results.jsonl");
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
  EXPECT_EQ(testing::jsonLines(fs::path(out) / "results.jsonl").size(), 3u);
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
  const std::vector<json> rows = testing::jsonLines(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 2u) << r.describe();
  for (const json& row : rows) {
    EXPECT_EQ(row["status"], "error");
    EXPECT_NE(row["error"].get<std::string>().find("executive.max_ticks_per_step"), std::string::npos) << row.dump();
  }
  // Both episodes began, and each ended with an error marker in the transition log.
  const std::string log = testing::readWholeFile(fs::path(out) / "bt_transitions.log");
  EXPECT_EQ(testing::occurrences(log, " begins ==="), 2u);
  EXPECT_EQ(testing::occurrences(log, " ends: error ==="), 2u);
  EXPECT_NE(log.find("Propose"), std::string::npos) << "the first decision was taken before the throw";
}

// A scene whose mesh cannot be loaded fails its episode, not the run: the next episode, on another
// scene, runs.
TEST(FailedEpisodes, AnEpisodeWhoseSceneThrowsIsRecordedAndTheNextSceneRuns) {
  ScratchDirectory dir;
  const std::string broken = dir / "broken.ply";
  std::ofstream(broken) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n";
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(firstEpisodeOn(broken, 2), file);
  const std::string out = dir / "run";
  const CommandResult r = run(file, out);
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  std::map<std::string, json> rows;
  for (const json& row : testing::jsonLines(fs::path(out) / "results.jsonl")) rows[row["episode_id"].get<std::string>()] = row;
  ASSERT_EQ(rows.size(), 2u) << r.describe();
  EXPECT_EQ(rows["1"]["status"], "error");
  EXPECT_NE(rows["1"]["error"].get<std::string>().find("broken.ply"), std::string::npos) << rows["1"].dump();
  EXPECT_NE(rows["2"]["status"], "error") << rows["2"].dump();
  EXPECT_GT(rows["2"]["metrics"]["steps"].get<double>(), 0.0);
}

// A complete result row as aonav writes it, every counter 0 but those of `stats` (merged in, so a
// key left out of `stats` and of the defaults is absent, as in a row written before it existed).
json handMadeRow(const std::string& id, const std::string& arm, const json& stats) {
  json row = {{"episode_id", id}, {"scene_id", "builtin:1"}, {"arm", arm}, {"stopped", true},
              {"tree_status", "SUCCESS"}, {"seconds", 1.0}, {"status", "ok"}, {"llm_failed_steps", 0},
              {"llm_error", ""}};
  row["metrics"] = {{"ne", 1.0}, {"sr", 1.0}, {"sr_without_stop", 1.0}, {"osr", 1.0}, {"spl", 0.5}, {"ndtw", 0.5},
                    {"sdtw", 0.5}, {"path_length", 4.0}, {"collisions", 0.0}, {"collision_rate", 0.0}, {"steps", 20.0}};
  row["stats"] = {{"decisions", 0}, {"candidates", 0}, {"usable_candidates", 0}, {"repairs", 0},
                  {"added_length_m", 0.0},
                  {"validator", {{"true_positives", 0}, {"false_positives", 0}, {"false_negatives", 0},
                                 {"true_negatives", 0}, {"unobserved_misses", 0}}},
                  {"truly_colliding_proposals", 0}, {"repaired_truly_colliding", 0},
                  {"repaired_unobserved_colliding", 0}, {"repaired_subvoxel_colliding", 0}, {"guarded_steps", 0},
                  {"guard_stops", 0}, {"contact_collisions", 0}, {"recoveries", 0}, {"give_ups", 0},
                  {"captured_cases", 0}, {"footprint_clears", 0}, {"fallback_proposals", 0},
                  {"llm", {{"calls", 0}, {"input_tokens", 0}, {"output_tokens", 0}, {"latency_s", 0.0}, {"cost", 0.0}}},
                  {"step_overhead_ms_per_decision", 0.0}};
  row["stats"].merge_patch(stats);
  return row;
}

// `aonav merge` of `rows` (written as one folder's results.jsonl under `dir`): its JSON answer.
json mergedAnswer(const ScratchDirectory& dir, const std::vector<json>& rows) {
  const fs::path in = dir / "rows";
  fs::create_directories(in);
  std::string text;
  for (const json& r : rows) text += r.dump() + "\n";
  std::ofstream(in / "results.jsonl") << text;
  const CommandResult r = runAonav({"merge", in.string(), "--out", dir / "merged"}, CommandLimits{60.0});
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  return r.exit_code == 0 ? json::parse(r.out) : json::object();
}

// The arm summary pools the false alarms, misses and decisions without a usable candidate over its
// rows and divides the pooled counts (never averages per-episode rates); a row written before these
// counters existed still reads, as zeros, and an oracle arm's rows are rows.
TEST(ArmSummary, PoolsFalseAlarmsMissesAndDecisionsWithoutAUsableCandidateIntoRates) {
  ScratchDirectory dir;
  const std::vector<json> rows = {
      handMadeRow("1", "repair",
                  {{"decisions", 4}, {"candidates", 10}, {"truly_colliding_proposals", 3},
                   {"validator", {{"false_negatives", 1}}}, {"truly_free_candidates", 7}, {"truly_free_unusable", 3},
                   {"decisions_without_usable", 1},
                   {"false_alarms",
                    {{"collision_near_surface", 2}, {"collision", 0}, {"unknown", 1}, {"unsupported", 0}, {"budget", 0}}},
                   {"provisional",
                    {{"truly_free", 2}, {"truly_colliding", 1}, {"chosen_truly_free", 1}, {"completed_truly_free", 1},
                     {"horizons", 2}}}}),
      handMadeRow("2", "repair",
                  {{"decisions", 6}, {"candidates", 12}, {"truly_colliding_proposals", 1}, {"truly_free_candidates", 11},
                   {"truly_free_unusable", 2}, {"decisions_without_usable", 2},
                   {"false_alarms",
                    {{"collision_near_surface", 0}, {"collision", 1}, {"unknown", 0}, {"unsupported", 1}, {"budget", 1}}}}),
      handMadeRow("3", "repair", {{"decisions", 5}, {"candidates", 8}}),  // an old row: no new counters
      handMadeRow("1", "oracle", {{"decisions", 2}, {"candidates", 3}, {"truly_free_candidates", 0}})};
  const json answer = mergedAnswer(dir, rows);
  ASSERT_FALSE(answer.empty()) << "aonav merge failed (above)";
  EXPECT_EQ(answer["skipped_lines"], 0) << "the old row and the oracle arm's row are complete rows";
  const json& s = answer["summary"]["repair"];
  EXPECT_EQ(s["episodes"], 3);
  EXPECT_EQ(s["decisions"], 4 + 6 + 5);
  EXPECT_EQ(s["candidates"], 10 + 12 + 8);
  EXPECT_EQ(s["truly_free_candidates"], 7 + 11);
  EXPECT_EQ(s["truly_free_unusable"], 3 + 2);
  EXPECT_EQ(s["decisions_without_usable"], 1 + 2);
  EXPECT_EQ(s["false_alarms"], json({{"collision_near_surface", 2}, {"collision", 1}, {"unknown", 1},
                                     {"unsupported", 1}, {"budget", 1}}));
  EXPECT_NEAR(s["false_alarm_rate"].get<double>(), 6.0 / 18.0, 1e-12);
  EXPECT_NEAR(s["false_alarm_rate_by_reason"]["collision_near_surface"].get<double>(), 2.0 / 18.0, 1e-12);
  for (const char* reason : {"collision", "unknown", "unsupported", "budget"}) {
    EXPECT_NEAR(s["false_alarm_rate_by_reason"][reason].get<double>(), 1.0 / 18.0, 1e-12) << reason;
  }
  EXPECT_NEAR(s["miss_rate"].get<double>(), 1.0 / 4.0, 1e-12);
  EXPECT_NEAR(s["no_usable_rate"].get<double>(), 3.0 / 15.0, 1e-12);
  // safety.provisional: one row's counters pooled; the false alarms not offered provisional are
  // the ones refused as proposed (6 - 2 of 18); rows without the counters read as 0.
  const json& p = s["provisional"];
  EXPECT_EQ(p["truly_free"], 2);
  EXPECT_EQ(p["truly_colliding"], 1);
  EXPECT_EQ(p["chosen_truly_free"], 1);
  EXPECT_EQ(p["completed_truly_free"], 1);
  EXPECT_EQ(p["horizons"], 2);
  EXPECT_EQ(p["refused_as_proposed"], 6 - 2);
  EXPECT_NEAR(p["refused_as_proposed_rate"].get<double>(), 4.0 / 18.0, 1e-12);
  EXPECT_TRUE(answer["summary"]["oracle"]["provisional"]["refused_as_proposed_rate"].is_null())
      << "no truly free candidate: no rate";
  // Nothing to divide by: the rates are 0, not NaN.
  const json& oracle = answer["summary"]["oracle"];
  EXPECT_EQ(oracle["episodes"], 1);
  EXPECT_EQ(oracle["false_alarm_rate"], 0.0);
  EXPECT_EQ(oracle["miss_rate"], 0.0);
  EXPECT_NEAR(oracle["no_usable_rate"].get<double>(), 0.0, 1e-12);
}

// Issue 23: the false alarms by true clearance band are summed over the rows that recorded them;
// a row written before the judge measured clearance is not recorded (the summary says in how many
// episodes it was), never zero; an arm none of whose rows recorded it has no bands (null), and a
// band without a truly free candidate has no rate (null).
TEST(ArmSummary, SumsFalseAlarmsByClearanceOverTheRowsThatRecordedThemAndNeverCountsAMissingOneAsZero) {
  ScratchDirectory dir;
  auto bands = [](int a, int ar, int b, int br, int c, int cr, int d, int dr) {
    return json{{"below_1cm", {{"truly_free", a}, {"refused", ar}}},
                {"1_to_2cm", {{"truly_free", b}, {"refused", br}}},
                {"2_to_5cm", {{"truly_free", c}, {"refused", cr}}},
                {"5cm_or_more", {{"truly_free", d}, {"refused", dr}}}};
  };
  const std::vector<json> rows = {
      handMadeRow("1", "repair", {{"truly_free_candidates", 10}, {"false_alarms_by_clearance", bands(3, 3, 2, 1, 0, 0, 5, 0)}}),
      handMadeRow("2", "repair", {{"truly_free_candidates", 9}, {"false_alarms_by_clearance", bands(1, 1, 0, 0, 0, 0, 8, 1)}}),
      handMadeRow("3", "repair", {{"truly_free_candidates", 50}}),  // before clearance: not recorded
      handMadeRow("1", "check", {{"truly_free_candidates", 4}})};    // an arm with none recorded
  const json answer = mergedAnswer(dir, rows);
  ASSERT_FALSE(answer.empty()) << "aonav merge failed (above)";
  EXPECT_EQ(answer["skipped_lines"], 0) << "a row without the bands is a complete row";
  const json& repair = answer["summary"]["repair"]["false_alarms_by_clearance"];
  EXPECT_EQ(repair["episodes_recorded"], 2);
  EXPECT_EQ(repair["episodes"], 3);
  const json& b = repair["bands"];
  EXPECT_EQ(b["below_1cm"]["truly_free"], 4);
  EXPECT_EQ(b["below_1cm"]["refused"], 4);
  EXPECT_NEAR(b["below_1cm"]["rate"].get<double>(), 1.0, 1e-12);
  EXPECT_EQ(b["1_to_2cm"]["truly_free"], 2);
  EXPECT_EQ(b["1_to_2cm"]["refused"], 1);
  EXPECT_NEAR(b["1_to_2cm"]["rate"].get<double>(), 0.5, 1e-12);
  EXPECT_EQ(b["2_to_5cm"]["truly_free"], 0);
  EXPECT_TRUE(b["2_to_5cm"]["rate"].is_null()) << "no truly free candidate in the band: no rate";
  EXPECT_EQ(b["5cm_or_more"]["truly_free"], 13);
  EXPECT_EQ(b["5cm_or_more"]["refused"], 1);
  EXPECT_NEAR(b["5cm_or_more"]["rate"].get<double>(), 1.0 / 13.0, 1e-12);
  EXPECT_EQ(b["1_to_2cm"]["lower_m"], 0.01);
  EXPECT_EQ(b["1_to_2cm"]["upper_m"], 0.02);
  EXPECT_TRUE(b["5cm_or_more"]["upper_m"].is_null());
  const json& check = answer["summary"]["check"]["false_alarms_by_clearance"];
  EXPECT_EQ(check["episodes_recorded"], 0);
  EXPECT_TRUE(check["bands"].is_null()) << "not recorded is not zero: " << check.dump();
}

// Issue 27: a server's error body that was not UTF-8 reached the episode's row, whose JSON could not
// be written ("invalid UTF-8 byte"): the run ended with exit 2, no row, the other episodes never ran.
// It is a failed PathAgent call of that step: the episode goes on to its fallback and every episode
// gets its row.
TEST(FailedEpisodes, AServerErrorBodyThatIsNotUtf8FailsTheCallNotTheRun) {
  testing::FakeLlmServer server;
  server.failEveryRequest(500, "upstream \xff\xfe\xc3 failed");
  ScratchDirectory dir;
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(episodes(2), file);
  const std::string out = dir / "run";
  // The off arm: every candidate reaches the PathAgent.
  const CommandResult r = runAonav({"run", "--episodes", file, "--out", out, "--safety", "off",
                                    "--set", "sim.view_size=64", "--set", "executive.max_decisions=2",
                                    "--set", "sim.max_steps=40", "--set", "llm.high.provider=openai",
                                    "--set", "llm.high.base_url=" + server.openaiUrl(),
                                    "--set", "llm.high.api_key_env=AONAV_TEST_KEY",
                                    "--set", "llm.retry.max_attempts=1", "--set", "llm.retry.timeout_s=2"},
                                   CommandLimits{240.0}, "", {{"AONAV_TEST_KEY", "sk-test-key"}});
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_EQ(r.err.find("UTF-8"), std::string::npos) << r.describe();
  ASSERT_GT(server.requests(), 0) << "the PathAgent was never asked: nothing tested";
  const std::vector<json> rows = testing::jsonLines(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 2u) << r.describe();
  for (const json& row : rows) {
    EXPECT_EQ(row.value("status", ""), "llm_failed") << row.dump();
    EXPECT_NE(row.value("llm_error", "").find("HTTP 500: upstream \xef\xbf\xbd"), std::string::npos) << row.dump();
  }
}

// Issue 27: deleting .aonav.lock while a run held it let a second run in (8 rows for 4 episodes).
// The lock is held on the folder itself. The first run is kept busy by a PathAgent that answers
// after 1.5 s, so the second one starts while it runs.
TEST(FolderLock, DeletingTheLockFileWhileARunHoldsItDoesNotLetASecondRunIn) {
  testing::FakeLlmServer server;
  server.setFallback({testing::Behaviour::kStatus, 500, "", 1500});
  ScratchDirectory dir;
  const std::string file = dir / "three.json.gz";
  sim::writeEpisodes(episodes(3), file);
  const std::string out = dir / "run";
  const std::vector<std::string> args = {"run", "--episodes", file, "--out", out, "--safety", "off",
                                         "--set", "sim.view_size=64", "--set", "executive.max_decisions=2",
                                         "--set", "sim.max_steps=40", "--set", "llm.high.provider=openai",
                                         "--set", "llm.high.base_url=" + server.openaiUrl(),
                                         "--set", "llm.high.api_key_env=AONAV_TEST_KEY",
                                         "--set", "llm.retry.max_attempts=1", "--set", "llm.retry.timeout_s=5"};
  CommandResult first;
  const std::map<std::string, std::string> env = {{"AONAV_TEST_KEY", "sk-test-key"}};
  std::thread holder([&] { first = runAonav(args, CommandLimits{240.0}, "", env); });
  const fs::path lock = fs::path(out) / ".aonav.lock";
  for (int i = 0; i < 2000 && server.requests() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const bool asked = server.requests() > 0;
  std::error_code error;
  const bool removed = fs::remove(lock, error);
  const CommandResult second = runAonav(args, CommandLimits{240.0}, "", env);
  const size_t rows_when_refused = fs::exists(fs::path(out) / "results.jsonl")
                                       ? testing::jsonLines(fs::path(out) / "results.jsonl").size() : 0;
  holder.join();
  ASSERT_TRUE(asked) << "the first run never asked the PathAgent: " << first.describe();
  ASSERT_TRUE(removed) << "the first run held no lock file to delete";
  EXPECT_LT(rows_when_refused, 3u) << "the first run had ended: no overlap tested";
  EXPECT_REFUSED(second, out + ": another aonav (pid ");
  EXPECT_EQ(first.exit_code, 0) << first.describe();
  const std::vector<json> rows = testing::jsonLines(fs::path(out) / "results.jsonl");
  EXPECT_EQ(rows.size(), 3u) << "one row per episode";
}

// Issue 27: a key in base_url (user:password@ or ?key=) reached run's answer and DIR/config.yaml.
TEST(RunCommand, CredentialsInTheBaseUrlAndTheKeysValueReachNoOutput) {
  testing::FakeLlmServer server;
  ScratchDirectory dir;
  const std::string file = dir / "one.json.gz";
  sim::writeEpisodes(episodes(1), file);
  const std::string out = dir / "run";
  const std::string key = "ab\"cd\\ef/gh";
  const std::string url = "http://alice:pw123@" + server.openaiUrl().substr(std::string("http://").size());
  const CommandResult r = runAonav({"run", "--episodes", file, "--out", out, "--safety", "off",
                                    "--set", "sim.view_size=64", "--set", "executive.max_decisions=1",
                                    "--set", "sim.max_steps=20", "--set", "llm.high.provider=openai",
                                    "--set", "llm.high.base_url=" + url + "?key=QKEY77",
                                    "--set", "llm.high.api_key_env=AONAV_TEST_KEY",
                                    "--set", "llm.retry.max_attempts=1", "--set", "llm.retry.timeout_s=2"},
                                   CommandLimits{120.0}, "", {{"AONAV_TEST_KEY", key}});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::string config_yaml = testing::readWholeFile(fs::path(out) / "config.yaml");
  ASSERT_FALSE(config_yaml.empty());
  EXPECT_NE(config_yaml.find("[REDACTED]@127.0.0.1"), std::string::npos) << config_yaml;
  EXPECT_NE(r.out.find("[REDACTED]@127.0.0.1"), std::string::npos) << "the answer's setup names the server";
  std::vector<std::pair<std::string, std::string>> outputs = {{"stdout", r.out}, {"stderr", r.err}};
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    if (entry.is_regular_file()) outputs.emplace_back(entry.path().string(), testing::readWholeFile(entry.path()));
  }
  for (const auto& [name, text] : outputs) {
    for (const std::string& secret : {std::string("pw123"), std::string("QKEY77"), key, json(key).dump()}) {
      EXPECT_EQ(text.find(secret), std::string::npos) << secret << " in " << name;
    }
  }
}

// The files of a run folder a refused resume must leave as they were.
std::map<std::string, std::string> folderFiles(const fs::path& out) {
  std::map<std::string, std::string> files;
  for (const char* name : {"results.jsonl", "config.yaml", "setup.json", "decisions.jsonl", "predictions.jsonl"}) {
    if (fs::exists(out / name)) files[name] = testing::readWholeFile(out / name);
  }
  return files;
}

// Issue 27: rerunning `run` in a folder with another setting (the forgotten sim.scale added)
// skipped the episodes already there, an error row made under the old setup among them, and
// overwrote config.yaml. Each row now records its setup's hash; the resume is refused, naming the
// key, and the folder is left as it was. The same setup resumes as before, and so does a raised
// llm.budget_usd (a cap of one invocation, not part of the setup).
TEST(ResumeSetup, ARerunWithAChangedSettingIsRefusedNamingItAndTheFolderStaysAsItWas) {
  ScratchDirectory dir;
  sim::EpisodeSet set = episodes(2);
  set.episodes[1].start.p_WB += Eigen::Vector3d(100, 0, 0);  // its row is an error row
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(set, file);
  const std::string out = dir / "run";
  const CommandResult first = run(file, out);
  ASSERT_EQ(first.exit_code, 2) << first.describe();
  const std::vector<json> rows = testing::jsonLines(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 2u) << first.describe();
  EXPECT_EQ(rows[1]["status"], "error");
  const json setups = json::parse(testing::readWholeFile(fs::path(out) / "setup.json"));
  for (const json& row : rows) {
    ASSERT_TRUE(row.contains("setup_sha256")) << row.dump();
    const json& entry = setups["rows"][row["setup_sha256"].get<std::string>()];
    EXPECT_EQ(entry["episode_id"], row["episode_id"]) << setups.dump();
    EXPECT_EQ(entry["scale"], 1.0);
    EXPECT_EQ(entry["up"], "z");
    EXPECT_TRUE(setups["configs"][entry["config_sha256"].get<std::string>()].contains("sim.view_size"));
  }
  EXPECT_NE(rows[0]["setup_sha256"], rows[1]["setup_sha256"]) << "each episode is part of its row's setup";
  const std::map<std::string, std::string> before = folderFiles(out);

  const CommandResult changed = run(file, out, {"sim.scale=0.0254"});
  EXPECT_REFUSED(changed, "sim.scale: 1.0 then, 0.0254 now");
  EXPECT_NE(changed.err.find("2 of its result rows"), std::string::npos) << changed.describe();
  EXPECT_NE(changed.err.find("another --out"), std::string::npos) << changed.describe();
  EXPECT_EQ(changed.err.find("0 episode(s) to run"), std::string::npos) << "nothing was resumed";
  EXPECT_EQ(folderFiles(out), before) << "rows, config.yaml and setup.json are as they were";

  const CommandResult same = run(file, out, {"llm.budget_usd=5"});
  EXPECT_EQ(same.exit_code, 2) << "the error row still counts: " << same.describe();
  EXPECT_NE(same.err.find("0 episode(s) to run"), std::string::npos) << same.describe();
  EXPECT_EQ(testing::jsonLines(fs::path(out) / "results.jsonl"), rows);
}

// Rerunning the same command resumes when the run generated its episodes (no --episodes): the first
// run runs the records it saved in DIR/episodes.json.gz, as the resume reads them. Before, episodes
// 4 and 8 of these (seed 1) were refused on the rerun: their start yaw did not survive the file's
// decimal form bit for bit, and each row's setup hashes its episode's record.
TEST(ResumeSetup, TheSameCommandResumesARunThatGeneratedItsEpisodes) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  const std::vector<std::string> args{"run", "--out", out, "--set", "run.episodes=8", "--set", "run.seed=1",
                                      "--set", "sim.view_size=64", "--set", "executive.max_decisions=1",
                                      "--set", "sim.max_steps=8", "--safety", "off"};
  const CommandResult first = runAonav(args, CommandLimits{240.0});
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const std::vector<json> rows = testing::jsonLines(fs::path(out) / "results.jsonl");
  ASSERT_EQ(rows.size(), 8u) << first.describe();
  const CommandResult again = runAonav(args, CommandLimits{240.0});
  ASSERT_EQ(again.exit_code, 0) << again.describe();
  EXPECT_NE(again.err.find("0 episode(s) to run"), std::string::npos) << again.describe();
  EXPECT_EQ(testing::jsonLines(fs::path(out) / "results.jsonl"), rows);
}

// The episode and the scene file are part of a row's setup: the same path with other bytes (an
// edited mesh, an episode rewritten) is another setup, and going back to the first resumes.
TEST(ResumeSetup, AChangedSceneFileOrEpisodeIsRefusedNamingIt) {
  ScratchDirectory dir;
  const std::string mesh = dir / "apartment.obj";
  sim::writeMesh(sim::Scene::load("builtin:1")->mesh(), mesh);
  const std::string mesh_text = testing::readWholeFile(mesh);
  sim::EpisodeSet set = firstEpisodeOn(mesh, 1);
  const std::string file = dir / "one.json.gz";
  sim::writeEpisodes(set, file);
  const std::string out = dir / "run";
  const CommandResult first = run(file, out);
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const std::map<std::string, std::string> before = folderFiles(out);

  testing::writeWholeFile(mesh, mesh_text + "# edited\n");
  const CommandResult edited = run(file, out);
  EXPECT_REFUSED(edited, "scene " + mesh + " (its file's SHA-256): ");
  EXPECT_EQ(folderFiles(out), before);

  testing::writeWholeFile(mesh, mesh_text);
  set.episodes[0].instruction += " Then wait.";
  sim::writeEpisodes(set, file);
  const CommandResult rewritten = run(file, out);
  EXPECT_REFUSED(rewritten, "episode 1 (its record in the episode file)");
  EXPECT_EQ(folderFiles(out), before);

  set = firstEpisodeOn(mesh, 1);
  sim::writeEpisodes(set, file);
  const CommandResult back = run(file, out);
  EXPECT_EQ(back.exit_code, 0) << back.describe();
  EXPECT_NE(back.err.find("0 episode(s) to run"), std::string::npos) << back.describe();
}

// One episode run into `out`, then made to look as a build before setups left it: its row without
// setup_sha256 and no setup.json (config.yaml stays).
void makeAFolderFromBeforeSetups(const std::string& file, const std::string& out) {
  sim::writeEpisodes(episodes(1), file);
  ASSERT_EQ(run(file, out).exit_code, 0);
  json row = testing::jsonLines(fs::path(out) / "results.jsonl").front();
  row.erase("setup_sha256");
  testing::writeWholeFile(fs::path(out) / "results.jsonl", row.dump() + "\n");
  fs::remove(fs::path(out) / "setup.json");
}

// A folder written before rows had setups: its config.yaml is the setup the rows are compared with.
TEST(ResumeSetup, RowsFromBeforeSetupsAreComparedWithTheFoldersConfigYaml) {
  ScratchDirectory dir;
  const std::string file = dir / "one.json.gz";
  const std::string out = dir / "run";
  ASSERT_NO_FATAL_FAILURE(makeAFolderFromBeforeSetups(file, out));
  const std::map<std::string, std::string> before = folderFiles(out);
  EXPECT_REFUSED(run(file, out, {"robot.radius=0.12"}), "robot.radius: 0.1 then, 0.12 now");
  EXPECT_EQ(folderFiles(out), before);
  // Such rows were made by an older build: refused unless --resume-other-build; then a key only the
  // older build had (or only this one has, at its default) is named, not a difference.
  testing::writeWholeFile(fs::path(out) / "config.yaml", before.at("config.yaml") + "retired:\n  key: 3\n");
  EXPECT_REFUSED(run(file, out), "aonav build: (before setups) then, ");
  const CommandResult same = run(file, out, {}, {"--resume-other-build"});
  EXPECT_EQ(same.exit_code, 0) << same.describe();
  EXPECT_NE(same.err.find("made by another aonav build ((before setups))"), std::string::npos) << same.describe();
  EXPECT_NE(same.err.find("0 episode(s) to run"), std::string::npos) << same.describe();
  EXPECT_NE(same.err.find("not compared): retired.key"), std::string::npos) << same.describe();
}

// Review of issue 27 item 7 (M1): the build was not part of a row's setup, so a folder made by an
// older build resumed silently under a newer one whose behaviour changed (a new key at its default,
// a change without a key). A row's setup names its build; a resume over another build's rows is
// refused naming both, unless --resume-other-build, which is then said on stderr (and a key only one
// side has is named there, not a difference).
TEST(ResumeSetup, RowsOfAnotherBuildAreRefusedNamingBothBuildsUnlessResumeOtherBuild) {
  ScratchDirectory dir;
  const std::string file = dir / "one.json.gz";
  sim::writeEpisodes(episodes(1), file);
  const std::string out = dir / "run";
  const CommandResult first = run(file, out);
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const std::string build = json::parse(first.out)["setup"]["aonav_version"].get<std::string>();
  json row = testing::jsonLines(fs::path(out) / "results.jsonl").front();
  json setups = json::parse(testing::readWholeFile(fs::path(out) / "setup.json"));
  json entry = setups["rows"][row["setup_sha256"].get<std::string>()];
  ASSERT_EQ(entry["aonav_version"], build) << setups.dump();
  // The row as an older build wrote it: its setup under its own hash, with the older build's name
  // and a key that build had.
  entry["aonav_version"] = "v0.1-older";
  const std::string older = std::string(64, 'e');
  setups["rows"][older] = entry;
  setups["configs"][entry["config_sha256"].get<std::string>()]["retired.key"] = 3;
  row["setup_sha256"] = older;
  testing::writeWholeFile(fs::path(out) / "results.jsonl", row.dump() + "\n");
  testing::writeWholeFile(fs::path(out) / "setup.json", setups.dump());
  const std::map<std::string, std::string> before = folderFiles(out);

  const CommandResult refused = run(file, out);
  EXPECT_REFUSED(refused, "aonav build: v0.1-older then, " + build + " now");
  EXPECT_NE(refused.err.find("--resume-other-build"), std::string::npos) << refused.describe();
  EXPECT_EQ(folderFiles(out), before);

  const CommandResult accepted = run(file, out, {}, {"--resume-other-build"});
  EXPECT_EQ(accepted.exit_code, 0) << accepted.describe();
  EXPECT_NE(accepted.err.find("0 episode(s) to run"), std::string::npos) << accepted.describe();
  EXPECT_NE(accepted.err.find("another aonav build (v0.1-older) than this one (" + build + ")"), std::string::npos)
      << accepted.describe();
  EXPECT_NE(accepted.err.find("not compared): retired.key"), std::string::npos) << accepted.describe();
  // Its keys are still compared with the flag.
  EXPECT_REFUSED(run(file, out, {"robot.radius=0.12"}, {"--resume-other-build"}), "robot.radius: 0.1 then, 0.12 now");
}

// Review of issue 27 item 7 (M2): keys that cannot change what a row holds refused a resume as
// changed keys, so a run whose cassette outgrew llm.cassette.max_file_bytes could not be resumed
// (raising the limit was refused). Resource limits, paths whose contents are hashed otherwise (the
// scene dataset, the cassette) and prices are not part of a row's setup; a behaviour key still is.
TEST(ResumeSetup, ALimitOrAPathWhoseContentsAreHashedOtherwiseMayChangeOnAResume) {
  ScratchDirectory dir;
  const std::string file = dir / "one.json.gz";
  sim::writeEpisodes(episodes(1), file);
  const std::string out = dir / "run";
  ASSERT_EQ(run(file, out).exit_code, 0);
  fs::create_directories(dir / "dataset");
  const CommandResult resumed =
      run(file, out, {"llm.cassette.max_file_bytes=1000000000", "llm.cassette.max_line_bytes=100000000",
                      "llm.max_response_bytes=20000000", "sim.max_cached_scenes=3", "sim.max_mesh_bytes=2000000000",
                      "sim.max_episode_file_bytes=2000000000", "executive.max_transition_log_bytes=1000000",
                      "sim.scenes_dir=" + (dir / "dataset"), "llm.cassette.path=elsewhere/cassette.jsonl"});
  EXPECT_EQ(resumed.exit_code, 0) << resumed.describe();
  EXPECT_NE(resumed.err.find("0 episode(s) to run"), std::string::npos) << resumed.describe();
  // Positive control: a key that changes what the row holds is still refused.
  EXPECT_REFUSED(run(file, out, {"robot.radius=0.12"}), "robot.radius: 0.1 then, 0.12 now");
}

// Review of issue 27 item 7 (L6): a row without setup_sha256 in a folder without config.yaml was
// accepted unchecked (nothing to compare it with). It is refused naming what could not be compared,
// unless --resume-other-build, which says on stderr that it was not checked.
TEST(ResumeSetup, ARowWithNothingToCompareItWithIsRefusedUnlessResumeOtherBuild) {
  ScratchDirectory dir;
  const std::string file = dir / "one.json.gz";
  const std::string out = dir / "run";
  ASSERT_NO_FATAL_FAILURE(makeAFolderFromBeforeSetups(file, out));
  fs::remove(fs::path(out) / "config.yaml");
  const std::map<std::string, std::string> before = folderFiles(out);
  const CommandResult refused = run(file, out, {}, {});
  EXPECT_REFUSED(refused, "no setup_sha256 and there is no " + (fs::path(out) / "config.yaml").string());
  EXPECT_EQ(folderFiles(out), before);
  const CommandResult accepted = run(file, out, {}, {"--resume-other-build"});
  EXPECT_EQ(accepted.exit_code, 0) << accepted.describe();
  EXPECT_NE(accepted.err.find("their configuration is not checked"), std::string::npos) << accepted.describe();
}

// Review of issue 27 item 7 (L8): merge copied rows with their setup_sha256 but wrote no setup.json
// and joined shards whatever their setups. The merged folder's setup.json holds every row's setup,
// and shards that ran one arm with different configurations are refused, naming both and the key.
TEST(ResumeSetup, MergeKeepsTheShardsSetupsAndRefusesShardsOfOneArmWithDifferentSetups) {
  ScratchDirectory dir;
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(episodes(2), file);
  const std::string a = dir / "a", b = dir / "b", c = dir / "c";
  ASSERT_EQ(run(file, a, {}, {"--shard", "0/2"}).exit_code, 0);
  ASSERT_EQ(run(file, b, {}, {"--shard", "1/2"}).exit_code, 0);
  ASSERT_EQ(run(file, c, {"robot.radius=0.12"}, {"--shard", "1/2"}).exit_code, 0);
  const std::string merged = dir / "merged";
  const CommandResult joined = runAonav({"merge", a, b, "--out", merged}, CommandLimits{60.0});
  ASSERT_EQ(joined.exit_code, 0) << joined.describe();
  const json setups = json::parse(testing::readWholeFile(fs::path(merged) / "setup.json"));
  const std::vector<json> rows = testing::jsonLines(fs::path(merged) / "results.jsonl");
  ASSERT_EQ(rows.size(), 2u);
  for (const json& row : rows) {
    const json& entry = setups["rows"][row["setup_sha256"].get<std::string>()];
    EXPECT_EQ(entry["episode_id"], row["episode_id"]) << setups.dump();
    EXPECT_TRUE(setups["configs"].contains(entry["config_sha256"].get<std::string>()));
  }
  const std::string other = dir / "other";
  const CommandResult refused = runAonav({"merge", a, c, "--out", other}, CommandLimits{60.0});
  EXPECT_REFUSED(refused, "merge: shards " + a + " and " + c + " ran arm repair with different configurations");
  EXPECT_NE(refused.err.find("robot.radius: 0.1 then, 0.12 now"), std::string::npos) << refused.describe();
  EXPECT_FALSE(fs::exists(fs::path(other) / "results.jsonl"));
  EXPECT_FALSE(fs::exists(fs::path(other) / "setup.json"));
}

// Issue 27: an episode file did not say at which scale its scene was loaded, so episodes generated
// on a mesh in centimetres ran on it in metres. `aonav episodes` and `aonav run` write it; a run
// that loads the scene otherwise is refused (its dry run too), naming the file, field and value.
TEST(EpisodeFiles, AGeneratedSplitSaysItsScaleAndARunAtAnotherScaleIsRefused) {
  ScratchDirectory dir;
  const std::string mesh = dir / "apartment_cm.obj";
  writeApartmentInCentimetres(mesh);
  const std::string file = dir / "cm.json.gz";
  const CommandResult made = runAonav({"episodes", "--scene", mesh, "--scale", "0.01", "--n", "2", "--seed", "1",
                                       "--out", file}, CommandLimits{120.0});
  ASSERT_EQ(made.exit_code, 0) << made.describe();
  const sim::EpisodeSet set = sim::readEpisodes(file);
  const auto frames = sim::sceneFrames(set, file);
  ASSERT_EQ(frames.count(mesh), 1u) << set.extra_json;
  EXPECT_EQ(frames.at(mesh).scale, 0.01);
  EXPECT_EQ(frames.at(mesh).up, "z");

  const std::string out = dir / "run";
  const std::string field = file + ": scene_load[\"" + mesh + "\"].scale = 0.01";
  EXPECT_REFUSED(runAonav({"run", "--episodes", file, "--out", out}, CommandLimits{60.0}), field);
  EXPECT_FALSE(fs::exists(fs::path(out) / "results.jsonl"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "config.yaml"));
  EXPECT_REFUSED(runAonav({"run", "--episodes", file, "--dry-run"}, CommandLimits{60.0}), "give --set sim.scale=0.01");
  const CommandResult scaled =
      runAonav({"run", "--episodes", file, "--dry-run", "--set", "sim.scale=0.01"}, CommandLimits{60.0});
  EXPECT_EQ(scaled.exit_code, 0) << scaled.describe();

  // `aonav run` records the scene of the episodes it generates, and a resume reads them back checked.
  const std::string generated = dir / "generated";
  const CommandResult r = runAonav({"run", "--out", generated, "--set", "run.episodes=1", "--set", "sim.scene=" + mesh,
                                    "--set", "sim.scale=0.01", "--set", "sim.view_size=64", "--set",
                                    "executive.max_decisions=1", "--set", "sim.max_steps=10"},
                                   CommandLimits{120.0});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::string saved = (fs::path(generated) / "episodes.json.gz").string();
  EXPECT_EQ(sim::sceneFrames(sim::readEpisodes(saved), saved).at(mesh).scale, 0.01);
}


// A .btlog (BehaviorTree.CPP's FileLogger2 file, what Groot2 replays) read as its format says:
// "BTCPP4-FileLogger2", protocol 1, int32 XML length, the XML, int64 start, 9-byte records (6 bytes
// of microseconds, uint16 uid, uint8 status), all little-endian. The uid -> node name map comes
// from the XML's `_uid` attributes.
struct Replay {
  std::map<int, std::string> names;  // uid -> name (ID for a SubTree)
  size_t uid_attributes = 0;
  std::vector<std::tuple<std::uint64_t, int, int>> records;  // (microseconds, uid, status)
  size_t trailing_bytes = 0;
};

Replay readReplay(const fs::path& file) {
  const std::string bytes = testing::readWholeFile(file);
  auto le = [&](size_t at, int n) {
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[at + static_cast<size_t>(i)]);
    return v;
  };
  Replay replay;
  EXPECT_GT(bytes.size(), 23u) << file;
  if (bytes.size() <= 23) return replay;
  EXPECT_EQ(bytes.substr(0, 19), std::string("BTCPP4-FileLogger2\x01", 19)) << file;
  const size_t xml_size = le(19, 4);
  EXPECT_GE(bytes.size(), 23 + xml_size + 8) << file;
  if (bytes.size() < 23 + xml_size + 8) return replay;
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.Parse(bytes.data() + 23, xml_size), tinyxml2::XML_SUCCESS) << file;
  std::vector<const tinyxml2::XMLElement*> stack;
  if (const tinyxml2::XMLElement* root = doc.FirstChildElement("root")) {
    for (auto* t = root->FirstChildElement("BehaviorTree"); t != nullptr; t = t->NextSiblingElement("BehaviorTree")) {
      stack.push_back(t);
    }
  }
  while (!stack.empty()) {
    const tinyxml2::XMLElement* e = stack.back();
    stack.pop_back();
    for (auto* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) stack.push_back(c);
    if (const char* uid = e->Attribute("_uid")) {
      ++replay.uid_attributes;
      const char* name = std::string(e->Name()) == "SubTree" ? e->Attribute("ID") : e->Attribute("name");
      replay.names[std::stoi(uid)] = name != nullptr ? name : "";
    }
  }
  size_t at = 23 + xml_size + 8;
  for (; at + 9 <= bytes.size(); at += 9) {
    replay.records.emplace_back(le(at, 6), static_cast<int>(le(at + 6, 2)), static_cast<int>(le(at + 8, 1)));
  }
  replay.trailing_bytes = bytes.size() - at;
  return replay;
}

// "NAME NEW" of each transition line of one episode in bt_transitions.log ("[t]: NAME PREV -> NEW").
std::vector<std::string> loggedTransitions(const std::string& log, const std::string& episode_id) {
  std::vector<std::string> out;
  std::istringstream lines(log);
  bool inside = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("=== episode " + episode_id + " arm ", 0) == 0) {
      inside = line.find(" begins ===") != std::string::npos;
      continue;
    }
    const size_t arrow = line.rfind(" -> ");
    const size_t colon = line.find("]: ");
    if (!inside || arrow == std::string::npos || colon == std::string::npos) continue;
    if (line.find(" ERROR: ") != std::string::npos) continue;  // an error message, not a transition
    const std::string before = line.substr(colon + 3, arrow - colon - 3);  // "NAME PREV"
    out.push_back(before.substr(0, before.rfind(' ')) + " " + line.substr(arrow + 4));
  }
  return out;
}

// Each episode's tree run is also a Groot2 replay file, btlog/ARM/ID.btlog: every node numbered
// once, and the transitions those of bt_transitions.log, node for node. A resume keeps the files of
// the episodes it skips; a file that cannot be written ends the run naming it.
TEST(RunCommand, EachEpisodeGetsAGroot2ReplayFileOfItsTransitions) {
  ScratchDirectory dir;
  sim::EpisodeSet set = episodes(2);
  set.episodes[1].episode_id = "b-2.x_y";
  const std::string file = dir / "two.json.gz";
  sim::writeEpisodes(set, file);
  const std::string out = dir / "run";
  const CommandResult r = run(file, out);
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::string log = testing::readWholeFile(fs::path(out) / "bt_transitions.log");
  const std::vector<std::pair<std::string, fs::path>> files{
      {"1", fs::path(out) / "btlog" / "repair" / "1.btlog"},
      {"b-2.x_y", fs::path(out) / "btlog" / "repair" / "b-2.x_y.btlog"}};
  const char* statuses[] = {"IDLE", "RUNNING", "SUCCESS", "FAILURE"};
  for (const auto& [id, path] : files) {
    ASSERT_TRUE(fs::is_regular_file(path)) << path;
    const Replay replay = readReplay(path);
    EXPECT_EQ(replay.trailing_bytes, 0u) << path;
    // uids 1..N, each once.
    ASSERT_FALSE(replay.names.empty()) << path;
    EXPECT_EQ(replay.uid_attributes, replay.names.size()) << path << ": a uid given twice";
    EXPECT_EQ(replay.names.begin()->first, 1);
    EXPECT_EQ(replay.names.rbegin()->first, static_cast<int>(replay.names.size()));
    std::vector<std::string> replayed;
    std::uint64_t last = 0;
    for (const auto& [usec, uid, status] : replay.records) {
      EXPECT_GE(usec, last) << path << ": times go back";
      last = usec;
      ASSERT_TRUE(replay.names.count(uid)) << path << ": uid " << uid;
      ASSERT_GE(status, 0);
      ASSERT_LE(status, 3);
      replayed.push_back(replay.names.at(uid) + " " + statuses[status]);
    }
    const std::vector<std::string> logged = loggedTransitions(log, id);
    EXPECT_GT(logged.size(), 2u) << "positive control: the text log has episode " << id << "'s transitions";
    EXPECT_EQ(replayed, logged) << path;
    ASSERT_FALSE(replay.records.empty());
    EXPECT_EQ(std::get<1>(replay.records.back()), 1) << "the root ends the episode, halted";
    EXPECT_EQ(std::get<2>(replay.records.back()), 0);
  }
  // A resume runs nothing and leaves the files as they are.
  const std::string first = testing::readWholeFile(files[0].second);
  const CommandResult again = run(file, out);
  ASSERT_EQ(again.exit_code, 0) << again.describe();
  EXPECT_NE(again.err.find("0 episode(s) to run"), std::string::npos) << again.describe();
  EXPECT_EQ(testing::readWholeFile(files[0].second), first);
  // A replay file that cannot be created (a folder in its place) ends the run, exit 2, naming it.
  const std::string blocked = dir / "blocked";
  const fs::path in_the_way = fs::path(blocked) / "btlog" / "repair" / "1.btlog";
  fs::create_directories(in_the_way);
  const CommandResult refused = run(file, blocked);
  EXPECT_EQ(refused.exit_code, 2) << refused.describe();
  EXPECT_NE(refused.err.find(in_the_way.string()), std::string::npos) << refused.describe();
}

}  // namespace
}  // namespace aonav::testing
