// SPDX-License-Identifier: Apache-2.0
#include "aonav/distill/label_records.hpp"

#include <filesystem>
#include <iomanip>
#include <sstream>
#include <system_error>
#include <utility>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/output_paths.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/waypoint_labels.hpp"
#include "json_points.hpp"

namespace aonav::distill {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json accountJson(const llm::CallAccount& a) {
  return {{"calls", a.calls},
          {"failed_calls", a.failed_calls},
          {"input_tokens", a.input_tokens},
          {"output_tokens", a.output_tokens},
          {"latency_s", a.latency_s},
          {"cost", a.cost}};
}

}  // namespace

std::string locationId(std::size_t i) {
  std::ostringstream s;
  s << std::setw(6) << std::setfill('0') << i;
  return s.str();
}

json poseJson(const AgentPose& pose) {
  return {{"position", internal::pointToJson(pose.p_WB)}, {"yaw", pose.yaw}};
}

Eigen::Vector3d pointFrom(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() ||
      !j[2].is_number()) {
    throw InvalidArgument(where + ": expected [x, y, z]");
  }
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

AgentPose poseFrom(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("yaw") || !j["yaw"].is_number())
    throw InvalidArgument(where + ": no pose.yaw");
  AgentPose pose;
  pose.p_WB = pointFrom(j.value("position", json()), where + ": pose.position");
  pose.yaw = j["yaw"].get<double>();
  return pose;
}

json waypointJson(const AgentPose& agent, const Path3& path) {
  const Eigen::Vector3d& w = path.back();
  const sim::PolarPoint q = sim::toPolar(agent, w);
  return {{"angle", q.angle},
          {"distance", q.distance},
          {"world", internal::pointToJson(w)},
          {"path", internal::pathToJson(path)}};
}

json locationRecord(const std::string& id, const std::string& scene, const AgentPose& pose,
                    const executive::StepProposal& step,
                    const std::vector<Eigen::Vector3d>& reference, const sim::Scene& truth,
                    const executive::AonavConfig& config,
                    std::shared_ptr<const octomap::OcTree> map,
                    const std::map<int, std::string>& unobserved) {
  // Ground truth of each label as aonav run judges proposals: the mesh oracle, and for a checked
  // label that truly fails, whether it fails in unobserved space the stated policy lets through.
  const sim::OracleRobot robot = evaluation::groundTruthRobot(config.validator.robot);
  const double band = config.validator.floor_band;
  const planning::OctreePathValidator judge(std::move(map), step.validator);
  json waypoints = json::array();
  for (const executive::ProposalCandidate& c : step.candidates) {
    json w = {{"candidate", c.id}, {"view", viewName(c.view)}, {"markers", c.markers}};
    // Fail closed: only a usable candidate (validator-proved free, or repaired and re-checked) is a
    // safety-checked label; everything else is rejected and says why.
    if (c.usable && c.safety == "free") {
      w["verdict"] = "free";
      w["why"] = "";
    } else if (c.usable && c.safety == "repaired") {
      w["verdict"] = "repaired";
      w["why"] = c.repair.message;
    } else {
      w["verdict"] = "rejected";
      std::string why = c.safety.rfind("dropped: ", 0) == 0 ? c.safety.substr(9) : c.safety;
      if (!c.error.empty()) why = "judging failed: " + c.error;
      w["why"] = why.empty() ? "not usable" : why;
    }
    w["raw"] = c.raw.size() >= 2 ? waypointJson(pose, c.raw) : json();
    w["safe"] =
        w["verdict"] != "rejected" && c.path.size() >= 2 ? waypointJson(pose, c.path) : json();
    if (w["verdict"] != "rejected" && w["safe"].is_null()) {
      w["verdict"] = "rejected";
      w["why"] = "the checked path has no waypoint";
    }
    if (w["verdict"] != "rejected" && unobserved.count(c.id)) {
      w["run_verdict"] =
          w["verdict"];  // what aonav run's policy says; the label is not a training target
      w["verdict"] = "rejected";
      w["why"] = unobserved.at(c.id);
      w["safe"] = json();
    }
    json t = json::object();
    if (c.raw.size() >= 2)
      t["raw_truly_unsafe"] = evaluation::trulyUnsafe(truth.oracle(), robot, band, c.raw);
    if (w["safe"].is_object() ||
        w.contains("run_verdict")) {  // the label check's rejects: judged as run passed them
      const bool unsafe = evaluation::trulyUnsafe(truth.oracle(), robot, band, c.path);
      t["safe_truly_unsafe"] = unsafe;
      t["safe_failure_in_unobserved_space"] =
          unsafe &&
          evaluation::failureLiesInUnobservedSpace(truth.oracle(), robot, band, judge, c.path);
    }
    w["truth"] = std::move(t);
    waypoints.push_back(std::move(w));
  }
  json answers = json::array();
  llm::CallAccount cost;
  for (const executive::ViewProposal& v : step.views) {
    json a = {{"view", viewName(v.view)},
              {"ok", static_cast<bool>(v.low.answer)},
              {"raw_text", v.low.raw_text},
              {"skipped", v.markers.skipped}};
    if (v.low.answer) {
      a["paths"] = v.low.answer->paths;
    } else {
      a["error"] = v.low.answer.error().code + ": " + v.low.answer.error().message;
    }
    answers.push_back(std::move(a));
    cost.calls += v.low.account.calls;
    cost.failed_calls += v.low.account.failed_calls;
    cost.input_tokens += v.low.account.input_tokens;
    cost.output_tokens += v.low.account.output_tokens;
    cost.latency_s += v.low.account.latency_s;
    cost.cost += v.low.account.cost;
  }
  json ref = json::array();
  for (const Eigen::Vector3d& r : reference) ref.push_back(waypointJson(pose, {pose.p_WB, r}));
  return {{"location_id", id},      {"scene", scene},
          {"pose", poseJson(pose)}, {"waypoints", waypoints},
          {"raw_answers", answers}, {"cost", accountJson(cost)},
          {"reference", ref},       {"status", step.llm_failed ? "llm_failed" : "ok"},
          {"seconds", step.seconds}};
}

