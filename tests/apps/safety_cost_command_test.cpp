// SPDX-License-Identifier: Apache-2.0
// `aonav safety-cost` end to end on a tiny benchmark (one apartment, two short episodes): every arm
// runs the same episodes as its own child `aonav run`, the paired differences are the means of the
// per-episode differences of the arms' own rows, a rerun resumes, a failing unit is named while the
// others go on, and bad input is refused before anything is written. Runs the built aonav as a child.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/sim/episode.hpp"
#include "robustness/command_runner.hpp"
#include "support/result_files.hpp"

// In aonav::testing, as the robustness tests that share this command runner: its names read unqualified.
namespace aonav::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The tiny benchmark: builtin:1, two episodes, short episodes (small views, two decisions).
std::vector<std::string> tinyArgs(const std::string& out, const std::string& arms) {
  return {"safety-cost", "--out", out, "--apartments", "1", "--episodes-per-scene", "2", "--arms", arms,
          "--jobs", "2", "--set", "sim.view_size=64", "--set", "executive.max_decisions=2", "--set",
          "sim.max_steps=40"};
}

TEST(SafetyCost, ATinyRunPairsEveryArmOnTheSameEpisodesAndARerunResumes) {
  ScratchDirectory dir;
  const std::string out = dir / "cost";
  const CommandResult r = runAonav(tinyArgs(out, "off,repair"), CommandLimits{120.0});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_LT(r.seconds, 60.0);
  const json answer = json::parse(r.out);
  const json summary = json::parse(testing::readWholeFile(fs::path(out) / "summary.json"));
  EXPECT_EQ(answer["summary"], summary);
  const fs::path scene = fs::path(out) / "scenes" / "builtin_1";
  std::set<std::string> ids;
  for (const sim::Episode& e : sim::readEpisodes((scene / "episodes.json.gz").string()).episodes) ids.insert(e.episode_id);
  ASSERT_EQ(ids.size(), 2u);

  // Both arms ran the scene's episodes, each row once, in its own unit folder.
  std::map<std::string, std::map<std::string, json>> rows;  // arm -> episode id -> row
  for (const std::string arm : {"off", "repair"}) {
    const std::vector<json> list = testing::jsonLines(scene / arm / "results.jsonl");
    ASSERT_EQ(list.size(), 2u) << arm;
    for (const json& row : list) {
      EXPECT_EQ(row["arm"], arm);
      EXPECT_TRUE(ids.count(row["episode_id"].get<std::string>())) << row["episode_id"];
      rows[arm][row["episode_id"].get<std::string>()] = row;
    }
    EXPECT_EQ(rows[arm].size(), 2u) << arm;
    const json& s = summary["arms"][arm];
    EXPECT_EQ(s["episodes"], 2) << arm;
    EXPECT_TRUE(s["complete"].get<bool>()) << arm;
    double sr = 0;
    for (const auto& [id, row] : rows[arm]) sr += row["metrics"]["sr"].get<double>() / 2.0;
    EXPECT_NEAR(s["sr"].get<double>(), sr, 1e-12) << arm;
    EXPECT_TRUE(s.contains("false_alarm_rate")) << s.dump();
    EXPECT_EQ(summary["scenes"]["builtin_1"]["arms"][arm]["episodes"], 2) << arm;
  }
  // The paired differences are the means of the per-episode differences of the two arms' rows.
  const json& paired = summary["paired"]["repair_minus_off"];
  for (const std::string metric : {"sr", "spl", "osr", "ne", "ndtw", "collisions"}) {
    double mean = 0;
    for (const std::string& id : ids) {
      mean += (rows["repair"][id]["metrics"][metric].get<double>() - rows["off"][id]["metrics"][metric].get<double>()) / 2.0;
    }
    ASSERT_FALSE(paired[metric].is_null()) << metric;
    EXPECT_NEAR(paired[metric]["mean"].get<double>(), mean, 1e-12) << metric;
    EXPECT_EQ(paired[metric]["episodes"], 2) << metric;
    EXPECT_LE(paired[metric]["ci95"][0].get<double>(), mean + 1e-12) << metric;
    EXPECT_GE(paired[metric]["ci95"][1].get<double>(), mean - 1e-12) << metric;
  }
  EXPECT_FALSE(summary["paired"].contains("repair_minus_oracle")) << "the oracle arm was not run";
  const std::string md = testing::readWholeFile(fs::path(out) / "summary.md");
  EXPECT_NE(md.find("## Done when"), std::string::npos);
  EXPECT_NE(md.find("safety-cost --out " + out), std::string::npos) << "the command that produced it";
  EXPECT_NE(md.find("load average"), std::string::npos);

  // A rerun resumes: nothing runs again, no row is duplicated, the summary is the same.
  const CommandResult again = runAonav(tinyArgs(out, "off,repair"), CommandLimits{120.0});
  ASSERT_EQ(again.exit_code, 0) << again.describe();
  for (const std::string arm : {"off", "repair"}) {
    EXPECT_EQ(testing::jsonLines(scene / arm / "results.jsonl").size(), 2u) << arm;
    const std::string log = testing::readWholeFile(scene / (arm + ".log"));
    EXPECT_EQ(testing::occurrences(log, "aonav safety-cost unit:"), 2u) << log;
    EXPECT_NE(log.find("0 episode(s) to run"), std::string::npos) << log;
  }
  const json resumed = json::parse(testing::readWholeFile(fs::path(out) / "summary.json"));
  EXPECT_EQ(resumed["arms"], summary["arms"]);
  EXPECT_EQ(resumed["paired"], summary["paired"]);

  // The same folder under other settings is refused before anything is written: its rows would mix
  // two configurations.
  std::vector<std::string> other = tinyArgs(out, "off,repair");
  other.insert(other.end(), {"--set", "repair.max_iterations=500"});
  const std::string plan_before = testing::readWholeFile(fs::path(out) / "plan.json");
  const CommandResult refused = runAonav(other, CommandLimits{60.0});
  EXPECT_EQ(refused.exit_code, 2) << refused.describe();
  EXPECT_NE(refused.err.find("other settings"), std::string::npos) << refused.err;
  EXPECT_EQ(testing::readWholeFile(fs::path(out) / "plan.json"), plan_before);
  for (const std::string arm : {"off", "repair"}) EXPECT_EQ(testing::jsonLines(scene / arm / "results.jsonl").size(), 2u) << arm;

  // --report-only rebuilds the summary from the folder alone.
  fs::remove(fs::path(out) / "summary.json");
  const CommandResult report = runAonav({"safety-cost", "--out", out, "--report-only"}, CommandLimits{60.0});
  ASSERT_EQ(report.exit_code, 0) << report.describe();
  const json rebuilt = json::parse(testing::readWholeFile(fs::path(out) / "summary.json"));
  EXPECT_EQ(rebuilt["arms"], summary["arms"]);
  EXPECT_EQ(rebuilt["paired"], summary["paired"]);

  // Issue 23: false alarms by true clearance. The bands split every arm's truly free candidates and
  // false alarms; each truly free candidate's decisions.jsonl truth holds its clearance, no truly
  // colliding one does.
  const char* kBands[] = {"below_1cm", "1_to_2cm", "2_to_5cm", "5cm_or_more"};
  for (const std::string arm : {"off", "repair"}) {
    const json& by_clearance = summary["arms"][arm]["false_alarms_by_clearance"];
    EXPECT_EQ(by_clearance["episodes_recorded"], 2) << arm;
    long truly_free = 0, refused_free = 0;
    for (const char* band : kBands) {
      truly_free += by_clearance["bands"][band]["truly_free"].get<long>();
      refused_free += by_clearance["bands"][band]["refused"].get<long>();
    }
    EXPECT_EQ(truly_free, summary["arms"][arm]["truly_free_candidates"].get<long>()) << arm;
    EXPECT_EQ(refused_free, summary["arms"][arm]["false_alarms_total"].get<long>()) << arm;
    int with_clearance = 0;
    for (const json& d : testing::jsonLines(scene / arm / "decisions.jsonl")) {
      for (const json& c : d["candidates"]) {
        const json& truth = c["truth"];
        if (truth["raw_truly_collides"].get<bool>()) {
          EXPECT_FALSE(truth.contains("clearance_m")) << truth.dump();
          continue;
        }
        ASSERT_TRUE(truth.contains("clearance_m")) << truth.dump();
        EXPECT_GE(truth["clearance_m"].get<double>(), 0.0);
        EXPECT_LE(truth["clearance_m"].get<double>(), 0.10);
        ++with_clearance;
      }
    }
    EXPECT_EQ(with_clearance, truly_free) << arm;
  }
  EXPECT_NE(testing::readWholeFile(fs::path(out) / "summary.md").find("False alarms by true clearance"), std::string::npos);

  // An old folder: the off arm's rows without the bands (written before the judge measured them)
  // are reported as not recorded, never as 0; the repair arm's are unchanged.
  {
    std::string text;
    for (json row : testing::jsonLines(scene / "off" / "results.jsonl")) {
      row["stats"].erase("false_alarms_by_clearance");
      text += row.dump() + "\n";
    }
    std::ofstream(scene / "off" / "results.jsonl", std::ios::trunc) << text;
  }
  const CommandResult old = runAonav({"safety-cost", "--out", out, "--report-only"}, CommandLimits{60.0});
  ASSERT_EQ(old.exit_code, 0) << old.describe();
  const json old_summary = json::parse(testing::readWholeFile(fs::path(out) / "summary.json"));
  EXPECT_EQ(old_summary["arms"]["off"]["false_alarms_by_clearance"]["episodes_recorded"], 0);
  EXPECT_TRUE(old_summary["arms"]["off"]["false_alarms_by_clearance"]["bands"].is_null());
  EXPECT_EQ(old_summary["arms"]["off"]["false_alarms_total"], summary["arms"]["off"]["false_alarms_total"]);
  EXPECT_EQ(old_summary["arms"]["repair"], summary["arms"]["repair"]);
  const std::string old_md = testing::readWholeFile(fs::path(out) / "summary.md");
  EXPECT_NE(old_md.find("| off (recorded in 0 of 2 episodes) | not recorded | not recorded"), std::string::npos)
      << old_md;
  EXPECT_NE(old_md.find("Not recorded: "), std::string::npos) << old_md;
}

