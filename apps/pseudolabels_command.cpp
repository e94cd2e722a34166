// SPDX-License-Identifier: Apache-2.0
#include "pseudolabels_command.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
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
#include "aonav/common/output_paths.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/reference_waypoints.hpp"
#include "aonav/sim/scene_catalog.hpp"
#include "aonav/sim/waypoint_labels.hpp"
#include "cost_control.hpp"
#include "json_output.hpp"
#include "propose_command.hpp"
#include "run_command.hpp"
#include "run_setup.hpp"

namespace aonav::apps {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// A scene that cannot hold the asked locations (its navmesh island is too small): a dataset run
// names it and goes on with the other scenes.
class SceneCannotHoldLocations : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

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
constexpr double kAuditRange = 7.0;     // m
constexpr double kAuditSpacing = 0.25;  // m

// What a `safe` label (a training target in heatmaps_safe.npy) has passed, for the answers.
std::string labelGuarantee() {
  return "a safe label is a candidate the run's validator proved free (or that was repaired and re-validated) under "
         "\"policy\", whose path then also passed the label check: the validator again on a map from the location's "
         "views, views along the path and up to 6 neighbours' views (rays to 7 m), with unknown space an obstacle except "
         "the cone from the camera to the robot's footprint at the agent; everything else is rejected with why. "
         "--evaluate measures the labels against the scene mesh";
}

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
    // Rays are traced to kAuditRange at most: the farthest point of a label within 3.25 m of the
    // agent, from a camera 3 m from the agent on the other side (robot radius, floor band and camera
    // height included), is 6.5 m away with the shipped robot. Views from within kAuditSpacing of a
    // place already looked from are skipped (they would see almost the same). Both only leave out
    // rays: they never add free space, but with OctoMap's log-odds a left-out hit can no longer
    // outvote another view's miss in the same voxel, so they are not proven to reject only more;
    // the mesh oracle measures what passes (README, "Waypoint distillation").
    perception::OccupancyMapParams audit_params = config.map;
    if (audit_params.min_range < kAuditRange) audit_params.max_range = std::min(audit_params.max_range, kAuditRange);
    perception::OccupancyMapBuilder audit(audit_params);
    audit.insertViews(perception::depthViewsOf(start));
    std::vector<Eigen::Vector3d> looked = {pose.p_WB};
    auto look = [&](const Eigen::Vector3d& p) {
      for (const Eigen::Vector3d& q : looked) {
        if ((q - p).norm() < kAuditSpacing) return;
      }
      looked.push_back(p);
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
    // validator's blind region with the field of view widened until the region is that cone; with
    // floor cameras the step's camera_steepest_deg narrows it below the cameras further still.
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

// A JSON file aonav pseudolabels writes (locations.json, scenes.json): a regular file of at most
// readTextFile's 1 GiB, nesting bounded; anything else is discarded (the callers name the file).
json readSmallJson(const std::string& file) {
  const std::string text = readTextFile(file);
  requireJsonNesting(text, file);
  return json::parse(text, nullptr, false);
}

// The complete records of a labels file by location id (torn, unreadable and repeated lines are
// named on stderr and left out: their locations are labelled again).
// With `by_scene` the key is the record's scene file (links and ".." resolved, so "ds/a.ply" and
// "/abs/ds/a.ply" are one scene), a newline and its location id (location ids repeat across scenes).
std::map<std::string, json> readRecords(const std::string& file, bool report, bool by_scene = false) {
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
      if (report) std::cerr << file << ":" << number << ": not a complete label record; its location is labelled again\n";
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
      std::cerr << file << ":" << number << ": a second record of location " << shortPrefix(id, 40)
                << "; the first one counts\n";
    }
  }
  return out;
}