json readSmallJson(const std::string& file) {
  const std::string text = readTextFile(file);
  requireJsonNesting(text, file);
  return json::parse(text, nullptr, false);
}

std::map<std::string, json> readRecords(const std::string& file, std::ostream* report,
                                        bool by_scene) {
  std::map<std::string, json> out;
  if (!recordFileExists(file)) return out;
  RecordFileReader in(file);  // a regular file only, each line and the whole bounded
  std::string line;
  while (in.next(line)) {
    const size_t number = in.lineNumber();
    json r;
    try {
      requireJsonNesting(line, file + ":" + std::to_string(number));
      r = json::parse(line, nullptr, false);
    } catch (const InvalidArgument&) {
      r = json();  // nested too deep to be a record
    }
    const bool ok = r.is_object() && r.contains("location_id") && r["location_id"].is_string() &&
                    r.contains("waypoints") && r["waypoints"].is_array() && r.contains("pose");
    if (!ok) {
      if (report)
        *report << file << ":" << number
                << ": not a complete label record; its location is labelled again\n";
      continue;
    }
    const std::string id = r["location_id"].get<std::string>();
    // The id names the location's view files in the export: a record (hand-edited, or from a
    // concatenated shard) whose id is a path would write outside the folder.
    requireFileNameComponent(id, file + ":" + std::to_string(number) + ": location_id");
    std::string key = id;
    if (by_scene) {
      std::string scene = r.value("scene", std::string());
      std::error_code ec;
      if (scene.rfind("builtin:", 0) != 0) {
        const fs::path real = fs::weakly_canonical(scene, ec);
        if (!ec) scene = real.string();
      }
      key = scene + "\n" + id;
    }
    if (!out.emplace(key, std::move(r)).second && report) {
      *report << file << ":" << number << ": a second record of location " << shortPrefix(id, 40)
              << "; the first one counts\n";
    }
  }
  return out;
}

std::vector<AgentPose> locationsFor(const sim::Scene& scene, const std::string& source,
                                    const sim::LabelLocationParams& params,
                                    const std::string& folder, const json& scene_setup) {
  const std::string file = (fs::path(folder) / "locations.json").string();
  json wanted = {{"scene", source},
                 {"locations", params.count},
                 {"seed", params.seed},
                 {"min_spacing", params.min_spacing},
                 {"headings", params.headings}};
  if (fs::is_regular_file(file)) {
    const json saved = readSmallJson(file);
    if (!saved.is_object() || !saved.contains("poses") || !saved["poses"].is_array()) {
      throw InvalidArgument(file + ": not a locations file written by aonav pseudolabels");
    }
    for (const auto& [key, value] : scene_setup.items()) {
      if (saved.contains(key)) wanted[key] = value;
    }
    for (const auto& [key, value] : wanted.items()) {
      if (saved.value(key, json()) != value) {
        throw InvalidArgument(file + ": " + key + " = " + saved.value(key, json()).dump() +
                              ", but this run asks " + value.dump() +
                              "; give another --out or the same options");
      }
    }
    if (saved["poses"].size() != static_cast<size_t>(params.count)) {
      throw InvalidArgument(file + ": " + std::to_string(saved["poses"].size()) +
                            " poses for locations = " + std::to_string(params.count) +
                            " (the file was changed); give another --out");
    }
    std::vector<AgentPose> poses;
    for (const json& p : saved["poses"]) poses.push_back(poseFrom(p, file));
    return poses;
  }
  std::vector<AgentPose> poses;
  try {
    poses = sim::sampleLabelLocations(scene, params);
  } catch (const InvalidArgument& e) {
    throw SceneCannotHoldLocations(e.what());
  }
  json doc = wanted;
  doc.update(scene_setup);
  doc["poses"] = json::array();
  for (const AgentPose& p : poses) doc["poses"].push_back(poseJson(p));
  writeTextFileAtomic(file, doc.dump() + "\n");
  return poses;
}

}  // namespace aonav::distill
