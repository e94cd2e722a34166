// SPDX-License-Identifier: Apache-2.0
// The summary of a safety-cost folder: pooled and per-scene arms, paired differences, the targets.
#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/arm_summary.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/safety_cost.hpp"
#include "safety_cost_parts.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

namespace internal {

// A rate of `a` that is not measured (null) when its denominator is 0: summariseArm says 0 there.
json measured(const json& a, const char* rate, const char* denominator) {
  return a[denominator].get<long>() > 0 ? a[rate] : json();
}

}  // namespace internal

namespace {

using internal::armLabel;
using internal::measured;

// An arm's summary (summariseArm: means, counters, false alarms by reason, miss and no-usable rates)
// with its label and whether every planned episode has its row.
json armJson(const std::string& arm, const std::vector<const json*>& rows, int planned) {
  std::vector<json> copies;
  for (const json* row : rows) copies.push_back(*row);
  const ArmSummary summary = summariseArm(arm, copies);
  json out = toJson(summary);
  out["label"] = armLabel(arm);
  out["planned_episodes"] = planned;
  out["complete"] = static_cast<int>(rows.size()) == planned;
  out["false_alarms_total"] = summary.falseAlarms();
  return out;
}

// (a, b) pairs reported as a − b: every arm − off, repair − oracle, check − oracle (those run).
std::vector<std::pair<std::string, std::string>> pairsOf(const std::vector<std::string>& arms) {
  const auto has = [&](const char* arm) { return std::find(arms.begin(), arms.end(), arm) != arms.end(); };
  std::vector<std::pair<std::string, std::string>> pairs;
  if (has("off")) {
    for (const std::string& arm : arms) {
      if (arm != "off") pairs.emplace_back(arm, "off");
    }
  }
  if (has("oracle") && has("repair")) pairs.emplace_back("repair", "oracle");
  if (has("oracle") && has("check")) pairs.emplace_back("check", "oracle");
  return pairs;
}

using RowsByKey = std::map<std::pair<std::string, std::string>, const json*>;  // (scene, episode_id)

json pairedJson(const RowsByKey& a, const RowsByKey& b) {
  json out = json::object();
  for (const char* metric : internal::kPairedMetrics) {
    std::vector<double> d;
    for (const auto& [key, row] : a) {
      const auto other = b.find(key);
      if (other != b.end()) d.push_back((*row)["metrics"][metric].get<double>() - (*other->second)["metrics"][metric].get<double>());
    }
    out[metric] = pairedDifference(d);
  }
  return out;
}

// One target of the "Done when": met, NOT met, or not measured (null).
json target(const std::string& what, const json& value, const json& met, const std::string& note = "") {
  json t = {{"target", what}, {"value", value}, {"met", met}};
  if (!note.empty()) t["note"] = note;
  return t;
}

json targetsFor(const std::string& arm, const json& arms, const json& paired) {
  json out = json::array();
  if (!arms.contains(arm)) return out;
  const json& a = arms[arm];
  if (arms.contains("off")) {
    const double sr = a["sr"].get<double>(), off = arms["off"]["sr"].get<double>();
    out.push_back(target(arm + " SR >= off SR", {{arm, sr}, {"off", off}}, sr >= off - 1e-12));
  } else {
    out.push_back(target(arm + " SR >= off SR", json(), json(), "off arm not run"));
  }
  const std::string key = arm + "_minus_oracle";
  if (paired.contains(key) && !paired[key]["spl"].is_null()) {
    const json& d = paired[key]["spl"];
    out.push_back(target(arm + " - oracle SPL >= -0.02", d, d["mean"].get<double>() >= -0.02,
                         "mean of paired differences; its 95 % interval is ci95"));
  } else {
    out.push_back(target(arm + " - oracle SPL >= -0.02", json(), json(), "oracle arm not run"));
  }
  const json false_alarms = measured(a, "false_alarm_rate", "truly_free_candidates");
  if (!false_alarms.is_null()) {
    out.push_back(target("false alarms <= 5 % of truly free raw candidates", false_alarms,
                         false_alarms.get<double>() <= 0.05 + 1e-12));
  } else {
    out.push_back(target("false alarms <= 5 % of truly free raw candidates", json(), json(),
                         "no truly free raw candidates counted"));
  }
  // safety.provisional: false alarms offered as proposed all the same. The line above stays the
  // validator's own refusals; this one says how many were refused as proposed, and what the chosen
  // provisional ones became.
  if (const json p = a.value("provisional", json::object());
      p.value("truly_free", 0L) > 0 && !p.value("refused_as_proposed_rate", json()).is_null()) {
    const json rate = p["refused_as_proposed_rate"];
    out.push_back(target("truly free raw candidates refused as proposed (false alarms not offered provisional) <= 5 %",
                         rate, rate.get<double>() <= 0.05 + 1e-12,
                         "safety.provisional, not the validator's own rate (the line above): " +
                             std::to_string(p["truly_free"].get<long>()) +
                             " false alarms offered as proposed; of the " +
                             std::to_string(p["chosen_truly_free"].get<long>()) + " the PathAgent chose, " +
                             std::to_string(p["completed_truly_free"].get<long>()) +
                             " were proven by the guard to their end"));
  }
  out.push_back(target("validator misses 0", a["validator_misses"], a["validator_misses"].get<long>() == 0));
  out.push_back(target("executed mesh contacts 0", a["contact_collisions"], a["contact_collisions"].get<long>() == 0));
  return out;
}

}  // namespace

