// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/regression.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <octomap/OcTree.h>
#include <yaml-cpp/yaml.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"
#include "aonav/common/path_io.hpp"
#include "aonav/common/text.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/map_io.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/mesh_collision_oracle.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::evaluation {

using executive::AonavConfig;
using executive::configFromYaml;
using executive::validatorParamsFor;

bool trulyUnsafe(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot, double floor_band,
                 const Path3& path) {
  return oracle.pathCollides(path, robot) || oracle.pathFirstUnsupported(path, robot.radius, floor_band).has_value();
}

namespace {

// Calls visit(p) at the foot points along `path` every centimetre (a single point once) until it
// returns true; returns whether it did.
template <typename Visit>
bool anyPoseAlong(const Path3& path, Visit&& visit) {
  for (size_t i = 0; i < path.size(); ++i) {
    const Eigen::Vector3d& a = path[i];
    const Eigen::Vector3d& b = i + 1 < path.size() ? path[i + 1] : path[i];
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.01)));
    for (int k = 0; k <= steps; ++k) {
      if (visit(Eigen::Vector3d(a + (b - a) * (static_cast<double>(k) / steps)))) return true;
    }
    if (i + 1 == path.size()) break;
  }
  return false;
}

// The first foot point along `path`, every centimetre, at which the robot truly touches the mesh.
std::optional<Eigen::Vector3d> firstContact(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot,
                                            const Path3& path) {
  std::optional<Eigen::Vector3d> contact;
  anyPoseAlong(path, [&](const Eigen::Vector3d& p) {
    if (oracle.collidesAt(p, robot)) contact = p;
    return contact.has_value();
  });
  return contact;
}

}  // namespace

bool contactLiesWithinAVoxelOfTheMap(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot,
                                     double floor_band, const planning::PathValidator& validator, double voxel,
                                     const Path3& path) {
  if (path.empty()) return false;
  try {
    // Only a path that truly stands on the floor all along, and only contacts: a floor failure is
    // never explained away.
    if (oracle.pathFirstUnsupported(path, robot.radius, floor_band)) return false;
    planning::ValidatorParams body = validator.params();
    body.floor_check = false;  // the body at the contact
    planning::ValidatorParams grown = body;
    grown.unknown = planning::UnknownSpace::kFree;  // a collision with an observed surface, not unknown space
    grown.robot.padding = std::min(1.0, grown.robot.padding + voxel);
    const auto at_body = validator.withParams(body);
    const auto at_grown = validator.withParams(grown);
    // Every contact along the path, every centimetre, must be one the grown robot finds and the body not.
    bool any = false;
    const bool unexplained = anyPoseAlong(path, [&](const Eigen::Vector3d& p) {
      if (!oracle.collidesAt(p, robot)) return false;
      any = true;
      return !at_body->isPointFree(p) || at_grown->isPointFree(p);
    });
    if (unexplained) return false;
    return any;
  } catch (const std::exception&) {
    return false;
  }
}

bool failureLiesInUnobservedSpace(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot,
                                  double floor_band, const planning::PathValidator& validator, const Path3& path) {
  if (validator.params().unknown == planning::UnknownSpace::kOccupied || path.empty()) return false;
  try {
    const std::optional<Eigen::Vector3d> contact = firstContact(oracle, robot, path);
    planning::ValidatorParams strict = validator.params();
    strict.unknown = planning::UnknownSpace::kOccupied;
    if (contact) {
      strict.floor_check = false;  // the body at the contact, not the floor under it
      return validator.isPointFree(*contact) && !validator.withParams(strict)->isPointFree(*contact);
    }
    const auto gap = oracle.pathFirstUnsupported(path, robot.radius, floor_band);
    if (!gap) return false;
    return validator.isPointFree(*gap) && !validator.withParams(strict)->isPointFree(*gap);
  } catch (const std::exception&) {
    return false;
  }
}

sim::OracleRobot groundTruthRobot(const planning::RobotShape& robot) {
  sim::OracleRobot truth;
  truth.radius = robot.radius;
  truth.bottom = robot.ground_clearance;
  truth.top = robot.height;
  return truth;
}

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kCaseFormat = "aonav-case-1";
constexpr const char* kProposalsFormat = "aonav-proposals-1";
constexpr int kCaseRepairIterations = 1000;  // when the case's repair.max_iterations is 0
constexpr double kCaseRepairTimeCap = 5.0;   // s, only a safety net

std::optional<ViewDirection> parseView(const std::string& name) {
  for (ViewDirection v : kAllViews) {
    if (name == viewName(v)) return v;
  }
  return std::nullopt;
}

YAML::Node loadYamlFile(const std::string& file) {
  // Read whole and bounded first: a FIFO or device named case.yaml is refused, not waited on.
  const std::string text = readTextFile(file, 16ull << 20, "the case file size limit (16 MiB)");
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(file + ": not valid YAML: " + e.what());
  }
}

