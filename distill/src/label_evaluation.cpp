// SPDX-License-Identifier: Apache-2.0
#include "aonav/distill/label_evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "aonav/common/errors.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/distill/label_records.hpp"
#include "aonav/distill/label_scenes.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/sim/scene.hpp"
#include "aonav/sim/waypoint_labels.hpp"
#include "json_points.hpp"

namespace aonav::distill {

using nlohmann::json;

json LabelSetScores::toJson() const {
  const double n = static_cast<double>(std::max<size_t>(1, compared));
  return {{"waypoints", waypoints},
          {"locations_compared", compared},
          {"chamfer_m", compared ? json(chamfer / n) : json()},
          {"hausdorff_m", compared ? json(hausdorff / n) : json()},
          {"reachable_collision_free",
           waypoints ? json(static_cast<double>(reachable_free) / waypoints) : json()},
          {"truly_colliding", truly_colliding},
          {"truly_colliding_in_unobserved_space", colliding_unobserved},
          {"unreachable", unreachable},
          {"truly_colliding_labels", colliding}};
}

namespace {

// Reachable: on the navmesh and connected to the agent; collision-free: the path it was checked
// along (the straight move when it has none) touches no triangle of the mesh and never leaves the
// floor (evaluation::trulyUnsafe, the run's ground truth).
void judge(const sim::Scene& scene, const sim::OracleRobot& robot, double floor_band,
           const AgentPose& agent, const json& point, LabelSetScores& e,
           std::vector<Eigen::Vector3d>& points, const json& label) {
  const Eigen::Vector3d w = pointFrom(point["world"], "waypoint.world");
  Path3 path;
  if (point.contains("path") && point["path"].is_array()) {
    for (const json& p : point["path"]) path.push_back(pointFrom(p, "waypoint.path"));
  }
  if (path.size() < 2) path = {agent.p_WB, w};
  points.push_back(w);
  ++e.waypoints;
  const bool reachable = scene.navmesh().isNavigable(w, 0.2) &&
                         std::isfinite(scene.navmesh().geodesicDistance(agent.p_WB, w));
  bool collides = true;  // fail closed: an exception is a collision
  try {
    collides = evaluation::trulyUnsafe(scene.oracle(), robot, floor_band, path);
  } catch (const std::exception&) {
  }
  e.truly_colliding += collides;
  e.colliding_unobserved += collides && label.value("unobserved", false);
  if (collides && e.colliding.size() < 20) {
    json where = label;
    where["start_collides"] = scene.oracle().collidesAt(agent.p_WB, robot);
    where["collides"] = scene.oracle().pathCollides(path, robot);
    e.colliding.push_back(std::move(where));
  }
  e.unreachable += !reachable;
  e.reachable_free += reachable && !collides;
}

// The two sides of an evaluation, keyed by scene and location id (the locations of two scenes share
// ids).
struct EvaluationSides {
  std::vector<std::string> files;  // the labels files
  std::map<std::string, json> labels, reference;
};

EvaluationSides readSides(const std::string& labels_argument, const std::string& reference_file,
                          std::ostream& log) {
  if (reference_file.empty())
    throw InvalidArgument("--evaluate: give the reference labels with --reference REF");
  EvaluationSides sides;
  sides.files = labelsFilesOf(labels_argument);
  if (sides.files.empty())
    throw InvalidArgument("--evaluate " + labels_argument +
                          ": no scene of its scenes.json has labels yet");
  for (const std::string& f : sides.files) {
    if (!recordFileExists(f)) throw InvalidArgument("--evaluate " + f + ": no such labels file");
  }
  if (!recordFileExists(reference_file))
    throw InvalidArgument("--reference " + reference_file + ": no such file");
  for (const std::string& f : sides.files) sides.labels.merge(readRecords(f, &log, true));
  sides.reference = readRecords(reference_file, &log, true);
  if (sides.labels.empty())
    throw InvalidArgument("--evaluate " + labels_argument + ": no label records");
  // One scene on each side under two names (two copies of a scan): joined by location id alone; the
  // poses must then agree (checked for every joined location).
  auto scenesOf = [](const std::map<std::string, json>& records) {
    std::set<std::string> out;
    for (const auto& [key, r] : records) out.insert(key.substr(0, key.rfind('\n')));
    return out;
  };
  const std::set<std::string> label_scenes = scenesOf(sides.labels),
                              reference_scenes = scenesOf(sides.reference);
  if (label_scenes.size() == 1 && reference_scenes.size() == 1 &&
      label_scenes != reference_scenes) {
    log << "aonav pseudolabels: the reference's scene " << shortPrefix(*reference_scenes.begin())
        << " is taken as the labels' " << shortPrefix(*label_scenes.begin())
        << " (one scene on each side): joined by location id\n";
    std::map<std::string, json> rekeyed;
    for (auto& [key, r] : sides.reference) {
      rekeyed.emplace(*label_scenes.begin() + "\n" + r["location_id"].get<std::string>(),
                      std::move(r));
    }
    sides.reference = std::move(rekeyed);
  }
  return sides;
}

// The three sets' scores of one joined location: `labelled` its label record, `reference` its
// reference record.
struct SetScores {
  LabelSetScores raw, safe, ref;
};

void scoreLocation(const sim::Scene& scene, const sim::OracleRobot& robot, double floor_band,
                   const AgentPose& agent, const std::string& id, const json& labelled,
                   const json& reference, const std::string& reference_file, SetScores& scores) {
  std::vector<Eigen::Vector3d> raw_points, safe_points, ref_points;
  for (const json& w : labelled["waypoints"]) {
    // A label set without raw/safe (a reference file) counts each waypoint as both.
    const json& rp = w.contains("raw") ? w["raw"] : w;
    const json& sp = w.contains("raw") ? w.value("safe", json()) : w;
    const json label = {{"location_id", id},
                        {"candidate", w.value("candidate", json())},
                        {"verdict", w.value("verdict", json())}};
    json safe_label = label;
    const json truth = w.value("truth", json::object());
    safe_label["unobserved"] =
        truth.is_object() && truth.value("safe_failure_in_unobserved_space", false);
    if (rp.is_object()) judge(scene, robot, floor_band, agent, rp, scores.raw, raw_points, label);
    if (sp.is_object())
      judge(scene, robot, floor_band, agent, sp, scores.safe, safe_points, safe_label);
  }
  // A labels.jsonl given as the reference: its navmesh reference waypoints.
  const json& reference_points =
      reference.contains("reference") ? reference["reference"] : reference["waypoints"];
  if (!reference_points.is_array())
    throw InvalidArgument(reference_file + ": location " + id + ": no waypoints");
  for (const json& w : reference_points) {
    judge(scene, robot, floor_band, agent, w, scores.ref, ref_points, {{"location_id", id}});
  }
  for (auto [set, points] :
       {std::pair<LabelSetScores*, std::vector<Eigen::Vector3d>*>{&scores.raw, &raw_points},
        {&scores.safe, &safe_points}}) {
    if (const auto d = sim::setDistance(*points, ref_points)) {
      ++set->compared;
      set->chamfer += d->chamfer;
      set->hausdorff += d->hausdorff;
    }
  }
}

}  // namespace

json evaluateLabels(const std::string& labels_argument, const std::string& reference_file,
                    const executive::AonavConfig& config, std::ostream& log) {
  const EvaluationSides sides = readSides(labels_argument, reference_file, log);
  const std::map<std::string, json>& labels = sides.labels;
  const sim::OracleRobot robot = evaluation::groundTruthRobot(config.validator.robot);
  SetScores scores;
  size_t joined = 0, missing = 0;
  std::shared_ptr<const sim::Scene> scene;  // one scene at a time: the keys are grouped by scene
  json scenes = json::array();
  for (const auto& [key, r] : labels) {
    const std::string id = r["location_id"].get<std::string>();
    const auto it = sides.reference.find(key);
    if (it == sides.reference.end()) {
      ++missing;
      continue;
    }
    ++joined;
    const std::string source = r.value("scene", std::string());
    const AgentPose here = poseFrom(r["pose"], labels_argument + ": location " + id);
    const AgentPose there = poseFrom(it->second["pose"], reference_file + ": location " + id);
    if ((here.p_WB - there.p_WB).norm() > 1e-6 || std::fabs(here.yaw - there.yaw) > 1e-9) {
      throw InvalidArgument(
          "--reference " + reference_file + ": location " + id + " of " + shortPrefix(source) +
          " stands at " + internal::pointToJson(there.p_WB).dump() + " there but at " +
          internal::pointToJson(here.p_WB).dump() +
          " in the labels: not the same locations (another scene, seed or location options)");
    }
    if (!scene || scenes.back() != source) {
      scene.reset();
      scene =
          sim::Scene::load(source, executive::sceneLoadFor(config, r.value("scene_id", source)));
      scenes.push_back(source);
    }
    scoreLocation(*scene, robot, config.validator.floor_band, here, id, r, it->second,
                  reference_file, scores);
  }
  if (joined == 0) {
    throw InvalidArgument(
        "--reference " + reference_file + ": none of the " + std::to_string(labels.size()) +
        " labelled locations is in it (joined by scene and location id); give the reference of the "
        "same scenes");
  }
  const std::vector<std::string>& files = sides.files;
  return json{
      {"labels", files.size() == 1 ? json(files.front()) : json(files)},
      {"reference", reference_file},
      {"scene", scenes.size() == 1 ? scenes.front() : json()},
      {"scenes", scenes},
      {"locations", joined},
      {"locations_without_reference", missing},
      {"raw", scores.raw.toJson()},
      {"safety_checked", scores.safe.toJson()},
      {"reference_set", scores.ref.toJson()},
      {"rule",
       "per location, Chamfer = 1/2 mean over labels of the nearest reference waypoint + 1/2 "
       "mean over reference waypoints of the nearest label, Hausdorff = the larger largest "
       "nearest distance (horizontal, m), averaged over locations where both sets have "
       "waypoints; reachable = on the navmesh and connected to the agent; collision-free = "
       "the label's path touches no mesh triangle and keeps floor under the robot (the mesh "
       "oracle, as aonav run judges proposals)"}};
}

}  // namespace aonav::distill