// locations.json: the sampled poses and what they were sampled from. A rerun with other parameters
// in the same folder is refused (its records would mix two location sets).
// `scene_setup` ({scene_sha256, scale, up}: the scene's bytes and how it is loaded) is compared with
// a saved file's only where it has them (files written before it was recorded have not).
std::vector<AgentPose> locationsFor(const sim::Scene& scene, const std::string& source,
                                    const sim::LabelLocationParams& params, const std::string& out,
                                    const json& scene_setup) {
  const std::string file = (fs::path(out) / "locations.json").string();
  json wanted = {{"scene", source}, {"locations", params.count}, {"seed", params.seed},
                 {"min_spacing", params.min_spacing}, {"headings", params.headings}};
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
        throw InvalidArgument(file + ": " + key + " = " + saved.value(key, json()).dump() + ", but this run asks " +
                              value.dump() + "; give another --out or the same options");
      }
    }
    if (saved["poses"].size() != static_cast<size_t>(params.count)) {
      throw InvalidArgument(file + ": " + std::to_string(saved["poses"].size()) + " poses for locations = " +
                            std::to_string(params.count) + " (the file was changed); give another --out");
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

// The export's rows, gathered scene by scene (each scene is loaded once, for the forward probes and
// the views) and written once: heatmaps_safe.npy and heatmaps_raw.npy (N x 120 x 12 float32),
// obstacle.npy (N x 120 x 12 uint8), index.json, reference.jsonl and, with views, views/[SCENE/]ID.
struct ExportRows {
  std::vector<float> safe, raw;
  std::vector<std::uint8_t> obstacle;
  json index = json::array();
  std::string reference;
  size_t kept = 0;
};

// Adds the records of one scene. `scene_rel` is its path under --scenes-dir ("" for --scene): its
// views go to views/SCENE_REL/ so that location ids of two scenes never share a file.
void exportScene(const std::map<std::string, json>& records, const sim::Scene& scene, const std::string& scene_rel,
                 const executive::AonavConfig& config, int views, const fs::path& dir, ExportRows& rows) {
  const fs::path view_dir = scene_rel.empty() ? dir / "views" : dir / "views" / scene_rel;
  if (views > 0) createFolders(view_dir.string());
  size_t done = 0;
  for (const auto& [id, r] : records) {
    const AgentPose pose = poseFrom(r["pose"], "location " + id);
    const auto probe = sim::forwardProbe(scene.navmesh(), pose);
    const sim::WaypointHeatmap s = sim::buildHeatmap(polarOf(r, "safe"), probe);
    const sim::WaypointHeatmap w = sim::buildHeatmap(polarOf(r, "raw"), probe);
    rows.safe.insert(rows.safe.end(), s.target.begin(), s.target.end());
    rows.raw.insert(rows.raw.end(), w.target.begin(), w.target.end());
    rows.obstacle.insert(rows.obstacle.end(), s.obstacle.begin(), s.obstacle.end());
    json entry = {{"row", rows.index.size()}, {"location_id", id}, {"scene", r["scene"]}, {"pose", r["pose"]},
                  {"safe_waypoints", s.used.size()}, {"raw_waypoints", w.used.size()},
                  {"keep", s.dropped.empty()}, {"dropped", s.dropped}, {"raw_dropped", w.dropped}};
    rows.kept += s.dropped.empty();
    if (views > 0) {
      const std::string stem = (fs::path("views") / scene_rel / id).lexically_normal().generic_string();
      writeViews(scene, config.sim, pose, pathUnder(dir.string(), stem));
      entry["rgb"] = stem + ".rgb.npy";
      entry["depth"] = stem + ".depth.npy";
    }
    rows.index.push_back(std::move(entry));
    rows.reference += json{{"location_id", id}, {"scene", r["scene"]}, {"pose", r["pose"]}, {"waypoints", r["reference"]}}
                          .dump() +
                      "\n";
    if (++done % 100 == 0) {
      std::cerr << "aonav pseudolabels: exported " << done << "/" << records.size() << " locations"
                << (scene_rel.empty() ? std::string() : " of " + scene_rel) << "\n";
    }
  }
}

json writeExport(const ExportRows& rows, const fs::path& dir, int views, double seconds) {
  createFolders(dir.string());
  const size_t n = rows.index.size();
  const std::vector<size_t> shape = {n, static_cast<size_t>(sim::kLabelAngles), static_cast<size_t>(sim::kLabelDistances)};
  sim::writeNpy((dir / "heatmaps_safe.npy").string(), rows.safe, shape);
  sim::writeNpy((dir / "heatmaps_raw.npy").string(), rows.raw, shape);
  sim::writeNpy((dir / "obstacle.npy").string(), rows.obstacle, shape);
  writeTextFileAtomic((dir / "reference.jsonl").string(), rows.reference);
  const json doc = {{"angles", sim::kLabelAngles}, {"distances", sim::kLabelDistances}, {"distance_bin_m", sim::kLabelBin},
                    {"first_bin_starts_m", sim::kLabelBin}, {"peak", sim::kLabelPeak},
                    {"angle", "clockwise from the agent's heading; bin k = 3k degrees (nearest)"},
                    {"targets", "heatmaps_safe.npy"}, {"raw_targets", "heatmaps_raw.npy"}, {"obstacle", "obstacle.npy"},
                    {"safe_labels", labelGuarantee()},
                    {"views", views}, {"view_order", "image k looks 30 k degrees clockwise from the heading"},
                    {"locations", rows.index}};
  writeTextFileAtomic((dir / "index.json").string(), doc.dump(1) + "\n");
  return {{"folder", dir.string()}, {"locations", n}, {"kept", rows.kept}, {"views", views}, {"seconds", seconds}};
}

// One scene of a labelling run: --scene (its folder is --out itself) or a mesh under --scenes-dir
// (its folder is OUT/scenes/REL, REL its path under the dataset folder).
struct LabelScene {
  std::string rel;       ///< path under --scenes-dir; "" for --scene
  std::string source;    ///< what sim::Scene::load opens (records' "scene")
  std::string scene_id;  ///< for the up axis: a Habitat dataset id ("mp3d/X/X.glb") loads y up under sim.up auto
  std::string folder;    ///< its labels.jsonl and locations.json
  std::string real;      ///< the file, links resolved (two paths to one mesh are one scene)
};

constexpr const char* kScenesFile = "scenes.json";

bool isSceneMesh(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  static const std::set<std::string> kMeshes = {".glb", ".gltf", ".ply", ".obj", ".dae", ".off"};
  // Habitat's semantic meshes (MP3D's X_semantic.ply, HM3D's X.semantic.glb) are not scenes to walk in.
  return kMeshes.count(ext) && file.filename().string().find("semantic") == std::string::npos;
}

// The dataset folder as one spelling: absolute, normalised, without a trailing separator (so that
// "ds", "./ds/" and "/abs/ds" are the same folder, and ".../mp3d/" still names the dataset mp3d).
std::string datasetFolder(const std::string& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  return p.string();
}

// The entries of `folder` sorted by name (so the walk does not depend on the order the file system
// lists them in); a folder that cannot be listed has none, unless it is DIR itself.
std::vector<fs::path> sortedEntries(const fs::path& folder, const std::string& dir, bool is_dir) {
  std::vector<fs::path> entries;
  std::error_code ec;
  for (auto it = fs::directory_iterator(folder, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    entries.push_back(it->path());
  }
  if (ec && is_dir) throwInvalid("--scenes-dir", dir, "cannot be listed: " + ec.message());
  std::sort(entries.begin(), entries.end());
  return entries;
}

// The scenes under `dir` (datasetFolder's spelling), every mesh file at any depth, sorted by
// relative path. Folder symlinks are followed (Habitat's data/scene_datasets/mp3d is often one), and
// each real folder (device and inode) is walked once, under its first path in sorted order: a link
// loop ends, and a folder reached by many paths (links fanning out and joining again, 2^18 paths
// through 18 folders) costs one listing.
std::vector<LabelScene> scenesUnder(const std::string& dir, const std::string& out) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throwInvalid("--scenes-dir", dir, "no such folder");
  if (!fs::is_directory(dir, ec)) throwInvalid("--scenes-dir", dir, "is a file, not a folder (give --scene FILE for one mesh)");
  struct stat root {};
  if (::stat(dir.c_str(), &root) != 0) throwInvalid("--scenes-dir", dir, std::string("cannot be read: ") + std::strerror(errno));
  std::set<std::pair<dev_t, ino_t>> visited = {{root.st_dev, root.st_ino}};
  // A depth-first walk in sorted order, with an explicit stack (a deep tree cannot overflow it).
  struct Folder {
    std::vector<fs::path> entries;
    size_t next = 0;
  };
  std::vector<Folder> stack;
  stack.push_back({sortedEntries(dir, dir, true)});
  std::vector<LabelScene> scenes;
  while (!stack.empty()) {
    if (stack.back().next == stack.back().entries.size()) {
      stack.pop_back();
      continue;
    }
    const fs::path path = stack.back().entries[stack.back().next++];
    struct stat entry {};
    if (::stat(path.c_str(), &entry) != 0) continue;  // a broken link
    if (S_ISDIR(entry.st_mode)) {
      if (visited.insert({entry.st_dev, entry.st_ino}).second) stack.push_back({sortedEntries(path, dir, false)});
      continue;
    }
    if (!S_ISREG(entry.st_mode) || !isSceneMesh(path)) continue;
    std::error_code entry_ec;
    const fs::path real = fs::canonical(path, entry_ec);
    if (entry_ec) continue;
    LabelScene scene;
    scene.real = real.string();
    // The path as walked (through links, never resolving them): always inside DIR and OUT/scenes.
    scene.rel = path.lexically_relative(dir).generic_string();
    if (scene.rel.empty() || *fs::path(scene.rel).begin() == "..") continue;
    scene.source = path.string();
    // An id as Habitat's episodes name it: the dataset folder itself given (".../mp3d") counts too.
    const std::string under_parent = (fs::path(dir).filename() / scene.rel).generic_string();
    scene.scene_id = !sim::isHabitatDatasetSceneId(scene.rel) && sim::isHabitatDatasetSceneId(under_parent)
                         ? under_parent : scene.rel;
    scene.folder = (fs::path(out) / "scenes" / scene.rel).string();
    scenes.push_back(std::move(scene));
  }
  if (scenes.empty()) {
    throwInvalid("--scenes-dir", dir, "holds no scene mesh (.glb, .gltf, .ply, .obj, .dae or .off, at any depth; names "
                                      "with \"semantic\" are left out)");
  }
  std::sort(scenes.begin(), scenes.end(), [](const LabelScene& a, const LabelScene& b) { return a.rel < b.rel; });
  // The same mesh reached by two paths (a file link, a second folder link) is one scene: the first
  // path in sorted order.
  std::set<std::string> files;
  scenes.erase(std::remove_if(scenes.begin(), scenes.end(), [&](const LabelScene& s) { return !files.insert(s.real).second; }),
               scenes.end());
  return scenes;
}

// OUT/scenes.json: the scene list of a multi-scene folder; a rerun over another list is refused.
void checkSceneList(const std::vector<LabelScene>& scenes, const std::string& dir, const std::string& out) {
  json wanted = {{"scenes_dir", dir}, {"scenes", json::array()}};
  for (const LabelScene& s : scenes) wanted["scenes"].push_back({{"rel", s.rel}, {"scene_id", s.scene_id}});
  const std::string file = (fs::path(out) / kScenesFile).string();
  if (fs::is_regular_file(file)) {
    const json saved = readSmallJson(file);
    if (saved != wanted) {
      throw InvalidArgument(file + ": the labels in " + out + " were made over another scene list (" +
                            shortPrefix(saved.is_object() ? saved.value("scenes_dir", json()).dump() : "?") +
                            ", " + std::to_string(saved.is_object() && saved.contains("scenes") ? saved["scenes"].size() : 0) +
                            " scenes) than --scenes-dir " + dir + " (" + std::to_string(scenes.size()) +
                            " scenes); label into a new --out");
    }
    return;
  }
  writeTextFileAtomic(file, wanted.dump(1) + "\n");
}

// The labels files a LABELS argument names: a labels.jsonl, a --scene folder, or a --scenes-dir
// folder (its scenes.json lists them).
std::vector<std::string> labelsFilesOf(const std::string& path) {
  if (!fs::is_directory(path)) return {path};
  const fs::path list = fs::path(path) / kScenesFile;
  if (!fs::is_regular_file(list)) return {(fs::path(path) / "labels.jsonl").string()};
  const json saved = readSmallJson(list.string());
  if (!saved.is_object() || !saved.contains("scenes") || !saved["scenes"].is_array()) {
    throw InvalidArgument(list.string() + ": not a scene list written by aonav pseudolabels");
  }
  std::vector<std::string> files;
  for (const json& s : saved["scenes"]) {
    if (!s.is_object() || !s.contains("rel") || !s["rel"].is_string()) {
      throw InvalidArgument(list.string() + ": a scene without \"rel\"");
    }
    const std::string file = (fs::path(path) / "scenes" / s["rel"].get<std::string>() / "labels.jsonl").string();
    if (fs::is_regular_file(file)) files.push_back(file);
  }
  return files;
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
  const std::vector<std::string> files = labelsFilesOf(o.evaluate);
  const std::string reference_file = o.reference;
  if (files.empty()) throw InvalidArgument("--evaluate " + o.evaluate + ": no scene of its scenes.json has labels yet");
  for (const std::string& f : files) {
    if (!recordFileExists(f)) throw InvalidArgument("--evaluate " + f + ": no such labels file");
  }
  if (!recordFileExists(reference_file)) throw InvalidArgument("--reference " + reference_file + ": no such file");
  // Keyed by scene and location id: the locations of two scenes share ids.
  std::map<std::string, json> labels;
  for (const std::string& f : files) labels.merge(readRecords(f, true, true));
  auto reference = readRecords(reference_file, true, true);
  if (labels.empty()) throw InvalidArgument("--evaluate " + o.evaluate + ": no label records");
  // One scene on each side under two names (two copies of a scan): joined by location id alone; the
  // poses must then agree (checked below for every joined location).
  auto scenesOf = [](const std::map<std::string, json>& records) {
    std::set<std::string> out;
    for (const auto& [key, r] : records) out.insert(key.substr(0, key.rfind('\n')));
    return out;
  };
  const std::set<std::string> label_scenes = scenesOf(labels), reference_scenes = scenesOf(reference);
  if (label_scenes.size() == 1 && reference_scenes.size() == 1 && label_scenes != reference_scenes) {
    std::cerr << "aonav pseudolabels: the reference's scene " << shortPrefix(*reference_scenes.begin())
              << " is taken as the labels' " << shortPrefix(*label_scenes.begin())
              << " (one scene on each side): joined by location id\n";
    std::map<std::string, json> rekeyed;
    for (auto& [key, r] : reference) {
      rekeyed.emplace(*label_scenes.begin() + "\n" + r["location_id"].get<std::string>(), std::move(r));
    }
    reference = std::move(rekeyed);
  }
  const sim::OracleRobot robot = executive::groundTruthRobot(config.validator.robot);
  SetEval raw, safe, ref;
  size_t joined = 0, missing = 0;
  std::shared_ptr<const sim::Scene> scene;  // one scene at a time: the keys are grouped by scene
  json scenes = json::array();
  for (const auto& [key, r] : labels) {
    const std::string id = r["location_id"].get<std::string>();
    const auto it = reference.find(key);
    if (it == reference.end()) {
      ++missing;
      continue;
    }
    ++joined;
    const std::string source = r.value("scene", std::string());
    const AgentPose here = poseFrom(r["pose"], o.evaluate + ": location " + id);
    const AgentPose there = poseFrom(it->second["pose"], reference_file + ": location " + id);
    if ((here.p_WB - there.p_WB).norm() > 1e-6 || std::fabs(here.yaw - there.yaw) > 1e-9) {
      throw InvalidArgument("--reference " + reference_file + ": location " + id + " of " + shortPrefix(source) +
                            " stands at " + toJson(there.p_WB).dump() + " there but at " + toJson(here.p_WB).dump() +
                            " in the labels: not the same locations (another scene, seed or location options)");
    }
    if (!scene || scenes.back() != source) {
      scene.reset();
      scene = sim::Scene::load(source, executive::sceneLoadFor(config, r.value("scene_id", source)));
      scenes.push_back(source);
    }
    const AgentPose& agent = here;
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
    // A labels.jsonl given as the reference: its navmesh reference waypoints.
    const json& reference_points = it->second.contains("reference") ? it->second["reference"] : it->second["waypoints"];
    if (!reference_points.is_array()) throw InvalidArgument(reference_file + ": location " + id + ": no waypoints");
    for (const json& w : reference_points) {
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
  if (joined == 0) {
    throw InvalidArgument("--reference " + reference_file + ": none of the " + std::to_string(labels.size()) +
                          " labelled locations is in it (joined by scene and location id); give the reference of the "
                          "same scenes");
  }
  std::cout << dumpAnswer(json{{"labels", files.size() == 1 ? json(files.front()) : json(files)},
                               {"reference", reference_file},
                               {"scene", scenes.size() == 1 ? scenes.front() : json()},
                               {"scenes", scenes},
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


// What one invocation labelled, over all its scenes.
// What a scene's labels are made from besides the configuration: the mesh file's bytes (SHA-256;
// the id of a builtin scene) and the scale and up axis it is loaded with. A rerun over a changed
// file is refused as a resumed aonav run is (run_setup.hpp).
json sceneSetup(const LabelScene& s, const executive::AonavConfig& config) {
  const sim::MeshLoadParams load = executive::sceneLoadFor(config, s.scene_id);
  const sim::SceneFrame frame = sim::sceneFrameOf(s.source, load);
  const std::string sha256 =
      sim::parseBuiltinScene(s.source) ? s.source : sha256OfFile(s.source, load.max_file_bytes, "sim.max_mesh_bytes");
  return {{"scene_sha256", sha256}, {"scale", frame.scale}, {"up", frame.up}};
}

struct LabelTally {
  size_t labelled = 0, position = 0, total = 0;
  double spent = 0.0;
  std::map<std::string, size_t> verdicts = {{"free", 0}, {"repaired", 0}, {"rejected", 0}};
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
};

// Labels the locations `todo` of one scene, appending one fsynced record per location to its labels.jsonl.
void labelScene(const std::shared_ptr<const sim::Scene>& scene, const LabelScene& where,
                const std::vector<AgentPose>& poses, const std::vector<size_t>& todo,
                const executive::AonavConfig& config, const PseudolabelsOptions& o, CostBudget& budget,
                LabelTally& tally) {
  const std::string records_file = (fs::path(where.folder) / "labels.jsonl").string();
  executive::Components parts = executive::makeComponents(config, environmentVariable, scene.get(), std::nullopt);
  // The offline proposer draws from a generator advanced by every call; it is seeded per location
  // (proposer seed + location index, a fresh proposer each time) so that a location's labels do not
  // depend on which run, resume or shard labels it. Model answers are kept by the cassette.
  const bool offline = config.low.provider == "heuristic";
  // Reference waypoints are pulled back until the robot's straight move to them is collision-free.
  sim::ReferenceWaypointParams reference;
  reference.robot = executive::groundTruthRobot(config.validator.robot);
  const bool tty = ::isatty(::fileno(stderr)) != 0;
  for (const size_t i : todo) {
    if (i >= poses.size()) {  // never: locationsFor returns --locations poses or throws
      throw InvalidArgument((fs::path(where.folder) / "locations.json").string() + ": no pose for location " +
                            locationId(i));
    }
    if (!budget.admit()) break;  // llm.budget_usd: the finished records stay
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
    json record = locationRecord(id, where.source, poses[i], result, sim::referenceWaypoints(*scene, poses[i], reference),
                                 *scene, config, builder.shared(),
                                 observedPathCheck(*scene, config, obs, poses[i], poses, result));
    record["scene_id"] = where.scene_id;
    // How the scene was loaded: the record's poses and waypoints are metres of W only for a scene
    // loaded at this scale and up axis (--evaluate loads it with its own sim.scale / sim.up).
    const sim::SceneFrame frame = sim::sceneFrameOf(where.source, executive::sceneLoadFor(config, where.scene_id));
    record["scale"] = frame.scale;
    record["up"] = frame.up;
    (void)dumpAnswer(record);  // throws naming the field of a non-finite number (it would be written as null)
    appendFileDurably(records_file, record.dump() + "\n");  // the commit: one fsynced line per location
    size_t usable = 0;
    for (const json& w : record["waypoints"]) {
      ++tally.verdicts[w["verdict"].get<std::string>()];
      usable += w["verdict"] != "rejected";
    }
    budget.charge(record["cost"]["cost"].get<double>());
    tally.spent += record["cost"]["cost"].get<double>();
    ++tally.labelled;
    progress(tally.position++, tally.total, where.rel.empty() ? id : where.rel + " " + id, usable,
             record["waypoints"].size(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - tally.t0).count(), tty);
  }
}

}  // namespace

int runPseudolabels(const PseudolabelsOptions& o) {
  std::vector<std::string> sets = o.config.sets;
  const bool multi = o.scenes_dir_given;
  if (multi && o.scenes_dir.empty()) throw InvalidArgument("--scenes-dir: an empty value; give the dataset folder");
  if (!o.scene.empty() && multi) {
    throw InvalidArgument("give --scene (one scene) or --scenes-dir (every mesh under a folder), not both");
  }
  // Quoted (JSON is YAML): a path is text, whatever characters it holds.
  auto quoted = [](const char* option, const std::string& path) {
    try {
      return json(path).dump();
    } catch (const json::exception&) {
      throw InvalidArgument(std::string(option) + ": the path is not valid UTF-8 text");
    }
  };
  if (!o.scene.empty()) sets.push_back("sim.scene=" + quoted("--scene", o.scene));
  if (!o.evaluate.empty()) return runEvaluate(o, executive::loadConfig(o.config.file, sets));
  if (o.views != 0 && o.views != 12) throwInvalid("--views", o.views, "must be 0 (no images) or 12 (ETPNav's input)");
  const std::string dataset = multi ? datasetFolder(o.scenes_dir) : std::string();
  if (multi) sets.push_back("sim.scenes_dir=" + quoted("--scenes-dir", dataset));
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
  std::vector<LabelScene> scenes;
  if (multi) {
    scenes = scenesUnder(dataset, o.out);
  } else {
    LabelScene one;
    one.source = one.scene_id = one.real = config.scene;
    one.folder = o.out;
    scenes.push_back(std::move(one));
  }
  auto recordsFile = [](const LabelScene& s) { return (fs::path(s.folder) / "labels.jsonl").string(); };
  // The (scene, location) pairs of this shard: whole scenes per shard when there are at least as
  // many scenes as shards (each scene loaded by one shard), else locations dealt round-robin, as
  // aonav run deals episodes (one scene: locations i, i + N, ...).
  // Computed per scene (sim::shardEqualScenes), never listed: 300 meshes x 10^6 locations would be
  // gigabytes as a list (issue 27 item 4).
  const size_t per_scene = static_cast<size_t>(params.count);
  std::vector<std::string> scene_keys;
  for (const LabelScene& s : scenes) scene_keys.push_back(s.rel);
  const std::vector<sim::ShardShare> assigned = sim::shardEqualScenes(scene_keys, per_scene, shard, shards);
  // How many of a scene's share the records already hold (ids are the zero-padded location index).
  auto doneOfShare = [](const sim::ShardShare& share, const auto& done) {
    size_t n = 0;
    for (const auto& entry : done) {
      const std::string& id = entry.first;
      if (id.empty() || id.size() > 18 || id.find_first_not_of("0123456789") != std::string::npos) continue;
      const size_t i = static_cast<size_t>(std::stoull(id));
      n += share.contains(i) && locationId(i) == id;
    }
    return n;
  };
  // One scene: loaded first, so that a bad --scene is refused by the dry run too, before anything is
  // written. A scene dataset's meshes are loaded one at a time, as they are labelled.
  std::shared_ptr<const sim::Scene> single;
  auto load = [&](const LabelScene& s) {
    if (!multi) return single;
    std::cerr << "aonav pseudolabels: loading " << s.source << "\n";
    return sim::Scene::load(s.source, executive::sceneLoadFor(config, s.scene_id));
  };
  if (!multi) single = sim::Scene::load(config.scene, executive::sceneLoadFor(config, config.scene));
  auto countTodo = [&]() {
    size_t todo = 0;
    for (size_t s = 0; s < scenes.size(); ++s) {
      const auto done = readRecords(recordsFile(scenes[s]), false);
      todo += assigned[s].count() - doneOfShare(assigned[s], done);
    }
    return todo;
  };
  if (o.dry_run) {
    json estimate = costEstimate(config, countTodo(), o.instruction.size());
    estimate["dry_run"] = true;
    estimate["scenes"] = scenes.size();
    if (multi) estimate["meshes_loaded"] = false;  // a dry run lists a dataset's meshes, it does not load them
    std::cout << dumpAnswer(estimate) << "\n";
    return 0;
  }
  const FolderLock lock(o.out);
  if (config.cassette_mode != "off" && fs::path(config.cassette_path).is_relative()) {
    config.cassette_path = (fs::path(o.out) / config.cassette_path).string();
  }
  // The folder's records were made with its config.yaml: a rerun with another configuration (a
  // --set, --config, --scene or --scenes-dir that differs) would mix labels of two setups and
  // overwrite the record of the first, so it is refused.
  const std::string config_file = (fs::path(o.out) / "config.yaml").string();
  const std::string config_text = redactedConfigYaml(config) + "\n";  // compared as written
  std::error_code ec;
  bool has_records = false;
  for (const LabelScene& s : scenes) {
    has_records = has_records || (fs::is_regular_file(recordsFile(s), ec) && fs::file_size(recordsFile(s), ec) > 0);
  }
  // The aonav builds that made the folder's records (OUT/builds.json; none before it was kept): another
  // build may label otherwise under the same keys, so its records are resumed only with
  // --resume-other-build, said on stderr. The list only grows, so a later rerun still sees them.
  const std::string builds_file = (fs::path(o.out) / "builds.json").string();
  json builds = json::array();
  if (fs::is_regular_file(builds_file, ec)) {
    const json saved = readSmallJson(builds_file);
    if (!saved.is_object() || !saved.contains("aonav_versions") || !saved["aonav_versions"].is_array()) {
      throw InvalidArgument(builds_file + ": not a builds file written by aonav pseudolabels (aonav_versions)");
    }
    builds = saved["aonav_versions"];
  }
  if (has_records && !o.export_only) {  // an export labels nothing: it neither needs nor adds a build
    std::vector<std::string> others;
    if (builds.empty()) others.push_back("one from before builds were recorded");
    for (const json& b : builds) {
      if (!b.is_string()) throw InvalidArgument(builds_file + ": aonav_versions holds " + b.dump() + ", not a version");
      if (b.get<std::string>() != aonavVersion()) others.push_back(b.get<std::string>());
    }
    if (!others.empty()) {
      std::string named;
      for (const std::string& b : others) named += (named.empty() ? "" : ", ") + b;
      if (!o.resume_other_build) {
        throw InvalidArgument(o.out + ": its labels were made by another aonav build (" + shortPrefix(named, 300) +
                              ") than this one (" + aonavVersion() +
                              "), which may label otherwise under the same keys; give --resume-other-build to add "
                              "this build's labels to them, or label into a new --out");
      }
      std::cerr << "aonav pseudolabels: " << o.out << ": its labels were made by another aonav build ("
                << shortPrefix(named, 300) << ") than this one (" << aonavVersion()
                << "); resumed as --resume-other-build asks: a behaviour change without a configuration key is not "
                   "detected\n";
    }
  }
  const bool config_kept = fs::is_regular_file(config_file, ec) && has_records;
  if (fs::is_regular_file(config_file, ec) && has_records) {
    // Compared key by key, as aonav run compares a resumed folder's setup (run_setup.hpp): the
    // message names every key that differs.
    std::set<std::string> one_sided;  // keys another aonav build added or removed: not compared
    const std::vector<std::string> differences = setupDifferences(
        configSetupOfYaml(readTextFile(config_file, 1 << 20, "the size of a configuration"), config_file),
        configSetupOfYaml(config_text, "this run's configuration"), &one_sided);
    for (const std::string& key : one_sided) {
      std::cerr << "aonav pseudolabels: " << config_file << ": " << key
                << " is in only one of the two configurations (another aonav build's); not compared\n";
    }
    if (!differences.empty()) {
      std::string named;
      for (size_t i = 0; i < differences.size() && i < 12; ++i) named += (i ? "; " : "") + differences[i];
      if (differences.size() > 12) named += "; and " + std::to_string(differences.size() - 12) + " more";
      throw InvalidArgument(config_file + ": the labels in " + o.out +
                            " were made with another configuration (a --set, --config, --scene or --scenes-dir "
                            "differs: " + named + "); repeat the first run's options or label into a new --out");
    }
  }
  if (multi) checkSceneList(scenes, dataset, o.out);
  // Every scene whose locations were sampled here is checked before any is labelled: a mesh whose
  // bytes (or scale, up) changed refuses the run before scenes ahead of it spend model calls.
  std::map<size_t, json> scene_setups;  // by scene index: sceneSetup now
  for (size_t k = 0; k < scenes.size(); ++k) {
    const std::string file = (fs::path(scenes[k].folder) / "locations.json").string();
    if (!fs::is_regular_file(file, ec)) continue;
    json now;
    try {
      now = sceneSetup(scenes[k], config);
    } catch (const InvalidArgument&) {
      continue;  // a mesh that cannot be read fails its scene in the loop, as before
    }
    const json saved = readSmallJson(file);
    if (!saved.is_object()) throw InvalidArgument(file + ": not a locations file written by aonav pseudolabels");
    for (const auto& [key, value] : now.items()) {
      if (saved.contains(key) && saved[key] != value) {
        throw InvalidArgument(file + ": " + key + " = " + saved[key].dump() + ", but this run asks " + value.dump() +
                              "; give another --out or the same options (no scene was labelled)");
      }
    }
    scene_setups.emplace(k, std::move(now));
  }
  // A config.yaml the records were compared with stays the first run's (a key only one side had
  // is then named again by the next rerun, not absorbed).
  if (!config_kept) writeTextFileAtomic(config_file, config_text);
  if (!o.export_only) {
    if (std::find(builds.begin(), builds.end(), json(aonavVersion())) == builds.end()) builds.push_back(aonavVersion());
    writeTextFileAtomic(builds_file, json{{"aonav_versions", builds}}.dump() + "\n");
  }
  const fs::path export_dir = fs::path(o.out) / "export";
  ExportRows rows;
  double export_seconds = 0.0;
  auto exportOf = [&](const sim::Scene& scene, const LabelScene& s, const std::map<std::string, json>& records) {
    const auto t = std::chrono::steady_clock::now();
    exportScene(records, scene, s.rel, config, o.views, export_dir, rows);
    export_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  if (o.export_only) {
    size_t records = 0;
    std::vector<std::string> failed;
    for (const LabelScene& s : scenes) {
      const auto records_of_scene = readRecords(recordsFile(s), true);
      if (records_of_scene.empty()) continue;
      std::shared_ptr<const sim::Scene> scene;
      try {
        scene = load(s);
      } catch (const InvalidArgument& e) {
        if (!multi) throw;
        failed.push_back(s.rel + ": " + e.what());
        std::cerr << "aonav pseudolabels: scene " << s.rel << " failed: " << e.what() << "\n";
        continue;
      }
      exportOf(*scene, s, records_of_scene);
      records += records_of_scene.size();
    }
    if (!failed.empty()) {  // the export would drop that scene's records: the previous one is kept
      throw InvalidArgument(std::to_string(failed.size()) + " scene(s) with records could not be loaded, so the export "
                            "was not written (the previous one is left as it was); the first, " +
                            shortPrefix(failed.front(), 300));
    }
    const json exported = writeExport(rows, export_dir, o.views, export_seconds);
    std::cout << dumpAnswer(json{{"out", o.out}, {"records", records}, {"scenes", scenes.size()}, {"export", exported}})
              << "\n";
    return 0;
  }
  for (const LabelScene& s : scenes) {
    const std::string file = recordsFile(s);
    if (const std::uint64_t cut = truncateTornLastLine(file); cut > 0) {
      std::cerr << file << ": cut away a torn last line (" << cut
                << " bytes without a newline, left by an interrupted run); its location is labelled again\n";
    }
  }
  LabelTally tally;
  tally.total = countTodo();
  const json estimate = costEstimate(config, tally.total, o.instruction.size());
  std::cerr << "aonav pseudolabels: " << tally.total << " location(s) to label in "
            << (multi ? std::to_string(scenes.size()) + " scene(s) under " + dataset : config.scene)
            << "; estimate: " << estimate["calls_max"] << " model call(s), at most " << estimate["cost_usd_max"].dump()
            << " USD (" << config.low.provider << " low level)\n";
  const json one = costEstimate(config, 1, o.instruction.size())["cost_usd_max"];
  CostBudget budget(config.budget_usd, one.is_number() ? one.get<double>() : 0.0);
  size_t records = 0, missing = 0;
  json per_scene_answer = json::array();
  std::vector<std::string> failed;  // "REL: why" of each scene of a dataset that could not be labelled
  std::vector<std::string> failed_with_records;  // of those, the ones with records in this folder
  for (size_t k = 0; k < scenes.size(); ++k) {
    const LabelScene& s = scenes[k];
    const std::string file = recordsFile(s);
    const auto before = readRecords(file, true);
    std::vector<size_t> todo;
    for (size_t i = assigned[k].first; i < assigned[k].end; i += assigned[k].step) {
      if (!before.count(locationId(i))) todo.push_back(i);
    }
    if (before.empty() && (todo.empty() || budget.stopped())) {
      missing += todo.size();
      continue;  // nothing of this scene is in this folder, nor will be now: not loaded
    }
    json scene_answer = {{"scene", s.rel}};
    // A scene of a dataset that cannot be loaded, or cannot hold the locations, does not stop the
    // others: the run ends with exit 2 naming it, and a rerun tries it again. Everything else (the
    // provider, the disk, the folder's files, the configuration) stops the run at once, as for one scene.
    auto sceneFailed = [&](const std::exception& e) {
      failed.push_back(s.rel + ": " + e.what());
      if (!before.empty()) failed_with_records.push_back(s.rel);
      std::cerr << "aonav pseudolabels: scene " << s.rel << " failed: " << e.what() << "; the other scenes go on\n";
      scene_answer["status"] = "error";
      scene_answer["error"] = e.what();
    };
    std::shared_ptr<const sim::Scene> loaded, scene;  // scene: loaded and holding its locations
    std::vector<AgentPose> poses;
    try {
      loaded = load(s);
    } catch (const InvalidArgument& e) {
      if (!multi) throw;
      sceneFailed(e);
    }
    if (loaded) {
      createFolders(s.folder);
      try {
        poses = locationsFor(*loaded, s.source, params, s.folder,
                             scene_setups.count(k) ? scene_setups.at(k) : sceneSetup(s, config));
        scene = loaded;
      } catch (const SceneCannotHoldLocations& e) {
        if (!multi) throw;
        sceneFailed(e);
      }
    }
    if (scene) {
      labelScene(scene, s, poses, todo, config, o, budget, tally);
    } else {
      tally.total -= std::min(tally.total, todo.size());
    }
    const auto after = readRecords(file, false);
    if (scene) exportOf(*scene, s, after);
    records += after.size();
    size_t scene_missing = 0;
    scene_missing += assigned[k].count() - doneOfShare(assigned[k], after);
    missing += scene_missing;
    if (multi) {
      scene_answer["records"] = after.size();
      scene_answer["locations_not_labelled"] = scene_missing;
      if (!scene_answer.contains("status")) scene_answer["status"] = "ok";
      per_scene_answer.push_back(std::move(scene_answer));
    }
  }
  if (::isatty(::fileno(stderr)) != 0 && tally.labelled > 0) std::cerr << "\n";
  // An export without a scene whose records are in the folder would silently drop them: the
  // previous export is kept instead, and the answer says why.
  const json exported = failed_with_records.empty()
                            ? writeExport(rows, export_dir, o.views, export_seconds)
                            : json{{"written", false},
                                   {"why", "scene(s) with records could not be loaded: " +
                                               shortPrefix(failed_with_records.front(), 200) +
                                               "; the previous export is left as it was"}};
  json answer = {{"out", o.out}, {"scene", multi ? json() : json(config.scene)},
                 {"labelled_now", tally.labelled}, {"records", records},
                 {"locations_not_labelled", missing}, {"verdicts_now", tally.verdicts},
                 {"spent_usd", tally.spent}, {"budget", budget.toJson()}, {"estimate", estimate},
                 {"export", exported}};
  if (multi) {
    answer["scenes_dir"] = dataset;
    answer["scenes"] = per_scene_answer;
  } else {
    answer["labels"] = recordsFile(scenes.front());
  }
  if (multi) answer["scenes_failed"] = failed.size();
  answer["policy"] = policyJson(config.validator);
  answer["safe_labels"] = labelGuarantee();
  std::cout << dumpAnswer(answer) << "\n";
  if (!failed.empty()) {
    const bool none = failed.size() == scenes.size();
    throw InvalidArgument(std::to_string(failed.size()) + " of " + std::to_string(scenes.size()) + " scene(s) under " +
                          dataset + " could not be labelled (\"status\": \"error\" in the answer's scenes; " +
                          (none ? std::string("no scene ran") : std::string("the others ran and their labels are written")) +
                          "; a rerun tries them again; to leave a scene out, give a folder of links to the others); "
                          "the first, " + shortPrefix(failed.front(), 300));
  }
  return 0;
}

}  // namespace aonav::apps
