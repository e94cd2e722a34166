// SPDX-License-Identifier: Apache-2.0
// `aonav safety-cost` (issue 23): one command, every safety arm on the same generated episodes of
// several scenes, each (scene, arm) a child `aonav run` (so a rerun resumes where it stopped), at
// most --jobs at once; then one pooled report with paired bootstrap differences and the targets.
#include "aonav/evaluation/safety_cost.hpp"

#include <chrono>
#include <filesystem>
#include <iostream>
#include <thread>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/folder_lock.hpp"
#include "aonav/evaluation/json_output.hpp"
#include "aonav/executive/config.hpp"
#include "safety_cost_parts.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;
using internal::cpuModel;
using internal::loadAverage;
using internal::parseArms;
using internal::planJson;
using internal::planScenes;
using internal::PlannedScene;
using internal::planUnits;
using internal::prepareEpisodes;
using internal::refuseOtherSettings;
using internal::refuseOtherSetups;
using internal::runUnits;
using internal::sceneSets;
using internal::secondsSince;
using internal::summaryMarkdown;
using internal::thisCommandLine;
using internal::Unit;
using internal::UnitRun;
using internal::utcNow;
using internal::validate;

SafetyCostReport runSafetyCost(const SafetyCostOptions& o, const executive::SecretLookup& secrets) {
  const auto t0 = std::chrono::steady_clock::now();
  const json load_start = loadAverage();
  const std::string started = utcNow();
  validate(o);
  const std::vector<std::string> arms = parseArms(o.arms);
  std::vector<PlannedScene> scenes = planScenes(o);
  // The config loads (a bad --set key names itself), and so does every arm's (an arm the executive
  // does not know), before anything is written.
  executive::loadConfig(o.config_file, sceneSets(o, scenes.front()));
  for (const std::string& arm : arms) {
    std::vector<std::string> sets = sceneSets(o, scenes.front());
    sets.push_back("safety.mode=" + arm);
    try {
      executive::loadConfig(o.config_file, sets);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(std::string("--arms = ") + o.arms + ": arm " + arm + ": " + e.what());
    }
  }
  if (o.dry_run) {
    json plan = planJson(o, scenes, arms, planUnits(o, scenes, arms));
    plan["dry_run"] = true;
    for (json& s : plan["scenes"]) s["episodes_exist"] = fs::is_regular_file(s["episodes_file"].get<std::string>());
    return {plan, ""};
  }
  if (fs::exists(o.out) && !fs::is_directory(o.out)) throwInvalid("--out", o.out, "is not a folder");
  if (o.report_only && !fs::is_regular_file(fs::path(o.out) / "plan.json")) {
    throwInvalid("--report-only", o.out, "no " + (fs::path(o.out) / "plan.json").string() +
                                             " (run aonav safety-cost --out " + o.out + " first)");
  }
  const FolderLock lock(o.out);
  json failed_units = json::array();
  if (!o.report_only) {
    const std::vector<Unit> units = planUnits(o, scenes, arms);
    refuseOtherSettings(o.out, units, scenes);
    prepareEpisodes(o, scenes);
    refuseOtherSetups(o, secrets, units, scenes);
    writeTextFileAtomic((fs::path(o.out) / "plan.json").string(), dumpAnswer(planJson(o, scenes, arms, units)) + "\n");
    fs::remove(fs::path(o.out) / "run.json");  // an earlier invocation's facts are not this one's
    // --resume-other-build goes to every unit's aonav run, not into plan.json's commands (the flag
    // accepts a folder; it is not one of its settings).
    std::vector<Unit> unit_commands = units;
    if (o.resume_other_build) {
      std::cerr << "aonav safety-cost: --resume-other-build: units' rows made by another aonav build are resumed\n";
      for (Unit& u : unit_commands) u.argv.push_back("--resume-other-build");
    }
    const std::vector<UnitRun> runs = runUnits(unit_commands, scenes, o.jobs, t0);
    json unit_list = json::array();
    for (size_t i = 0; i < units.size(); ++i) {
      json u = {{"scene", scenes[units[i].scene].name}, {"arm", units[i].arm}, {"exit_code", runs[i].exit_code},
                {"signal", runs[i].signal}, {"seconds", runs[i].seconds}, {"log", units[i].log}};
      if (runs[i].exit_code != 0) failed_units.push_back(u);
      unit_list.push_back(std::move(u));
    }
    const json run = {{"units", unit_list},
                      {"machine", {{"cores", std::thread::hardware_concurrency()}, {"cpu", cpuModel()},
                                   {"jobs", o.jobs}, {"started", started}, {"load_start", load_start},
                                   {"load_end", loadAverage()}, {"wall_s", secondsSince(t0)},
                                   {"units_run", units.size()}}}};
    writeTextFileAtomic((fs::path(o.out) / "run.json").string(), dumpAnswer(run) + "\n");
  }
  json summary = summariseSafetyCost(o.out);
  if (o.report_only) summary["report_command"] = thisCommandLine();
  const std::string summary_json = (fs::path(o.out) / "summary.json").string();
  const std::string summary_md = (fs::path(o.out) / "summary.md").string();
  writeTextFileAtomic(summary_json, dumpAnswer(summary) + "\n");
  writeTextFileAtomic(summary_md, summaryMarkdown(summary));
  json files = {{"summary_json", summary_json}, {"summary_md", summary_md},
                {"plan", (fs::path(o.out) / "plan.json").string()}, {"run", (fs::path(o.out) / "run.json").string()}};
  std::cerr << "aonav safety-cost: table in " << summary_md << "\n";
  SafetyCostReport report{json{{"out", o.out}, {"summary", summary}, {"files", files}}, ""};
  if (!failed_units.empty()) {
    std::string names;
    for (const json& u : failed_units) {
      names += (names.empty() ? "" : "; ") + u["scene"].get<std::string>() + "/" + u["arm"].get<std::string>() +
               " (exit " + u["exit_code"].dump() + ", log " + u["log"].get<std::string>() + ")";
    }
    report.failure = std::to_string(failed_units.size()) + " of " + std::to_string(summary["units"].size()) +
                     " unit(s) failed: " + names + "; the others ran and are in the summary; rerun to resume";
  }
  return report;
}

}  // namespace aonav::evaluation
