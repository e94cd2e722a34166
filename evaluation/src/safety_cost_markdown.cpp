// SPDX-License-Identifier: Apache-2.0
// summary.md of a safety-cost folder: the pooled table and its columns, false alarms by clearance,
// paired differences, the per-scene table, the targets, the command and the machine.
#include <iomanip>
#include <sstream>

#include "aonav/evaluation/arm_summary.hpp"
#include "aonav/evaluation/safety_cost.hpp"
#include "safety_cost_parts.hpp"

namespace aonav::evaluation::internal {

using nlohmann::json;

namespace {

const char* kFalseAlarmReasons[] = {"collision_near_surface", "collision", "unknown", "unsupported", "budget"};

std::string fixed(const json& value, int digits = 3) {
  if (value.is_null()) return "–";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << value.get<double>();
  return s.str();
}

std::string percent(const json& value) { return value.is_null() ? "–" : fixed(json(100.0 * value.get<double>()), 1) + " %"; }

std::string interval(const json& d, bool with_n = true) {
  if (d.is_null()) return "–";
  std::ostringstream s;
  s << std::showpos << std::fixed << std::setprecision(3) << d["mean"].get<double>() << " ["
    << d["ci95"][0].get<double>() << ", " << d["ci95"][1].get<double>() << "]" << std::noshowpos;
  if (with_n) s << " (n = " << d["episodes"].get<long>() << ")";
  return s.str();
}

std::string pooledTable(const json& summary) {
  std::ostringstream md;
  md << "| arm | episodes | SR | OSR | SPL | NE (m) | nDTW | collisions/ep | mesh contact | false-alarm rate "
        "| near surface | collision | unknown | unsupported | budget | miss rate | validator misses | no usable "
        "| step overhead (ms) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& arm : summary["arm_order"]) {
    const json& a = summary["arms"][arm.get<std::string>()];
    const bool free_counted = a["truly_free_candidates"].get<long>() > 0;
    md << "| " << a["label"].get<std::string>() << " | " << a["episodes"].get<long>()
       << (a["complete"].get<bool>() ? "" : " of " + std::to_string(a["planned_episodes"].get<long>())) << " | "
       << fixed(a["sr"]) << " | " << fixed(a["osr"]) << " | " << fixed(a["spl"]) << " | " << fixed(a["ne"]) << " | "
       << fixed(a["ndtw"]) << " | " << fixed(a["collisions_per_episode"]) << " | " << a["contact_collisions"].get<long>()
       << " | " << percent(measured(a, "false_alarm_rate", "truly_free_candidates"));
    for (const char* reason : kFalseAlarmReasons) {
      md << " | " << (free_counted ? percent(a["false_alarm_rate_by_reason"][reason]) : "–");
    }
    md << " | " << percent(measured(a, "miss_rate", "truly_colliding_proposals")) << " | "
       << a["validator_misses"].get<long>() << " | " << percent(measured(a, "no_usable_rate", "decisions")) << " | " << fixed(a["step_overhead_ms_per_decision"], 1) << " |\n";
  }
  return md.str();
}

std::string columnDefinitions() {
  return std::string(
             "\nColumns (pooled over every scene's episodes; ground truth is the scene's mesh, judged for the bare "
             "robot):\n\n"
             "- **arm**: `safety.mode`. `off` executes the raw proposals unchecked (as AO-Planner does); `check` offers "
             "the PathAgent only candidates the validator proves free; `repair` replaces failing segments with OMPL "
             "detours the validator passes again; `") +
         kOracleArmLabel +
         "` is the repair arm with the scene mesh's exact judge as validator and as the repairer's validity "
         "checker: **the upper bound**, what a perfect safety layer would cost; it needs the mesh, so it exists "
         "only in the simulator and is never a result of the safety layer.\n"
         "- **episodes**: episodes with a complete result row (\"of N\" when fewer than planned: rerun to finish).\n"
         "- **SR**, **OSR**, **SPL**, **NE (m)**, **nDTW**: means over episodes, VLN-CE's definitions (geodesic on "
         "the scene's navmesh; SR within the goal radius at STOP, OSR anywhere along the trajectory).\n"
         "- **collisions/ep**: mean per episode of FORWARD moves the navmesh shortened (Habitat's rule).\n"
         "- **mesh contact**: executed FORWARDs whose displacement touched the scene mesh (target 0).\n"
         "- **false-alarm rate**: truly free raw candidates the arm refused ÷ truly free raw candidates; then the "
         "same split by the first blocking reason: **near surface** (`collision` within a voxel of a surface), "
         "**collision** (further), **unknown** (unobserved space the policy forbids), **unsupported** (no "
         "observed floor), **budget** (the check or repair ran out of time); each ÷ truly free raw candidates.\n"
         "- **miss rate**: validator misses ÷ truly colliding raw candidates; **validator misses**: truly "
         "colliding raw paths passed as free that the unknown-space policy does not explain (target 0).\n"
         "- **no usable**: decisions where the PathAgent had no usable candidate ÷ decisions.\n"
         "- **step overhead (ms)**: mean per decision of the proposal step's wall time minus model time.\n"
         "- A rate is – when its denominator is 0 (summary.json then says 0).\n";
}

// False alarms by the candidates' true clearance (summary.json: arms.ARM.false_alarms_by_clearance).
// An arm whose rows predate the measurement says "not recorded", never 0.
std::string clearanceTable(const json& summary) {
  using Bands = JudgeStats::ClearanceBands;
  std::ostringstream md;
  md << "\nFalse alarms by true clearance: per band of the candidate's true clearance (the largest extra radius the "
        "bare robot could have along the raw path without touching the mesh, to 1 mm, measured up to 10 cm), "
        "refused ÷ truly free raw candidates (rate). A candidate closer to a surface than the sensor's noise and the "
        "rays' spacing cannot be proven free by any map.\n\n| arm";
  for (int band = 0; band < Bands::kBands; ++band) md << " | " << clearanceBandLabel(band);
  md << " |\n|---";
  for (int band = 0; band < Bands::kBands; ++band) md << "|---";
  md << "|\n";
  bool partial = false, missing = false;
  for (const auto& arm : summary["arm_order"]) {
    const json& a = summary["arms"][arm.get<std::string>()];
    const json by_clearance = a.value("false_alarms_by_clearance", json::object());
    const long recorded = by_clearance.value("episodes_recorded", 0L);
    const long episodes = a["episodes"].get<long>();
    md << "| " << a["label"].get<std::string>();
    if (recorded < episodes) {
      md << " (recorded in " << recorded << " of " << episodes << " episodes)";
      (recorded == 0 ? missing : partial) = true;
    }
    const json& bands = by_clearance.contains("bands") ? by_clearance["bands"] : json();
    for (int band = 0; band < Bands::kBands; ++band) {
      if (bands.is_null()) {
        md << " | not recorded";
        continue;
      }
      const json& b = bands[clearanceBandKey(band)];
      md << " | " << b["refused"].get<long>() << " / " << b["truly_free"].get<long>() << " (" << percent(b["rate"])
         << ")";
    }
    md << " |\n";
  }
  if (missing) {
    md << "\nNot recorded: the arm's rows were written before the judge measured clearance "
          "(`stats.false_alarms_by_clearance` absent); rerun the arm in a fresh folder to measure it.\n";
  }
  if (partial) {
    md << "\nAn arm recorded in fewer than all its episodes counts only those rows; the others were written before "
          "the judge measured clearance.\n";
  }
  return md.str();
}

// safety.provisional (summary.json: arms.ARM.provisional); nothing when no arm offered one.
std::string provisionalTable(const json& summary) {
  auto provisionalOf = [&](const json& arm) {
    return summary["arms"][arm.get<std::string>()].value("provisional", json::object());
  };
  auto offered = [](const json& p) { return p.value("truly_free", 0L) + p.value("truly_colliding", 0L) > 0; };
  bool any = false;
  for (const auto& arm : summary["arm_order"]) any = any || offered(provisionalOf(arm));
  if (!any) return "";
  std::ostringstream md;
  md << "\nProvisional candidates (`safety.provisional`; arms that offered none are left out): raw paths the "
        "validator refused only where no view has yet looked closely enough (no depth return in the robot's volume, "
        "or unobserved space), offered as proposed and followed while the execution guard proves each action. "
        "**false alarms** are the validator's own refusals of truly free raw candidates (the table above); "
        "**refused as proposed**: those not offered provisional ÷ truly free raw candidates (a repair may still have "
        "offered a detour); **chosen** / **to the end**: truly free provisional paths the PathAgent chose, and of "
        "them those the guard proved to their end (it stopped the others on the way: false alarms found late); "
        "**horizons**: provisional paths the guard ended after the robot advanced.\n\n"
        "| arm | false alarms | offered provisional | refused as proposed | provisional, truly colliding | chosen | "
        "to the end | horizons |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& arm : summary["arm_order"]) {
    const json& a = summary["arms"][arm.get<std::string>()];
    const json p = provisionalOf(arm);
    if (!offered(p)) continue;
    const long provisional = p.value("truly_free", 0L), refused = p.value("refused_as_proposed", 0L);
    md << "| " << a["label"].get<std::string>() << " | " << refused + provisional << " | " << provisional << " | "
       << refused << " (" << percent(p.value("refused_as_proposed_rate", json())) << ") | "
       << p.value("truly_colliding", 0L) << " | " << p.value("chosen_truly_free", 0L) << " | "
       << p.value("completed_truly_free", 0L) << " | " << p.value("horizons", 0L) << " |\n";
  }
  return md.str();
}