// A unit that cannot run (its folder is locked by another process) is named with its log; the other
// unit still runs and is summarised; the exit code says a unit failed.
TEST(SafetyCost, AFailingUnitIsNamedWithItsLogAndTheOthersGoOn) {
  ScratchDirectory dir;
  const std::string out = dir / "cost";
  const fs::path off = fs::path(out) / "scenes" / "builtin_1" / "off";
  fs::create_directories(off);
  const int lock = ::open((off / ".aonav.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  ASSERT_GE(lock, 0);
  ASSERT_EQ(::flock(lock, LOCK_EX | LOCK_NB), 0);
  const CommandResult r = runAonav(tinyArgs(out, "off,repair"), CommandLimits{120.0});
  ::close(lock);
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  EXPECT_NE(r.err.find("1 of 2 unit(s) failed: builtin_1/off"), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find((fs::path(out) / "scenes" / "builtin_1" / "off.log").string()), std::string::npos) << r.describe();
  const json summary = json::parse(testing::readWholeFile(fs::path(out) / "summary.json"));
  EXPECT_EQ(summary["arms"]["repair"]["episodes"], 2);
  EXPECT_EQ(summary["arms"]["off"]["episodes"], 0);
  ASSERT_EQ(summary["failed_units"].size(), 1u);
  EXPECT_EQ(summary["failed_units"][0]["arm"], "off");
  EXPECT_NE(testing::readWholeFile(fs::path(out) / "summary.md").find("Units that failed"), std::string::npos);
}

TEST(SafetyCost, ADryRunListsEveryUnitLongestFirstAndWritesNothing) {
  ScratchDirectory dir;
  const std::string out = dir / "cost";
  const std::string home = dir / "home.ply";  // only named: a dry run loads nothing
  std::ofstream(home) << "ply\nformat ascii 1.0\nend_header\n";
  const CommandResult r = runAonav({"safety-cost", "--out", out, "--apartments", "2", "--first-apartment", "5", "--arms",
                                    "off,check,oracle", "--home", home, "--home-episodes", "4", "--dry-run"});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_FALSE(fs::exists(out));
  const json plan = json::parse(r.out);
  ASSERT_EQ(plan["scenes"].size(), 3u);
  EXPECT_EQ(plan["scenes"][1]["scene"], "builtin:5");
  EXPECT_EQ(plan["scenes"][2]["scene"], "builtin:6");
  EXPECT_EQ(plan["episodes_per_arm"], 4 + 2 * 32);
  ASSERT_EQ(plan["units"].size(), 9u);
  // Home's 4 episodes take about 9 x an apartment's each, more than 32 of an apartment's: its units go first.
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(plan["units"][i]["scene"], "home") << "the longest units first";
  std::set<std::string> seen;
  for (const json& u : plan["units"]) {
    const std::string command = u["command"].get<std::string>();
    seen.insert(u["scene"].get<std::string>() + "/" + u["arm"].get<std::string>());
    EXPECT_NE(command.find("run --safety " + u["arm"].get<std::string>()), std::string::npos) << command;
    EXPECT_NE(command.find("scenes/" + u["scene"].get<std::string>() + "/episodes.json.gz"), std::string::npos) << command;
    EXPECT_NE(command.find("llm.high.provider=oracle"), std::string::npos) << command;
  }
  EXPECT_EQ(seen.size(), 9u);
  EXPECT_NE(plan["units"][0]["command"].get<std::string>().find("sim.scale=0.0254"), std::string::npos);
}

TEST(SafetyCost, BadInputExitsTwoNamingTheOptionBeforeAnythingIsWritten) {
  ScratchDirectory dir;
  const std::string out = dir / "cost";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--arms", "off,bogus"}, "--arms = off,bogus"},
      {{"--apartments", "0"}, "--apartments = 0"},
      {{"--home", (dir / "missing.dae")}, "--home = " + (dir / "missing.dae")},
      {{"--jobs", "0"}, "--jobs = 0"},
      {{"--episodes-per-scene", "-1"}, "--episodes-per-scene = -1"},
      {{"--home-episodes", "-2"}, "--home-episodes = -2"},
      {{"--min-geodesic", "-1"}, "--min-geodesic = -1"},
      {{"--set", "safety.mode=off"}, "safety.mode"},
      {{"--set", "no.such_key=1"}, "no.such_key"},
  };
  for (const auto& [args, needle] : cases) {
    std::vector<std::string> full = {"safety-cost", "--out", out};
    full.insert(full.end(), args.begin(), args.end());
    const CommandResult r = runAonav(full);
    EXPECT_REFUSED(r, needle);
    EXPECT_FALSE(fs::exists(out)) << needle;
  }
  // --report-only on a folder without a plan.
  EXPECT_REFUSED(runAonav({"safety-cost", "--out", out, "--report-only"}), "plan.json");
}

// A mesh named like an apartment's folder (builtin_1.ply) ran both scenes into OUT/scenes/builtin_1.
TEST(SafetyCost, AHomeMeshNamedLikeAnApartmentsFolderIsRefused) {
  ScratchDirectory dir;
  const std::string out = dir / "cost";
  const std::string home = dir / "builtin_1.ply";
  std::ofstream(home) << "ply\nformat ascii 1.0\nend_header\n";
  const CommandResult r = runAonav({"safety-cost", "--out", out, "--apartments", "1", "--home", home, "--dry-run"});
  EXPECT_REFUSED(r, "--home = " + home + ": its scene name builtin_1 is also builtin:1's folder name");
  // Another apartment range: no clash.
  const CommandResult fine =
      runAonav({"safety-cost", "--out", out, "--apartments", "1", "--first-apartment", "2", "--home", home, "--dry-run"});
  EXPECT_EQ(fine.exit_code, 0) << fine.describe();
}

// Issue 27: the units' commands name the --config file, not its contents: a file edited between
// two invocations left every command as it was, and the units resumed into rows of the first
// configuration. Each unit folder's rows are checked as its aonav run checks them, before plan.json
// is written, and the refusal names the key.
TEST(SafetyCost, AConfigFileWhoseContentsChangedIsRefusedNamingTheKey) {
  ScratchDirectory dir;
  const std::string config = dir / "cost.yaml";
  testing::writeWholeFile(config, "robot:\n  radius: 0.1\n");
  const std::string out = dir / "cost";
  std::vector<std::string> args = tinyArgs(out, "off");
  args.insert(args.end(), {"--config", config});
  const CommandResult first = runAonav(args, CommandLimits{120.0});
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const fs::path unit = fs::path(out) / "scenes" / "builtin_1" / "off";
  const std::string rows = testing::readWholeFile(unit / "results.jsonl");
  const std::string plan = testing::readWholeFile(fs::path(out) / "plan.json");
  testing::writeWholeFile(config, "robot:\n  radius: 0.12\n");
  const CommandResult refused = runAonav(args, CommandLimits{60.0});
  EXPECT_REFUSED(refused, "holds unit builtin_1/off run with other settings");
  EXPECT_NE(refused.err.find("robot.radius: 0.1 then, 0.12 now"), std::string::npos) << refused.err;
  EXPECT_EQ(testing::readWholeFile(fs::path(out) / "plan.json"), plan);
  EXPECT_EQ(testing::readWholeFile(unit / "results.jsonl"), rows);
  testing::writeWholeFile(config, "robot:\n  radius: 0.1\n");
  const CommandResult again = runAonav(args, CommandLimits{120.0});
  EXPECT_EQ(again.exit_code, 0) << again.describe();
  EXPECT_EQ(testing::readWholeFile(unit / "results.jsonl"), rows);
}

}  // namespace
}  // namespace aonav::testing