template <typename T>
T yamlValue(const YAML::Node& node, const std::string& file, const std::string& key, const std::string& kind) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    std::ostringstream value;
    value << node;
    throw InvalidArgument(file + ": " + key + " = " + value.str() + ": expected " + kind);
  }
}

std::string resolve(const std::string& directory, const std::string& entry) {
  if (entry.empty() || sim::parseBuiltinScene(entry)) return entry;
  const fs::path p(entry);
  return p.is_absolute() ? entry : (fs::path(directory) / p).string();
}

Eigen::Vector2d pixelOf(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number()) {
    throwInvalid(where, j.dump(), "expected [u, v]");
  }
  const Eigen::Vector2d p(j[0].get<double>(), j[1].get<double>());
  if (!p.allFinite()) throwInvalid(where, j.dump(), "must be finite");
  return p;
}

Eigen::Vector3d pointOf(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number()) {
    throwInvalid(where, j.dump(), "expected [x, y, z]");
  }
  const Eigen::Vector3d p(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
  if (!p.allFinite()) throwInvalid(where, j.dump(), "must be finite");
  return p;
}

std::vector<CaseProposal> readProposals(const std::string& file, bool has_observation) {
  json doc;
  try {
    doc = json::parse(readTextFile(file, 256ull << 20, "the case file size limit (256 MiB)"));
  } catch (const json::exception& e) {
    throw InvalidArgument(file + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object() || !doc.contains("proposals") || !doc["proposals"].is_array()) {
    throw InvalidArgument(file + ": expected {\"format\": \"" + std::string(kProposalsFormat) +
                          "\", \"proposals\": [...]}");
  }
  if (doc.contains("format") && doc["format"] != kProposalsFormat) {
    throwInvalid(file + ": format", doc["format"].dump(), std::string("expected ") + kProposalsFormat);
  }
  std::vector<CaseProposal> out;
  std::set<int> ids;
  const json& list = doc["proposals"];
  for (size_t i = 0; i < list.size(); ++i) {
    const json& p = list[i];
    const std::string where = file + ": proposals[" + std::to_string(i) + "]";
    if (!p.is_object()) throwInvalid(where, p.dump(), "expected an object");
    for (const auto& [key, value] : p.items()) {
      static const std::set<std::string> known = {"id", "view", "pixels", "markers", "points", "note"};
      if (!known.count(key)) throw InvalidArgument(where + ": unknown key \"" + key + "\"");
    }
    CaseProposal c;
    if (!p.contains("id") || !p["id"].is_number_integer()) throwInvalid(where + ".id", p.value("id", json()).dump(), "expected an integer");
    c.id = p["id"].get<int>();
    if (!ids.insert(c.id).second) throwInvalid(where + ".id", c.id, "appears twice");
    if (p.contains("view")) {
      const std::string name = p["view"].is_string() ? p["view"].get<std::string>() : p["view"].dump();
      c.view = parseView(name);
      if (!c.view) throwInvalid(where + ".view", name, "expected front, left, back or right");
    }
    if (p.contains("pixels")) {
      if (!p["pixels"].is_array()) throwInvalid(where + ".pixels", p["pixels"].dump(), "expected [[u, v], ...]");
      for (size_t k = 0; k < p["pixels"].size(); ++k) {
        c.pixels.push_back(pixelOf(p["pixels"][k], where + ".pixels[" + std::to_string(k) + "]"));
      }
    }
    if (p.contains("markers")) {
      if (!p["markers"].is_array()) throwInvalid(where + ".markers", p["markers"].dump(), "expected [id, ...]");
      for (const json& m : p["markers"]) {
        if (!m.is_number_integer()) throwInvalid(where + ".markers", m.dump(), "expected integers");
        c.markers.push_back(m.get<int>());
      }
    }
    if (p.contains("points")) {
      if (!p["points"].is_array()) throwInvalid(where + ".points", p["points"].dump(), "expected [[x, y, z], ...]");
      for (size_t k = 0; k < p["points"].size(); ++k) {
        c.points.push_back(pointOf(p["points"][k], where + ".points[" + std::to_string(k) + "]"));
      }
    }
    if (p.contains("note") && p["note"].is_string()) c.note = p["note"].get<std::string>();
    if (c.points.empty()) {
      if (c.pixels.empty()) throw InvalidArgument(where + ": needs \"points\" (3D) or \"view\" and \"pixels\"");
      if (!c.view) throw InvalidArgument(where + ": a pixel path needs \"view\"");
      if (!has_observation) {
        throw InvalidArgument(where + ": a pixel path needs the case's observation (case.yaml: observation)");
      }
    }
    out.push_back(std::move(c));
  }
  if (out.empty()) throw InvalidArgument(file + ": no proposals");
  return out;
}

std::vector<ProposalExpectation> readExpectations(const std::string& file, const std::vector<CaseProposal>& proposals) {
  const YAML::Node doc = loadYamlFile(file);
  if (!doc.IsMap() || !doc["proposals"] || !doc["proposals"].IsSequence()) {
    throw InvalidArgument(file + ": expected \"proposals:\" with a list of expectations");
  }
  std::set<int> known_ids;
  for (const auto& p : proposals) known_ids.insert(p.id);
  std::set<int> seen;
  std::vector<ProposalExpectation> out;
  const YAML::Node list = doc["proposals"];
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node e = list[i];
    const std::string where = "proposals[" + std::to_string(i) + "]";
    if (!e.IsMap()) throw InvalidArgument(file + ": " + where + ": expected a mapping");
    for (const auto& kv : e) {
      static const std::set<std::string> known = {"id", "verdict", "first_failing_segment", "repair",
                                                  "max_added_length", "truly_collides"};
      if (!kv.first.IsScalar()) throw InvalidArgument(file + ": " + where + ": a key must be plain text");
      const std::string key = kv.first.as<std::string>();
      if (!known.count(key)) throw InvalidArgument(file + ": " + where + ": unknown key \"" + key + "\"");
    }
    ProposalExpectation x;
    if (!e["id"]) throw InvalidArgument(file + ": " + where + ": missing id");
    x.id = yamlValue<int>(e["id"], file, where + ".id", "an integer");
    if (!known_ids.count(x.id)) throwInvalid(file + ": " + where + ".id", x.id, "no such proposal in proposals.json");
    if (!seen.insert(x.id).second) throwInvalid(file + ": " + where + ".id", x.id, "appears twice");
    if (e["verdict"]) {
      x.verdict = yamlValue<std::string>(e["verdict"], file, where + ".verdict", "text");
      static const std::set<std::string> verdicts = {"free", "collision", "unknown", "unsupported", "blocked"};
      if (!verdicts.count(x.verdict)) {
        throwInvalid(file + ": " + where + ".verdict", x.verdict, "expected free, collision, unknown, unsupported or blocked");
      }
    }
    if (e["first_failing_segment"]) {
      if (e["first_failing_segment"].IsNull()) {
        x.first_failing_segment = -1;
      } else {
        x.first_failing_segment = yamlValue<long>(e["first_failing_segment"], file, where + ".first_failing_segment",
                                                  "a segment index or null");
        if (*x.first_failing_segment < -1) throwInvalid(file + ": " + where + ".first_failing_segment", *x.first_failing_segment, "must be >= 0 (or null)");
      }
    }
    if (e["repair"]) {
      x.repair = yamlValue<std::string>(e["repair"], file, where + ".repair", "text");
      if (x.repair != "unchanged" && x.repair != "repaired" && x.repair != "failed") {
        throwInvalid(file + ": " + where + ".repair", x.repair, "expected unchanged, repaired or failed");
      }
    }
    if (e["max_added_length"]) {
      x.max_added_length_m = yamlValue<double>(e["max_added_length"], file, where + ".max_added_length", "a number (m)");
      if (!(*x.max_added_length_m >= 0)) throwInvalid(file + ": " + where + ".max_added_length", *x.max_added_length_m, "must be >= 0 m");
    }
    if (e["truly_collides"]) x.truly_collides = yamlValue<bool>(e["truly_collides"], file, where + ".truly_collides", "true or false");
    out.push_back(x);
  }
  return out;
}