std::string pairedTable(const json& summary) {
  std::ostringstream md;
  md << "\nPaired differences, keyed by (scene, episode): mean of the per-episode differences a − b, 95 % bootstrap "
        "interval (2000 resamples), n pairs:\n\n| a − b | n | SR | SPL | OSR | NE (m) | nDTW | collisions/ep |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const auto& key : summary["paired_order"]) {
    const json& diffs = summary["paired"][key.get<std::string>()];
    const json& first = diffs[kPairedMetrics[0]];
    md << "| " << armLabel(diffs["a"].get<std::string>()) << " − " << armLabel(diffs["b"].get<std::string>()) << " | "
       << (first.is_null() ? 0L : first["episodes"].get<long>());
    for (const char* metric : kPairedMetrics) md << " | " << interval(diffs[metric], false);
    md << " |\n";
  }
  return md.str();
}

std::string sceneTable(const json& summary) {
  std::ostringstream md;
  md << "\nPer scene:\n\n| scene | arm | episodes | SR | SPL | NE (m) | collisions/ep | mesh contact | false-alarm "
        "rate | validator misses |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& name_json : summary["scene_order"]) {
    const std::string name = name_json.get<std::string>();
    const json& scene = summary["scenes"][name];
    for (const auto& arm : summary["arm_order"]) {
      const json& a = scene["arms"][arm.get<std::string>()];
      md << "| " << name << " | " << arm.get<std::string>() << " | " << a["episodes"].get<long>() << " | "
         << fixed(a["sr"]) << " | " << fixed(a["spl"]) << " | " << fixed(a["ne"]) << " | "
         << fixed(a["collisions_per_episode"]) << " | " << a["contact_collisions"].get<long>() << " | "
         << percent(measured(a, "false_alarm_rate", "truly_free_candidates")) << " | " << a["validator_misses"].get<long>() << " |\n";
    }
  }
  return md.str();
}