json summariseSafetyCost(const std::string& out) {
  const fs::path plan_file = fs::path(out) / "plan.json";
  if (!fs::is_regular_file(plan_file)) {
    throw InvalidArgument(plan_file.string() + ": no plan (run aonav safety-cost --out " + out + " first)");
  }
  const json plan = json::parse(readTextFile(plan_file.string()));
  const fs::path run_file = fs::path(out) / "run.json";
  const json run = fs::is_regular_file(run_file) ? json::parse(readTextFile(run_file.string())) : json::object();
  const std::vector<std::string> arms = plan["arms"].get<std::vector<std::string>>();
  std::map<std::string, RowsByKey> by_key;  // per arm
  std::map<std::string, std::vector<json>> rows;  // owns every row read
  std::map<std::string, std::vector<const json*>> pooled;
  json scenes = json::object(), scene_order = json::array();
  int total = 0;  // episodes per arm
  for (const json& s : plan["scenes"]) {
    const std::string name = s["name"].get<std::string>();
    std::set<std::string> ids;
    for (const sim::Episode& e : sim::readEpisodes((internal::sceneFolder(out, name) / "episodes.json.gz").string()).episodes) {
      ids.insert(e.episode_id);
    }
    total += static_cast<int>(ids.size());
    json scene = {{"scene", s["scene"]}, {"episodes", ids.size()}, {"arms", json::object()}};
    for (const std::string& arm : arms) {
      std::vector<json>& kept = rows[name + "/" + arm];
      for (json& row : readResults((internal::sceneFolder(out, name) / arm).string())) {
        if (row["arm"] == arm && ids.count(row["episode_id"].get<std::string>())) kept.push_back(std::move(row));
      }
      std::vector<const json*> mine;
      for (const json& row : kept) {
        mine.push_back(&row);
        by_key[arm][{name, row["episode_id"].get<std::string>()}] = &row;
      }
      pooled[arm].insert(pooled[arm].end(), mine.begin(), mine.end());
      scene["arms"][arm] = armJson(arm, mine, static_cast<int>(ids.size()));
    }
    scenes[name] = scene;
    scene_order.push_back(name);
  }
  json arms_json = json::object();
  for (const std::string& arm : arms) arms_json[arm] = armJson(arm, pooled[arm], total);
  json paired = json::object(), paired_order = json::array();
  for (const auto& [a, b] : pairsOf(arms)) {
    json d = pairedJson(by_key[a], by_key[b]);
    d["a"] = a;
    d["b"] = b;
    paired[a + "_minus_" + b] = d;
    paired_order.push_back(a + "_minus_" + b);
  }
  json failed = json::array();
  for (const json& u : run.value("units", json::array())) {
    if (u["exit_code"] != 0) failed.push_back(u);
  }
  json machine = run.value("machine", json::object());
  return {{"arms", arms_json}, {"arm_order", arms}, {"paired", paired}, {"paired_order", paired_order},
          {"scenes", scenes}, {"scene_order", scene_order},
          {"episodes_per_arm", total},
          {"targets", {{"repair", targetsFor("repair", arms_json, paired)}, {"check", targetsFor("check", arms_json, paired)}}},
          {"command", plan["command"]}, {"machine", machine}, {"units", run.value("units", json::array())},
          {"failed_units", failed}};
}
}  // namespace aonav::evaluation
