// SPDX-License-Identifier: Apache-2.0
#include "pseudolabels_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/text.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/reference_waypoints.hpp"
#include "aonav/sim/waypoint_labels.hpp"
#include "cost_control.hpp"
#include "json_output.hpp"
#include "run_command.hpp"

namespace aonav::apps {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr int kLowLevelViews = 4;  // front, left, back, right: one low-level call each

bool callsAModel(const std::string& provider) {
  return provider == "openai" || provider == "gemini" || provider == "replay";
}

json poseJson(const AgentPose& pose) { return {{"position", toJson(pose.p_WB)}, {"yaw", pose.yaw}}; }

Eigen::Vector3d vec3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number()) {
    throw InvalidArgument(where + ": expected [x, y, z]");
  }
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

AgentPose poseFrom(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("yaw") || !j["yaw"].is_number()) throw InvalidArgument(where + ": no pose.yaw");
  AgentPose pose;
  pose.p_WB = vec3(j.value("position", json()), where + ": pose.position");
  pose.yaw = j["yaw"].get<double>();
  return pose;
}

// A waypoint of a label set: polar (from the agent) and world, with the path it was checked along.
json pointJson(const AgentPose& agent, const Path3& path) {
  const Eigen::Vector3d& w = path.back();
  const sim::PolarPoint q = sim::toPolar(agent, w);
  return {{"angle", q.angle}, {"distance", q.distance}, {"world", toJson(w)}, {"path", toJson(path)}};
}

json accountJson(const llm::CallAccount& a) {
  return {{"calls", a.calls}, {"failed_calls", a.failed_calls}, {"input_tokens", a.input_tokens},
          {"output_tokens", a.output_tokens}, {"latency_s", a.latency_s}, {"cost", a.cost}};
}

// The label-only check of the blind region (not part of aonav run's policy): the run's validator lets
// unobserved space through in the cameras' blind region around the agent's feet, so a label it passes
// is not yet proven free there. A training target must be: one map is built from the location's
// views, the four views rendered at every point after the first of every usable label's path (the
// robot looking around where it would stand) and at up to kAuditNeighbours other sampled locations
// 1.3-3 m away (navigable poses whose views look at the agent's feet from outside their blind
// region), and each label's path must pass the validator on it with unknown space an obstacle
// everywhere except in the robot's own footprint at the agent (floor check included). Returns, per
// usable candidate id that fails, why; an exception fails every label of the location (fail closed).
constexpr size_t kAuditNeighbours = 6;