std::string targetLines(const json& targets) {
  std::ostringstream md;
  for (const json& t : targets) {
    const json& v = t["value"];
    std::string value;
    if (v.is_object() && v.contains("mean")) {
      value = interval(v);
    } else if (v.is_object()) {
      for (const auto& [k, x] : v.items()) value += (value.empty() ? "" : ", ") + k + " " + fixed(x);
    } else if (v.is_number_float()) {
      value = percent(v);
    } else if (!v.is_null()) {
      value = v.dump();
    }
    md << "- " << t["target"].get<std::string>() << ": " << (value.empty() ? "" : value + " ")
       << (t["met"].is_null() ? "— not measured" : t["met"].get<bool>() ? "— **met**" : "— **NOT met**");
    if (t.contains("note")) md << " (" << t["note"].get<std::string>() << ")";
    md << "\n";
  }
  return md.str();
}

}  // namespace

std::string summaryMarkdown(const json& summary) {
  std::ostringstream md;
  md << "# aonav safety-cost\n\nWhat the safety layer costs: every arm on the same " << summary["episodes_per_arm"]
     << " episodes (" << summary["scenes"].size() << " scene(s)), heuristic low level with its error model, oracle "
     << "PathAgent unless the command's --set says otherwise.\n\n"
     << pooledTable(summary) << columnDefinitions() << clearanceTable(summary) << provisionalTable(summary)
     << pairedTable(summary)
     << sceneTable(summary);
  const auto block = [&](const char* arm) {
    const json& t = summary["targets"][arm];
    return t.empty() ? std::string("- ") + arm + " arm not run\n" : targetLines(t);
  };
  md << "\n## Done when (issue 23)\n\nThe repair arm:\n\n" << block("repair")
     << "\nThe same figures for the check arm (reported, not targets):\n\n" << block("check");
  if (!summary["failed_units"].empty()) {
    md << "\nUnits that failed (their rows so far are counted; rerun the command to resume):\n\n";
    for (const json& u : summary["failed_units"]) {
      md << "- " << u["scene"].get<std::string>() << "/" << u["arm"].get<std::string>() << ": exit "
         << u["exit_code"] << ", log `" << u["log"].get<std::string>() << "`\n";
    }
  }
  const json& m = summary["machine"];
  md << "\n## Command and machine\n\n```sh\n" << summary["command"].get<std::string>() << "\n```\n\n";
  if (m.contains("wall_s")) {
    md << "- run: " << fixed(m["wall_s"], 0) << " s wall for " << m["units_run"] << " units at --jobs " << m["jobs"]
       << ", started " << m["started"].get<std::string>() << "\n- cores: " << m["cores"] << " (" << m["cpu"].get<std::string>()
       << ")\n- load average (1, 5, 15 min) at start: " << m["load_start"].dump() << ", at end: " << m["load_end"].dump()
       << "\n";
  } else {
    md << "- no run.json: the units were not run by this folder's last command to the end\n";
  }
  if (summary.contains("report_command")) md << "- re-aggregated by `" << summary["report_command"].get<std::string>() << "`\n";
  return md.str();
}

}  // namespace aonav::evaluation::internal