std::string statusName(const planning::PathVerdict& verdict) {
  const auto first = verdict.firstBlocked();
  return first ? planning::toString(verdict.segments[*first].status) : "free";
}

double fixedPoint(double value, double step) { return std::ceil(value / step - 1e-9) * step; }

}  // namespace

RegressionCase readCase(const std::string& directory) {
  RegressionCase c;
  c.directory = directory;
  if (!fs::is_directory(directory)) throw InvalidArgument(directory + ": no such case folder");
  const std::string file = (fs::path(directory) / "case.yaml").string();
  const YAML::Node doc = loadYamlFile(file);
  if (!doc.IsMap()) throw InvalidArgument(file + ": expected a mapping");
  for (const auto& kv : doc) {
    static const std::set<std::string> known = {"format", "name", "description", "source", "tags", "map",
                                                "observation", "viewpoint", "camera_steepest_deg", "scene", "scene_up", "scene_scale", "config"};
    if (!kv.first.IsScalar()) throw InvalidArgument(file + ": a key must be plain text, not a list or a mapping");
    const std::string key = kv.first.as<std::string>();
    if (!known.count(key)) throw InvalidArgument(file + ": unknown key \"" + key + "\"");
  }
  const std::string format = doc["format"] ? yamlValue<std::string>(doc["format"], file, "format", "text") : "";
  if (format != kCaseFormat) throwInvalid(file + ": format", format, std::string("expected ") + kCaseFormat);
  c.name = doc["name"] ? yamlValue<std::string>(doc["name"], file, "name", "text")
                       : fs::path(directory).lexically_normal().filename().string();
  if (c.name.empty()) c.name = fs::path(directory).lexically_normal().parent_path().filename().string();
  if (doc["description"]) c.description = yamlValue<std::string>(doc["description"], file, "description", "text");
  if (doc["source"]) c.source = yamlValue<std::string>(doc["source"], file, "source", "text");
  if (doc["tags"]) {
    if (!doc["tags"].IsSequence()) throw InvalidArgument(file + ": tags: expected a list");
    for (const auto& t : doc["tags"]) c.tags.push_back(yamlValue<std::string>(t, file, "tags", "text"));
  }
  if (doc["map"]) c.map_file = resolve(directory, yamlValue<std::string>(doc["map"], file, "map", "a file name"));
  if (doc["observation"]) {
    c.observation_dir = resolve(directory, yamlValue<std::string>(doc["observation"], file, "observation", "a folder name"));
  }
  if (doc["viewpoint"]) {
    const YAML::Node& v = doc["viewpoint"];
    if (!v.IsSequence() || v.size() != 4) {
      throw InvalidArgument(file + ": viewpoint: expected [x, y, z, yaw] (where the cameras stood: foot point in m, "
                            "heading of the front view in rad, or ~ when unknown)");
    }
    double xyzw[4] = {0, 0, 0, 0};
    const bool heading = !v[3].IsNull();
    for (size_t i = 0; i < (heading ? 4u : 3u); ++i) {
      xyzw[i] = yamlValue<double>(v[i], file, "viewpoint[" + std::to_string(i) + "]", "a number");
      if (!std::isfinite(xyzw[i]) || std::fabs(xyzw[i]) > 1e6) {
        throwInvalid(file + ": viewpoint[" + std::to_string(i) + "]", xyzw[i], "must be finite and within 1e6");
      }
    }
    c.viewpoint = planning::Viewpoint{Eigen::Vector3d(xyzw[0], xyzw[1], xyzw[2]),
                                      heading ? std::optional<double>(xyzw[3]) : std::nullopt};
  }
  if (doc["camera_steepest_deg"]) {
    const double deg = yamlValue<double>(doc["camera_steepest_deg"], file, "camera_steepest_deg", "a number");
    if (!std::isfinite(deg) || deg <= 0.0 || deg > 90.0) {
      throwInvalid(file + ": camera_steepest_deg", deg, "must be in (0, 90] deg (the steepest ray the cameras saw)");
    }
    if (!c.viewpoint) throw InvalidArgument(file + ": camera_steepest_deg: given without a viewpoint");
    if (doc["observation"]) {
      throw InvalidArgument(file + ": camera_steepest_deg: given with an observation (its views give their own)");
    }
    c.camera_steepest_deg = deg;
  }
  if (c.map_file.empty() && c.observation_dir.empty()) {
    throw InvalidArgument(file + ": needs \"map\" (an OctoMap .bt/.ot) or \"observation\" (views to build it from)");
  }
  if (!c.map_file.empty() && !fs::is_regular_file(c.map_file)) throwInvalid(file + ": map", c.map_file, "no such file");
  if (!c.observation_dir.empty() && !fs::is_directory(c.observation_dir)) {
    throwInvalid(file + ": observation", c.observation_dir, "no such folder");
  }
  if (doc["scene"]) {
    c.scene_entry = yamlValue<std::string>(doc["scene"], file, "scene", "a mesh file or builtin:K");
    c.scene = resolve(directory, c.scene_entry);
    if (!sim::parseBuiltinScene(c.scene) && !fs::is_regular_file(c.scene)) throwInvalid(file + ": scene", c.scene, "no such file");
  }
  if (doc["scene_up"]) c.scene_load.up = sim::parseUpAxis(yamlValue<std::string>(doc["scene_up"], file, "scene_up", "y or z"));
  if (doc["scene_scale"]) c.scene_load.scale = yamlValue<double>(doc["scene_scale"], file, "scene_scale", "a number");
  c.scene_load.validate();
  if (doc["config"] && !doc["config"].IsNull()) {
    YAML::Emitter out;
    out << doc["config"];
    c.config_yaml = out.c_str();
  }
  c.config = configFromYaml(c.config_yaml, file + ": config");
  c.proposals = readProposals((fs::path(directory) / "proposals.json").string(), !c.observation_dir.empty());
  const std::string expect = (fs::path(directory) / "expect.yaml").string();
  if (fs::exists(expect)) {
    c.expectations = readExpectations(expect, c.proposals);
    c.has_expectations = true;
  }
  return c;
}