std::map<int, std::string> observedPathCheck(const sim::Scene& scene, const executive::AonavConfig& config,
                                             const Observation& start, const AgentPose& pose,
                                             const std::vector<AgentPose>& locations,
                                             const executive::StepProposal& step) {
  std::map<int, std::string> failed;
  std::vector<const executive::ProposalCandidate*> usable;
  for (const executive::ProposalCandidate& c : step.candidates) {
    if (c.usable && c.path.size() >= 2) usable.push_back(&c);
  }
  if (usable.empty()) return failed;
  try {
    perception::OccupancyMapBuilder audit(config.map);
    audit.insertViews(perception::depthViewsOf(start));
    auto look = [&](const Eigen::Vector3d& p) {
      AgentPose there = pose;
      there.p_WB = p;
      audit.insertViews(perception::depthViewsOf(sim::renderObservation(scene, there, config.sim)));
    };
    std::vector<std::pair<double, Eigen::Vector3d>> near;
    for (const AgentPose& l : locations) {
      const double d = (l.p_WB - pose.p_WB).head<2>().norm();
      if (d < 1.3 || d > 3.0 || std::fabs(l.p_WB.z() - pose.p_WB.z()) > 0.2) continue;
      bool seen = false;  // the sampled headings repeat each point
      for (const auto& q : near) seen = seen || (q.second - l.p_WB).norm() < 1e-6;
      if (!seen) near.emplace_back(d, l.p_WB);
    }
    std::sort(near.begin(), near.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    for (size_t k = 0; k < near.size() && k < kAuditNeighbours; ++k) look(near[k].second);
    for (const executive::ProposalCandidate* c : usable) {
      for (size_t k = 1; k < c->path.size(); ++k) look(c->path[k]);
    }
    // Unknown space is an obstacle except in the cone from the camera to the robot's own footprint
    // disc on the floor (the space it stands in, free and supported because it stands there): the
    // validator's blind region with the field of view widened until the region is that cone.
    planning::ValidatorParams strict = step.validator;
    strict.unknown = planning::UnknownSpace::kBlindRegion;
    strict.viewpoint = planning::Viewpoint{pose.p_WB, std::nullopt};
    strict.camera_vfov_deg = 360.0 / kPi * std::atan(strict.camera_height / strict.robot.radius);
    const planning::OctreePathValidator validator(audit.shared(), strict);
    for (const executive::ProposalCandidate* c : usable) {
      const planning::PathVerdict v = validator.validate(c->path);
      if (const auto b = v.firstBlocked()) {
        const planning::SegmentVerdict& s = v.segments[*b];
        failed[c->id] = std::string("not proven free in observed space (label check): segment ") + std::to_string(*b) +
                        " " + planning::toString(s.status) +
                        (s.first_hit ? " at " + toJson(*s.first_hit).dump() : std::string());
      }
    }
  } catch (const std::exception& e) {
    for (const executive::ProposalCandidate* c : usable) failed[c->id] = std::string("label check failed: ") + e.what();
  }
  return failed;
}

// One record: the pose, every candidate's waypoint raw and after the safety layer with its verdict,
// the model's raw answers, the cost, and the navmesh's reference waypoints.
json locationRecord(const std::string& id, const std::string& scene, const AgentPose& pose,
                    const executive::StepProposal& step, const std::vector<Eigen::Vector3d>& reference,
                    const sim::Scene& truth, const executive::AonavConfig& config,
                    std::shared_ptr<const octomap::OcTree> map, const std::map<int, std::string>& unobserved) {
  // Ground truth of each label as aonav run judges proposals: the mesh oracle, and for a checked
  // label that truly fails, whether it fails in unobserved space the stated policy lets through.
  const sim::OracleRobot robot = executive::groundTruthRobot(config.validator.robot);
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
    w["raw"] = c.raw.size() >= 2 ? pointJson(pose, c.raw) : json();
    w["safe"] = w["verdict"] != "rejected" && c.path.size() >= 2 ? pointJson(pose, c.path) : json();
    if (w["verdict"] != "rejected" && w["safe"].is_null()) {
      w["verdict"] = "rejected";
      w["why"] = "the checked path has no waypoint";
    }
    if (w["verdict"] != "rejected" && unobserved.count(c.id)) {
      w["run_verdict"] = w["verdict"];  // what aonav run's policy says; the label is not a training target
      w["verdict"] = "rejected";
      w["why"] = unobserved.at(c.id);
      w["safe"] = json();
    }
    json t = json::object();
    if (c.raw.size() >= 2) t["raw_truly_unsafe"] = executive::trulyUnsafe(truth.oracle(), robot, band, c.raw);
    if (w["safe"].is_object() || w.contains("run_verdict")) {  // the label check's rejects: judged as run passed them
      const bool unsafe = executive::trulyUnsafe(truth.oracle(), robot, band, c.path);
      t["safe_truly_unsafe"] = unsafe;
      t["safe_failure_in_unobserved_space"] =
          unsafe && executive::failureLiesInUnobservedSpace(truth.oracle(), robot, band, judge, c.path);
    }
    w["truth"] = std::move(t);
    waypoints.push_back(std::move(w));
  }
  json answers = json::array();
  llm::CallAccount cost;
  for (const executive::ViewProposal& v : step.views) {
    json a = {{"view", viewName(v.view)}, {"ok", static_cast<bool>(v.low.answer)}, {"raw_text", v.low.raw_text},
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
  for (const Eigen::Vector3d& r : reference) ref.push_back(pointJson(pose, {pose.p_WB, r}));
  return {{"location_id", id}, {"scene", scene}, {"pose", poseJson(pose)}, {"waypoints", waypoints},
          {"raw_answers", answers}, {"cost", accountJson(cost)}, {"reference", ref},
          {"status", step.llm_failed ? "llm_failed" : "ok"}, {"seconds", step.seconds}};
}

std::string locationId(size_t i) {
  std::ostringstream s;
  s << std::setw(6) << std::setfill('0') << i;
  return s.str();
}

// The complete records of a labels file by location id (torn, unreadable and repeated lines are
// named on stderr and left out: their locations are labelled again).
std::map<std::string, json> readRecords(const std::string& file, bool report) {
  std::map<std::string, json> out;
  std::ifstream in(file, std::ios::binary);
  if (!in && fs::exists(file)) throw InvalidArgument(file + ": cannot read the labels");
  std::string line;
  size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    json r = json::parse(line, nullptr, false);
    const bool ok = r.is_object() && r.contains("location_id") && r["location_id"].is_string() &&
                    r.contains("waypoints") && r["waypoints"].is_array() && r.contains("pose");
    if (!ok) {
      if (report) std::cerr << file << ":" << number << ": not a complete label record; its location is labelled again\n";
      continue;
    }
    const std::string id = r["location_id"].get<std::string>();
    if (!out.emplace(id, std::move(r)).second && report) {
      std::cerr << file << ":" << number << ": a second record of location " << shortPrefix(id, 40)
                << "; the first one counts\n";
    }
  }
  return out;
}

// locations.json: the sampled poses and what they were sampled from. A rerun with other parameters
// in the same folder is refused (its records would mix two location sets).
std::vector<AgentPose> locationsFor(const sim::Scene& scene, const std::string& source,
                                    const sim::LabelLocationParams& params, const std::string& out) {
  const std::string file = (fs::path(out) / "locations.json").string();
  const json wanted = {{"scene", source}, {"locations", params.count}, {"seed", params.seed},
                       {"min_spacing", params.min_spacing}, {"headings", params.headings}};
  if (fs::is_regular_file(file)) {
    std::ifstream in(file);
    const json saved = json::parse(in, nullptr, false);
    if (!saved.is_object() || !saved.contains("poses") || !saved["poses"].is_array()) {
      throw InvalidArgument(file + ": not a locations file written by aonav pseudolabels");
    }
    for (const auto& [key, value] : wanted.items()) {
      if (saved.value(key, json()) != value) {
        throw InvalidArgument(file + ": " + key + " = " + saved.value(key, json()).dump() + ", but this run asks " +
                              value.dump() + "; give another --out or the same options");
      }
    }
    std::vector<AgentPose> poses;
    for (const json& p : saved["poses"]) poses.push_back(poseFrom(p, file));
    return poses;
  }
  const std::vector<AgentPose> poses = sim::sampleLabelLocations(scene, params);
  json doc = wanted;
  doc["poses"] = json::array();
  for (const AgentPose& p : poses) doc["poses"].push_back(poseJson(p));
  writeTextFileAtomic(file, doc.dump() + "\n");
  return poses;
}

// The estimate printed before a run starts (and by --dry-run): 4 low-level calls per location whose
// provider calls a model, tokens as estimateCost counts them (prompt bytes / 4, images by tiles),
// output tokens at llm.low.max_tokens, priced from llm.prices. The PathAgent is never asked.
json costEstimate(const executive::AonavConfig& c, size_t locations, size_t instruction_bytes) {
  json out = {{"locations", locations}, {"low_provider", c.low.provider}};
  long calls = 0, input = 0, output = 0;
  if (callsAModel(c.low.provider)) {
    calls = static_cast<long>(locations) * kLowLevelViews;
    const size_t text = c.prompts.low_system.size() + c.prompts.low_user.size() + instruction_bytes +
                        static_cast<size_t>(c.markers.max_markers) * 4;
    input = calls * (approximateTextTokens(text) + approximateImageTokens(c.sim.view_size));
    output = calls * c.low.http.max_tokens;
  }
  out["calls_max"] = calls;
  out["calls_max_with_retries"] = 2 * calls;
  out["input_tokens"] = input;
  out["output_tokens_max"] = output;
  const auto price = c.low.http.prices.find(c.low.http.model);
  if (calls == 0) {
    out["cost_usd_max"] = 0.0;
  } else if (price == c.low.http.prices.end()) {
    out["cost_usd_max"] = json();
    out["note"] = "no price for model " + c.low.http.model + " in llm.prices";
  } else {
    out["cost_usd_max"] = (static_cast<double>(input) * price->second.input_per_mtok +
                           static_cast<double>(output) * price->second.output_per_mtok) / 1e6;
  }
  out["rule"] = "4 low-level calls per location to label (its front, left, back and right views); the PathAgent is "
                "not asked; tokens as aonav run --dry-run counts them; cassette replays cost nothing";
  return out;
}

void progress(size_t k, size_t total, const std::string& id, size_t usable, size_t candidates, double elapsed,
              bool tty) {
  const double eta = elapsed / static_cast<double>(k + 1) * static_cast<double>(total - k - 1);
  std::ostringstream line;
  line << "[" << k + 1 << "/" << total << "] location " << id << ": " << usable << "/" << candidates
       << " waypoints pass the safety layer, ETA " << std::fixed << std::setprecision(0) << eta << " s";
  if (tty) {
    const int width = 30;
    const int filled = static_cast<int>(width * (k + 1) / total);
    std::cerr << "\r[" << std::string(static_cast<size_t>(filled), '#')
              << std::string(static_cast<size_t>(width - filled), ' ') << "] " << line.str() << std::flush;
  } else {
    std::cerr << line.str() << "\n";
  }
}

std::vector<sim::PolarPoint> polarOf(const json& record, const char* which) {
  std::vector<sim::PolarPoint> out;
  for (const json& w : record["waypoints"]) {
    const json& p = w.value(which, json());
    if (p.is_object()) out.push_back({p["angle"].get<double>(), p["distance"].get<double>()});
  }
  return out;
}

// The 12 RGB-D views at 30 degree steps clockwise from the agent's heading (ETPNav's image k looks
// along heading bin 10 k): three renders of the four views, turned by 0, -30 and -60 degrees.
void writeViews(const sim::Scene& scene, const sim::SimParams& params, const AgentPose& pose, const std::string& stem) {
  const int side = params.view_size;
  const size_t pixels = static_cast<size_t>(side) * static_cast<size_t>(side);
  std::vector<std::uint8_t> rgb(12 * pixels * 3);
  std::vector<float> depth(12 * pixels);
  for (int turn = 0; turn < 3; ++turn) {
    AgentPose turned = pose;
    turned.yaw = pose.yaw - turn * kPi / 6;
    const Observation obs = sim::renderObservation(scene, turned, params);
    for (const ObservationView& v : obs.views) {
      // front 0, right 90, back 180, left 270 degrees clockwise, plus the turn.
      const int clockwise = v.direction == ViewDirection::kFront ? 0
                            : v.direction == ViewDirection::kRight ? 3
                            : v.direction == ViewDirection::kBack  ? 6
                                                                   : 9;
      const size_t k = static_cast<size_t>(clockwise + turn);
      std::copy(v.rgb.data.begin(), v.rgb.data.end(), rgb.begin() + static_cast<std::ptrdiff_t>(k * pixels * 3));
      for (size_t i = 0; i < pixels; ++i) {
        const float d = v.depth.data[i];
        depth[k * pixels + i] = std::isfinite(d) ? d : 0.0F;  // 0 = no surface, as in the PNG depth
      }
    }
  }
  const size_t s = static_cast<size_t>(side);
  sim::writeNpy(stem + ".rgb.npy", rgb, {12, s, s, 3});
  sim::writeNpy(stem + ".depth.npy", depth, {12, s, s, 1});
}

// out/export: heatmaps_safe.npy and heatmaps_raw.npy (N x 120 x 12 float32), obstacle.npy (N x 120 x
// 12 uint8), index.json, reference.jsonl and, with `views`, views/<id>.{rgb,depth}.npy.
json exportLabels(const std::map<std::string, json>& records, const sim::Scene& scene,
                  const executive::AonavConfig& config, int views, const std::string& out) {
  const fs::path dir = fs::path(out) / "export";
  createFolders(dir.string());
  if (views > 0) createFolders((dir / "views").string());
  std::vector<float> safe, raw;
  std::vector<std::uint8_t> obstacle;
  json index = json::array();
  std::string reference;
  size_t kept = 0;
  const auto t0 = std::chrono::steady_clock::now();
  size_t done = 0;
  for (const auto& [id, r] : records) {
    const AgentPose pose = poseFrom(r["pose"], "location " + id);
    const auto probe = sim::forwardProbe(scene.navmesh(), pose);
    const sim::WaypointHeatmap s = sim::buildHeatmap(polarOf(r, "safe"), probe);
    const sim::WaypointHeatmap w = sim::buildHeatmap(polarOf(r, "raw"), probe);
    safe.insert(safe.end(), s.target.begin(), s.target.end());
    raw.insert(raw.end(), w.target.begin(), w.target.end());
    obstacle.insert(obstacle.end(), s.obstacle.begin(), s.obstacle.end());
    json entry = {{"row", index.size()}, {"location_id", id}, {"pose", r["pose"]},
                  {"safe_waypoints", s.used.size()}, {"raw_waypoints", w.used.size()},
                  {"keep", s.dropped.empty()}, {"dropped", s.dropped}, {"raw_dropped", w.dropped}};
    kept += s.dropped.empty();
    if (views > 0) {
      writeViews(scene, config.sim, pose, (dir / "views" / id).string());
      entry["rgb"] = "views/" + id + ".rgb.npy";
      entry["depth"] = "views/" + id + ".depth.npy";
    }
    index.push_back(std::move(entry));
    reference += json{{"location_id", id}, {"scene", r["scene"]}, {"pose", r["pose"]}, {"waypoints", r["reference"]}}
                     .dump() +
                 "\n";
    if (++done % 100 == 0) {
      std::cerr << "aonav pseudolabels: exported " << done << "/" << records.size() << " locations\n";
    }
  }
  const size_t n = records.size();
  const std::vector<size_t> shape = {n, static_cast<size_t>(sim::kLabelAngles), static_cast<size_t>(sim::kLabelDistances)};
  sim::writeNpy((dir / "heatmaps_safe.npy").string(), safe, shape);
  sim::writeNpy((dir / "heatmaps_raw.npy").string(), raw, shape);
  sim::writeNpy((dir / "obstacle.npy").string(), obstacle, shape);
  writeTextFileAtomic((dir / "reference.jsonl").string(), reference);
  const json doc = {{"angles", sim::kLabelAngles}, {"distances", sim::kLabelDistances}, {"distance_bin_m", sim::kLabelBin},
                    {"first_bin_starts_m", sim::kLabelBin}, {"peak", sim::kLabelPeak},
                    {"angle", "clockwise from the agent's heading; bin k = 3k degrees (nearest)"},
                    {"targets", "heatmaps_safe.npy"}, {"raw_targets", "heatmaps_raw.npy"}, {"obstacle", "obstacle.npy"},
                    {"views", views}, {"view_order", "image k looks 30 k degrees clockwise from the heading"},
                    {"locations", index}};
  writeTextFileAtomic((dir / "index.json").string(), doc.dump(1) + "\n");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {{"folder", dir.string()}, {"locations", n}, {"kept", kept}, {"views", views}, {"seconds", seconds}};
}

std::string labelsFileOf(const std::string& path) {
  return fs::is_directory(path) ? (fs::path(path) / "labels.jsonl").string() : path;
}

// One label set's side of the evaluation.
struct SetEval {
  size_t waypoints = 0, reachable_free = 0, truly_colliding = 0, unreachable = 0, compared = 0;
  size_t colliding_unobserved = 0;  ///< of truly_colliding: failing in space the policy lets through unobserved
  double chamfer = 0.0, hausdorff = 0.0;
  json colliding = json::array();  ///< the first 20 truly colliding labels (location, candidate)
  json toJson() const {
    const double n = static_cast<double>(std::max<size_t>(1, compared));
    return {{"waypoints", waypoints},
            {"locations_compared", compared},
            {"chamfer_m", compared ? json(chamfer / n) : json()},
            {"hausdorff_m", compared ? json(hausdorff / n) : json()},
            {"reachable_collision_free", waypoints ? json(static_cast<double>(reachable_free) / waypoints) : json()},
            {"truly_colliding", truly_colliding},
            {"truly_colliding_in_unobserved_space", colliding_unobserved},
            {"unreachable", unreachable},
            {"truly_colliding_labels", colliding}};
  }
};

// Reachable: on the navmesh and connected to the agent; collision-free: the path it was checked along
// (the straight move when it has none) touches no triangle of the mesh and never leaves the floor
// (executive::trulyUnsafe, the run's ground truth).
void judge(const sim::Scene& scene, const sim::OracleRobot& robot, double floor_band, const AgentPose& agent,
           const json& point, SetEval& e, std::vector<Eigen::Vector3d>& points, const json& label) {
  const Eigen::Vector3d w = vec3(point["world"], "waypoint.world");
  Path3 path;
  if (point.contains("path") && point["path"].is_array()) {
    for (const json& p : point["path"]) path.push_back(vec3(p, "waypoint.path"));
  }
  if (path.size() < 2) path = {agent.p_WB, w};
  points.push_back(w);
  ++e.waypoints;
  const bool reachable = scene.navmesh().isNavigable(w, 0.2) &&
                         std::isfinite(scene.navmesh().geodesicDistance(agent.p_WB, w));
  bool collides = true;  // fail closed: an exception is a collision
  try {
    collides = executive::trulyUnsafe(scene.oracle(), robot, floor_band, path);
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

int runEvaluate(const PseudolabelsOptions& o, const executive::AonavConfig& config) {
  if (o.reference.empty()) throw InvalidArgument("--evaluate: give the reference labels with --reference REF");
  const std::string labels_file = labelsFileOf(o.evaluate);
  const std::string reference_file = o.reference;
  if (!fs::is_regular_file(labels_file)) throw InvalidArgument("--evaluate " + labels_file + ": no such labels file");
  if (!fs::is_regular_file(reference_file)) throw InvalidArgument("--reference " + reference_file + ": no such file");
  const auto labels = readRecords(labels_file, true);
  const auto reference = readRecords(reference_file, true);
  if (labels.empty()) throw InvalidArgument("--evaluate " + labels_file + ": no label records");
  const std::string source = labels.begin()->second.value("scene", std::string());
  const auto scene = sim::Scene::load(source, executive::sceneLoadFor(config, source));
  const sim::OracleRobot robot = executive::groundTruthRobot(config.validator.robot);
  SetEval raw, safe, ref;
  size_t joined = 0, missing = 0;
  for (const auto& [id, r] : labels) {
    const auto it = reference.find(id);
    if (it == reference.end()) {
      ++missing;
      continue;
    }
    ++joined;
    const AgentPose agent = poseFrom(r["pose"], labels_file + ": location " + id);
    std::vector<Eigen::Vector3d> raw_points, safe_points, ref_points;
    for (const json& w : r["waypoints"]) {
      // A label set without raw/safe (a reference file) counts each waypoint as both.
      const json& rp = w.contains("raw") ? w["raw"] : w;
      const json& sp = w.contains("raw") ? w.value("safe", json()) : w;
      const json label = {{"location_id", id}, {"candidate", w.value("candidate", json())},
                          {"verdict", w.value("verdict", json())}};
      json safe_label = label;
      const json truth = w.value("truth", json::object());
      safe_label["unobserved"] = truth.is_object() && truth.value("safe_failure_in_unobserved_space", false);
      if (rp.is_object()) judge(*scene, robot, config.validator.floor_band, agent, rp, raw, raw_points, label);
      if (sp.is_object()) judge(*scene, robot, config.validator.floor_band, agent, sp, safe, safe_points, safe_label);
    }
    for (const json& w : it->second["waypoints"]) {
      judge(*scene, robot, config.validator.floor_band, agent, w, ref, ref_points, {{"location_id", id}});
    }
    for (auto [set, points] : {std::pair<SetEval*, std::vector<Eigen::Vector3d>*>{&raw, &raw_points}, {&safe, &safe_points}}) {
      if (const auto d = sim::setDistance(*points, ref_points)) {
        ++set->compared;
        set->chamfer += d->chamfer;
        set->hausdorff += d->hausdorff;
      }
    }
  }
  std::cout << dumpAnswer(json{{"labels", labels_file},
                               {"reference", reference_file},
                               {"scene", source},
                               {"locations", joined},
                               {"locations_without_reference", missing},
                               {"raw", raw.toJson()},
                               {"safety_checked", safe.toJson()},
                               {"reference_set", ref.toJson()},
                               {"rule",
                                "per location, Chamfer = 1/2 mean over labels of the nearest reference waypoint + 1/2 "
                                "mean over reference waypoints of the nearest label, Hausdorff = the larger largest "
                                "nearest distance (horizontal, m), averaged over locations where both sets have "
                                "waypoints; reachable = on the navmesh and connected to the agent; collision-free = "
                                "the label's path touches no mesh triangle and keeps floor under the robot (the mesh "
                                "oracle, as aonav run judges proposals)"}})
            << "\n";
  return 0;
}

}  // namespace

int runPseudolabels(const PseudolabelsOptions& o) {
  std::vector<std::string> sets = o.config.sets;
  if (!o.scene.empty()) sets.push_back("sim.scene=" + o.scene);
  if (!o.evaluate.empty()) return runEvaluate(o, executive::loadConfig(o.config.file, sets));
  if (o.views != 0 && o.views != 12) throwInvalid("--views", o.views, "must be 0 (no images) or 12 (ETPNav's input)");
  // Labels are the safety layer's: every candidate is validated and repaired (safety.mode repair);
  // the PathAgent is not part of labelling, so it never costs anything (heuristic).
  sets.push_back("safety.mode=repair");
  sets.push_back("llm.high.provider=heuristic");
  executive::AonavConfig config = executive::loadConfig(o.config.file, sets);
  if (callsAModel(config.low.provider) && config.cassette_mode == "off") {
    sets.push_back("llm.cassette.mode=replay_or_record");  // as aonav run: a resumed run asks nothing twice
    config = executive::loadConfig(o.config.file, sets);
  }
  size_t shard = 0, shards = 1;
  if (!o.shard.empty()) std::tie(shard, shards) = parseShard(o.shard);
  sim::LabelLocationParams params;
  params.count = o.locations;
  params.seed = o.seed;
  params.min_spacing = o.min_spacing;
  params.headings = o.headings;
  params.validate();
  const std::string records_file = (fs::path(o.out) / "labels.jsonl").string();
  // The scene first: a bad --scene is refused by the dry run too, and before anything is written.
  const std::string source = config.scene;
  const auto scene = sim::Scene::load(source, executive::sceneLoadFor(config, source));
  if (o.dry_run) {
    const auto done = readRecords(records_file, false);
    size_t todo = 0;
    for (size_t i = shard; i < static_cast<size_t>(params.count); i += shards) todo += !done.count(locationId(i));
    json estimate = costEstimate(config, todo, o.instruction.size());
    estimate["dry_run"] = true;
    std::cout << dumpAnswer(estimate) << "\n";
    return 0;
  }
  const FolderLock lock(o.out);
  if (config.cassette_mode != "off" && fs::path(config.cassette_path).is_relative()) {
    config.cassette_path = (fs::path(o.out) / config.cassette_path).string();
  }
  // The folder's records were made with its config.yaml: a rerun with another configuration (a
  // --set, --config or --scene that differs) would mix labels of two setups and overwrite the record
  // of the first, so it is refused.
  const std::string config_file = (fs::path(o.out) / "config.yaml").string();
  const std::string config_text = config.effective_yaml + "\n";
  std::error_code ec;
  if (fs::is_regular_file(config_file, ec) && fs::is_regular_file(records_file, ec) && fs::file_size(records_file, ec) > 0 &&
      readTextFile(config_file) != config_text) {
    throw InvalidArgument(config_file + ": the labels in " + o.out +
                          " were made with another configuration (a --set, --config or --scene differs); "
                          "repeat the first run's options or label into a new --out");
  }
  writeTextFileAtomic(config_file, config_text);
  if (o.export_only) {
    const auto records = readRecords(records_file, true);
    const json exported = exportLabels(records, *scene, config, o.views, o.out);
    std::cout << dumpAnswer(json{{"out", o.out}, {"records", records.size()}, {"export", exported}}) << "\n";
    return 0;
  }
  const std::vector<AgentPose> poses = locationsFor(*scene, source, params, o.out);
  if (const std::uint64_t cut = truncateTornLastLine(records_file); cut > 0) {
    std::cerr << records_file << ": cut away a torn last line (" << cut
              << " bytes without a newline, left by an interrupted run); its location is labelled again\n";
  }
  const auto done = readRecords(records_file, true);
  std::vector<size_t> todo;
  for (size_t i = shard; i < poses.size(); i += shards) {
    if (!done.count(locationId(i))) todo.push_back(i);
  }
  const json estimate = costEstimate(config, todo.size(), o.instruction.size());
  std::cerr << "aonav pseudolabels: " << todo.size() << " location(s) to label in " << source << ", " << done.size()
            << " already in " << records_file << "; estimate: " << estimate["calls_max"] << " model call(s), at most "
            << estimate["cost_usd_max"].dump() << " USD (" << config.low.provider << " low level)\n";
  executive::Components parts = executive::makeComponents(config, environmentVariable, scene.get(), std::nullopt);
  // The offline proposer draws from a generator advanced by every call; it is seeded per location
  // (proposer seed + location index, a fresh proposer each time) so that a location's labels do not
  // depend on which run, resume or shard labels it. Model answers are kept by the cassette.
  const bool offline = config.low.provider == "heuristic";
  const json one = costEstimate(config, 1, o.instruction.size())["cost_usd_max"];
  CostBudget budget(config.budget_usd, one.is_number() ? one.get<double>() : 0.0);
  // Reference waypoints are pulled back until the robot's straight move to them is collision-free.
  sim::ReferenceWaypointParams reference;
  reference.robot = executive::groundTruthRobot(config.validator.robot);
  const bool tty = ::isatty(::fileno(stderr)) != 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::map<std::string, size_t> verdicts = {{"free", 0}, {"repaired", 0}, {"rejected", 0}};
  double spent = 0.0;
  size_t labelled = 0;
  for (size_t k = 0; k < todo.size(); ++k) {
    if (!budget.admit()) break;  // llm.budget_usd: the finished records stay
    const size_t i = todo[k];
    const std::string id = locationId(i);
    const Observation obs = sim::renderObservation(*scene, poses[i], config.sim);
    perception::OccupancyMapBuilder builder(config.map);
    builder.insertViews(perception::depthViewsOf(obs));
    std::unique_ptr<llm::HeuristicLowLevelProposer> seeded;
    if (offline) {
      llm::HeuristicProposerParams p = config.proposer;
      p.seed = config.proposer.seed + static_cast<unsigned>(i);
      seeded = std::make_unique<llm::HeuristicLowLevelProposer>(p);
    }
    executive::ProposalStep step(*parts.segmenter, config.markers, seeded ? *seeded : *parts.low, *parts.high,
                                 config.validator, config.repair, config.safety, config.low.http.retry.step_deadline_s);
    const executive::StepProposal result = step.run(obs, builder.shared(), o.instruction, {}, static_cast<int>(i));
    const json record = locationRecord(id, source, poses[i], result, sim::referenceWaypoints(*scene, poses[i], reference),
                                       *scene, config, builder.shared(),
                                       observedPathCheck(*scene, config, obs, poses[i], poses, result));
    (void)dumpAnswer(record);  // throws naming the field of a non-finite number (it would be written as null)
    appendFileDurably(records_file, record.dump() + "\n");  // the commit: one fsynced line per location
    size_t usable = 0;
    for (const json& w : record["waypoints"]) {
      ++verdicts[w["verdict"].get<std::string>()];
      usable += w["verdict"] != "rejected";
    }
    budget.charge(record["cost"]["cost"].get<double>());
    spent += record["cost"]["cost"].get<double>();
    ++labelled;
    progress(k, todo.size(), id, usable, record["waypoints"].size(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), tty);
  }
  if (tty && !todo.empty()) std::cerr << "\n";
  const auto records = readRecords(records_file, false);
  const json exported = exportLabels(records, *scene, config, o.views, o.out);
  size_t missing = 0;
  for (size_t i = shard; i < poses.size(); i += shards) missing += !records.count(locationId(i));
  std::cout << dumpAnswer(json{{"out", o.out}, {"labels", records_file}, {"scene", source},
                               {"labelled_now", labelled}, {"records", records.size()},
                               {"locations_not_labelled", missing}, {"verdicts_now", verdicts},
                               {"spent_usd", spent}, {"budget", budget.toJson()}, {"estimate", estimate},
                               {"export", exported}})
            << "\n";
  return 0;
}

}  // namespace aonav::apps