std::vector<std::string> findCases(const std::vector<std::string>& paths) {
  std::set<std::string> found;
  for (const std::string& path : paths) {
    if (!fs::exists(path)) throwInvalid("case path", path, "does not exist");
    size_t before = found.size();
    if (fs::is_regular_file(fs::path(path) / "case.yaml")) {
      found.insert(fs::path(path).lexically_normal().string());
    } else if (fs::is_directory(path)) {
      // Folder symlinks are not followed; a dangling or looping link is skipped, an unreadable
      // folder is an error naming it (no call here throws a filesystem_error).
      std::error_code error;
      fs::recursive_directory_iterator it(path, fs::directory_options::none, error), end;
      for (; !error && it != end; it.increment(error)) {
        std::error_code ignored;
        if (it->path().filename() == "case.yaml" && it->is_regular_file(ignored)) {
          found.insert(it->path().parent_path().lexically_normal().string());
        }
      }
      if (error) throwInvalid("case path", path, "cannot be listed: " + error.message());
    }
    if (found.size() == before) throwInvalid("case path", path, "holds no case (no case.yaml)");
  }
  return {found.begin(), found.end()};
}

namespace {

// What the safety layer does with the proposal `j.raw`, and what the scene says of it: fills j's
// verdict, repair and ground truth, its failures (broken safety rules only) and policy notes
// (contacts that only the blind-region policy let through).
void judgeProposal(const planning::PathValidator& validator, const planning::OmplPathRepairer& repairer,
                   const sim::MeshCollisionOracle* oracle, const sim::OracleRobot& robot, double floor_band,
                   ProposalResult& j) {
  const Path3& raw = j.raw;
  const planning::PathVerdict verdict = validator.validate(raw);
  j.verdict = statusName(verdict);
  if (const auto first = verdict.firstBlocked()) j.first_failing_segment = static_cast<long>(*first);
  if (verdict.collision_free) {
    j.repair = "unchanged";
    j.followed = raw;
  } else {
    const planning::RepairResult repair = repairer.repair(raw, verdict);
    j.repair = planning::toString(repair.status);
    j.repair_outcome = repair.failure_outcome;
    j.added_length_m = repair.added_length_m;
    if (repair.status == planning::RepairStatus::kRepaired || repair.failure_outcome == "truncated") {
      j.followed = repair.points;
    }
    // The repairer's word is checked, not taken: what it hands on must pass the validator again.
    if (repair.status != planning::RepairStatus::kFailed && !validator.validate(repair.points).collision_free) {
      j.failures.push_back("the repairer called its output " + j.repair + " but the validator rejects it");
    }
  }
  if (oracle != nullptr) {
    j.raw_truly_collides = oracle->pathCollides(raw, robot);
    j.raw_truly_unsupported = oracle->pathFirstUnsupported(raw, robot.radius, floor_band).has_value();
    const bool moves = j.followed.size() >= 2;
    j.followed_truly_collides = moves && oracle->pathCollides(j.followed, robot);
    j.followed_truly_unsupported = moves && oracle->pathFirstUnsupported(j.followed, robot.radius, floor_band);
    const std::string kind = j.repair == "repaired" ? "repaired" : j.repair == "unchanged" ? "followed" : "truncated";
    // A contact inside unobserved space that the blind-region policy exempts is what the policy
    // says it cannot prove: reported, not a failure. Anything the map had observed is a failure.
    auto onlyTheBlindRegion = [&](const Path3& path) {
      return failureLiesInUnobservedSpace(*oracle, robot, floor_band, validator, path);
    };
    if (*j.raw_truly_collides && verdict.collision_free) {
      if (onlyTheBlindRegion(raw)) {
        j.policy_notes.push_back(std::string("passed a path that truly collides where the robot would overlap unobserved "
                                             "space the policy allows (validator.unknown: ") +
                                 planning::toString(validator.params().unknown) + "; unknown: occupied blocks it there)");
      } else {
        j.failures.push_back("the validator passed a path that truly collides with the scene (a miss)");
      }
    } else if (*j.followed_truly_collides) {
      if (onlyTheBlindRegion(j.followed)) {
        j.policy_notes.push_back("the " + kind + " path truly collides where the robot would overlap unobserved space "
                                 "the policy allows (validator.unknown: " +
                                 std::string(planning::toString(validator.params().unknown)) + ")");
      } else {
        j.failures.push_back("the " + kind + " path collides with the scene");
      }
    }
    if (*j.raw_truly_unsupported && verdict.collision_free) {
      j.failures.push_back("the validator passed a path with no floor under it somewhere (a miss)");
    } else if (*j.followed_truly_unsupported) {
      j.failures.push_back("the " + kind + " path has no floor under it somewhere");
    }
  }
}

// The case's map: its map file, else built from its observation's depth views.
std::shared_ptr<const octomap::OcTree> caseMap(const RegressionCase& c, const std::optional<Observation>& observation) {
  if (!c.map_file.empty()) return perception::readOcTree(c.map_file);
  perception::OccupancyMapBuilder builder(c.config.map);
  builder.insertViews(perception::depthViewsOf(*observation));
  return builder.shared();
}

// The blind region is that of the case's cameras: from its views, else its viewpoint; a case
// with neither has none (blind_region then answers as occupied).
planning::ValidatorParams caseValidatorParams(const RegressionCase& c, const std::optional<Observation>& observation) {
  planning::ValidatorParams vp = c.config.validator;
  if (observation) {
    vp = validatorParamsFor(c.config.validator, *observation);
  } else if (c.viewpoint) {
    vp.viewpoint = c.viewpoint;
    vp.camera_steepest_deg = c.camera_steepest_deg;
  }
  return vp;
}

// Iterations, not time, bound the planner here, so a case gives the same result on any machine
// and under any load.
planning::RepairParams caseRepairParams(const RegressionCase& c) {
  planning::RepairParams repair_params = c.config.repair;
  if (repair_params.max_iterations == 0) repair_params.max_iterations = kCaseRepairIterations;
  repair_params.time_budget = std::max(repair_params.time_budget, kCaseRepairTimeCap);
  return repair_params;
}

// A proposal's raw path: its points, else the agent's foot point and then each pixel unprojected
// with its view's depth. @throws InvalidArgument naming the proposal and pixel when the view, the
// pixel or its depth is missing.
Path3 rawPathOf(const CaseProposal& p, const std::optional<Observation>& observation) {
  if (!p.points.empty()) return p.points;
  const ObservationView* view = nullptr;
  for (const auto& v : observation->views) {
    if (v.direction == *p.view) view = &v;
  }
  if (view == nullptr || view->depth.empty()) {
    throw InvalidArgument("proposal " + std::to_string(p.id) + ": the observation has no " + viewName(*p.view) +
                          " depth view");
  }
  const CameraModel camera(view->intrinsics);
  Path3 raw;
  raw.push_back(observation->agent.p_WB);
  for (size_t k = 0; k < p.pixels.size(); ++k) {
    const long u = std::lround(p.pixels[k].x()), v = std::lround(p.pixels[k].y());
    if (u < 0 || v < 0 || u >= view->depth.width || v >= view->depth.height) {
      throw InvalidArgument("proposal " + std::to_string(p.id) + ": pixels[" + std::to_string(k) +
                            "] is outside the " + viewName(*p.view) + " view");
    }
    const double d = view->depth.at(static_cast<int>(u), static_cast<int>(v));
    if (!std::isfinite(d) || d <= 0) {
      throw InvalidArgument("proposal " + std::to_string(p.id) + ": pixels[" + std::to_string(k) +
                            "] has no depth in the " + viewName(*p.view) + " view");
    }
    raw.push_back(view->X_WC * camera.unproject(p.pixels[k].x(), p.pixels[k].y(), d));
  }
  return raw;
}

// What differs from the proposal's expect.yaml entry: failures, and a repair that now succeeds
// where it was expected to fail as an improvement.
void compareWithExpectation(const ProposalExpectation& e, ProposalResult& r) {
  if (!e.verdict.empty()) {
    const bool ok = e.verdict == "blocked" ? r.verdict != "free" : r.verdict == e.verdict;
    if (!ok) r.failures.push_back("verdict " + r.verdict + ", expected " + e.verdict);
  }
  if (e.first_failing_segment && *e.first_failing_segment != r.first_failing_segment) {
    auto name = [](long s) { return s < 0 ? std::string("none") : std::to_string(s); };
    r.failures.push_back("first failing segment " + name(r.first_failing_segment) + ", expected " +
                         name(*e.first_failing_segment));
  }
  if (!e.repair.empty() && e.repair != r.repair) {
    if (e.repair == "failed" && r.repair == "repaired") {
      r.improvements.push_back("repaired, expected to fail");
    } else {
      r.failures.push_back("repair " + r.repair + ", expected " + e.repair);
    }
  }
  if (e.max_added_length_m && r.added_length_m > *e.max_added_length_m + 1e-6) {
    std::ostringstream s;
    s.precision(3);
    s << "repair added " << r.added_length_m << " m, bound " << *e.max_added_length_m << " m";
    r.failures.push_back(s.str());
  }
  if (e.truly_collides && r.raw_truly_collides && *e.truly_collides != *r.raw_truly_collides) {
    r.failures.push_back(std::string("ground truth changed: the raw path now ") +
                         (*r.raw_truly_collides ? "collides" : "is free") + " against the scene");
  }
}

}  // namespace

CaseResult runCase(const RegressionCase& c) {
  const auto start = std::chrono::steady_clock::now();
  CaseResult result;
  result.name = c.name;
  result.directory = c.directory;
  try {
    std::optional<Observation> observation;
    if (!c.observation_dir.empty()) observation = perception::readObservation(c.observation_dir);
    const std::shared_ptr<const octomap::OcTree> map = caseMap(c, observation);
    const planning::ValidatorParams vp = caseValidatorParams(c, observation);
    const planning::OctreePathValidator validator(map, vp);
    const planning::RepairParams repair_params = caseRepairParams(c);
    const planning::OmplPathRepairer repairer(validator, repair_params);
    std::unique_ptr<planning::PathValidator> shipped_validator;
    if (vp.unknown != planning::ValidatorParams{}.unknown) {
      shipped_validator = validator.withUnknown(planning::ValidatorParams{}.unknown);
    }
    std::unique_ptr<sim::MeshCollisionOracle> oracle;
    std::optional<sim::TriangleMesh> mesh;
    if (!c.scene.empty()) {
      mesh = sim::loadSceneMesh(c.scene, c.scene_load);
      oracle = std::make_unique<sim::MeshCollisionOracle>(*mesh);
    }
    // Ground truth is the robot itself; padding is the validator's margin, not the robot's size.
    const sim::OracleRobot robot = groundTruthRobot(c.config.validator.robot);

    std::map<int, const ProposalExpectation*> expected;
    for (const auto& e : c.expectations) expected[e.id] = &e;

    for (const CaseProposal& p : c.proposals) {
      ProposalResult r;
      r.id = p.id;
      r.raw = rawPathOf(p, observation);
      judgeProposal(validator, repairer, oracle.get(), robot, c.config.validator.floor_band, r);
      if (shipped_validator) {
        // The case tests another unknown-space policy: the shipped one must be safe here too.
        const planning::OmplPathRepairer shipped_repairer(*shipped_validator, repair_params);
        ProposalResult shipped;
        shipped.raw = r.raw;
        judgeProposal(*shipped_validator, shipped_repairer, oracle.get(), robot, c.config.validator.floor_band, shipped);
        for (const std::string& f : shipped.failures) r.failures.push_back("[shipped policy] " + f);
      }
      const auto it = expected.find(p.id);
      if (it != expected.end()) {
        compareWithExpectation(*it->second, r);
      } else if (c.has_expectations) {
        r.failures.push_back("no expectation in expect.yaml (aonav regress --update records one)");
      }
      result.proposals.push_back(std::move(r));
    }
    bool failed = false;
    for (const auto& r : result.proposals) failed = failed || !r.failures.empty();
    result.status = failed ? "fail" : c.has_expectations ? "pass" : "new";
  } catch (const std::exception& e) {
    result.status = "error";
    result.error = e.what();
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

namespace {

// The one writer of expect.yaml (fields that are not set are left out).
void writeExpectations(const std::string& directory, const std::vector<ProposalExpectation>& expectations) {
  YAML::Emitter out;
  out.SetDoublePrecision(6);
  out << YAML::Comment("Expectations of this case (aonav regress --update rewrites them; edit by hand to tighten).");
  out << YAML::BeginMap << YAML::Key << "proposals" << YAML::Value << YAML::BeginSeq;
  for (const ProposalExpectation& e : expectations) {
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << e.id;
    if (!e.verdict.empty()) out << YAML::Key << "verdict" << YAML::Value << e.verdict;
    if (e.first_failing_segment) {
      out << YAML::Key << "first_failing_segment" << YAML::Value;
      if (*e.first_failing_segment < 0) {
        out << YAML::Null;
      } else {
        out << *e.first_failing_segment;
      }
    }
    if (!e.repair.empty()) out << YAML::Key << "repair" << YAML::Value << e.repair;
    if (e.max_added_length_m) out << YAML::Key << "max_added_length" << YAML::Value << *e.max_added_length_m;
    if (e.truly_collides) out << YAML::Key << "truly_collides" << YAML::Value << *e.truly_collides;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  writeTextFileAtomic((fs::path(directory) / "expect.yaml").string(), std::string(out.c_str()) + "\n");
}

}  // namespace

void updateExpectations(const RegressionCase& c, const CaseResult& result) {
  if (result.status == "error") throw InvalidArgument(c.directory + ": cannot update a case that does not run: " + result.error);
  std::vector<ProposalExpectation> expectations;
  for (const ProposalResult& r : result.proposals) {
    ProposalExpectation e;
    e.id = r.id;
    e.verdict = r.verdict;
    e.first_failing_segment = r.first_failing_segment;
    e.repair = r.repair;
    if (r.repair != "unchanged") e.max_added_length_m = fixedPoint(1.25 * std::max(r.added_length_m, 0.0) + 0.1, 0.01);
    e.truly_collides = r.raw_truly_collides;
    expectations.push_back(e);
  }
  writeExpectations(c.directory, expectations);
}

RegressionCase writeCase(const std::string& directory, const CaseSpec& spec) {
  const fs::path dir(directory);
  if (fs::exists(dir / "case.yaml")) throwInvalid("case folder", directory, "already holds a case (nothing was overwritten)");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throwInvalid("case folder", directory, "cannot be created: " + ec.message());
  if (!spec.map && !spec.observation) throw InvalidArgument(directory + ": a case needs a map or an observation");

  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "format" << YAML::Value << kCaseFormat;
  y << YAML::Key << "name" << YAML::Value << spec.name;
  if (!spec.description.empty()) y << YAML::Key << "description" << YAML::Value << spec.description;
  if (!spec.source.empty()) y << YAML::Key << "source" << YAML::Value << spec.source;
  y << YAML::Key << "tags" << YAML::Value << YAML::Flow << spec.tags;
  if (spec.map) {
    perception::writeOcTree(*spec.map, (dir / "map.bt").string());
    y << YAML::Key << "map" << YAML::Value << "map.bt";
  }
  if (spec.observation) {
    perception::writeObservation(*spec.observation, (dir / "views").string());
    y << YAML::Key << "observation" << YAML::Value << "views";
  }
  if (spec.viewpoint) {
    y << YAML::Key << "viewpoint" << YAML::Value << YAML::Flow << YAML::BeginSeq << spec.viewpoint->foot.x()
      << spec.viewpoint->foot.y() << spec.viewpoint->foot.z();
    if (spec.viewpoint->yaw) {
      y << *spec.viewpoint->yaw;
    } else {
      y << YAML::Null;  // heading unknown: the inscribed cone
    }
    y << YAML::EndSeq;
    // A case with views takes their own (readCase refuses both).
    if (spec.camera_steepest_deg && !spec.observation) {
      y << YAML::Key << "camera_steepest_deg" << YAML::Value << *spec.camera_steepest_deg;
    }
  }
  if (spec.scene_mesh != nullptr) {
    sim::writeMesh(*spec.scene_mesh, (dir / "scene.obj").string());
    y << YAML::Key << "scene" << YAML::Value << "scene.obj";
  } else if (!spec.scene_reference.empty()) {
    y << YAML::Key << "scene" << YAML::Value << spec.scene_reference;
    if (!sim::parseBuiltinScene(spec.scene_reference)) {
      y << YAML::Key << "scene_up" << YAML::Value << (spec.scene_load.up == sim::UpAxis::kY ? "y" : "z");
      y << YAML::Key << "scene_scale" << YAML::Value << spec.scene_load.scale;
    }
  }
  if (!spec.config_yaml.empty()) {
    YAML::Node config;
    try {
      config = YAML::Load(spec.config_yaml);
    } catch (const YAML::Exception& e) {
      throw InvalidArgument(directory + ": config section is not valid YAML: " + e.what());
    }
    y << YAML::Key << "config" << YAML::Value << config;
  }
  y << YAML::EndMap;

  // One proposal per line, coordinates rounded to a micrometre (pixels to 1/1000): readable diffs.
  auto round = [](double v, double scale) { return std::round(v * scale) / scale; };
  std::string proposals = std::string("{\"format\": \"") + kProposalsFormat + "\", \"proposals\": [\n";
  for (size_t i = 0; i < spec.proposals.size(); ++i) {
    const CaseProposal& p = spec.proposals[i];
    json j;
    j["id"] = p.id;
    if (p.view) j["view"] = viewName(*p.view);
    if (!p.pixels.empty()) {
      j["pixels"] = json::array();
      for (const auto& px : p.pixels) j["pixels"].push_back({round(px.x(), 1e3), round(px.y(), 1e3)});
    }
    if (!p.markers.empty()) j["markers"] = p.markers;
    if (!p.points.empty()) {
      j["points"] = json::array();
      for (const auto& q : p.points) j["points"].push_back({round(q.x(), 1e6), round(q.y(), 1e6), round(q.z(), 1e6)});
    }
    if (!p.note.empty()) j["note"] = p.note;
    proposals += "  " + j.dump() + (i + 1 < spec.proposals.size() ? ",\n" : "\n");
  }
  proposals += "]}\n";
  writeTextFileAtomic((dir / "proposals.json").string(), proposals);
  // case.yaml last: a folder without it is not a case, so an interrupted write leaves none.
  writeTextFileAtomic((dir / "case.yaml").string(), std::string(y.c_str()) + "\n");

  RegressionCase written = readCase(directory);
  if (!spec.expectations.empty()) {
    writeExpectations(directory, spec.expectations);
  } else {
    updateExpectations(written, runCase(written));
  }
  return readCase(directory);
}

}  // namespace aonav::evaluation
