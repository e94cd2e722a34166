// SPDX-License-Identifier: Apache-2.0
#include "commands.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/path_io.hpp"
#include "aonav/common/text.hpp"
#include "aonav/perception/frame_sequence.hpp"
#include "aonav/perception/map_io.hpp"
#include "aonav/planning/execution_guard.hpp"
#include "json_output.hpp"

namespace aonav::apps {

AgentPose parseAgentPose(const std::string& text, const std::string& option) {
  const std::vector<double> v = parseNumbers(text, option + " \"x y z yaw\"", 4);
  for (size_t i = 0; i < 4; ++i) {
    const double limit = i < 3 ? kMaxOptionCoordinate : kMaxOptionYaw;
    if (!(std::fabs(v[i]) <= limit)) {
      throwInvalid(option, "\"" + shortPrefix(text) + "\"",
                   std::string(i < 3 ? "x, y and z must be within +-1e6 m" : "yaw must be within +-1e6 rad"));
    }
  }
  AgentPose pose;
  pose.p_WB = Eigen::Vector3d(v[0], v[1], v[2]);
  pose.yaw = v[3];
  return pose;
}

void requireOutputDirectory(const std::string& directory, const std::string& option) {
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(directory, error);
  if (std::filesystem::exists(status) && !std::filesystem::is_directory(status)) {
    throwInvalid(option, shortPrefix(directory), "exists and is not a folder");
  }
}

void requireOutputFile(const std::string& file, const std::string& option, const std::vector<std::string>& extensions) {
  const std::filesystem::path path(file);
  std::string ending = path.extension().string();
  std::transform(ending.begin(), ending.end(), ending.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (std::find(extensions.begin(), extensions.end(), ending) == extensions.end()) {
    std::string names;
    for (const std::string& e : extensions) names += (names.empty() ? "" : " or ") + e;
    throwInvalid(option, shortPrefix(file), "the file name must end in " + names);
  }
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) throwInvalid(option, shortPrefix(file), "is a folder");
  const std::filesystem::path folder = path.parent_path();
  if (!folder.empty() && !std::filesystem::is_directory(folder, error)) {
    throwInvalid(option, shortPrefix(file), "its folder " + shortPrefix(folder.string()) + " does not exist");
  }
}

int runMap(const MapOptions& options) {
  requireOutputFile(options.out, "--out", {".bt", ".ot"});
  const perception::FrameSequence sequence(options.frames, options.depth_scale);
  perception::OccupancyMapBuilder builder(options.map);
  std::vector<perception::DepthView> views;
  views.reserve(sequence.size());
  for (size_t i = 0; i < sequence.size(); ++i) views.push_back(sequence.load(i));
  const perception::InsertStats stats = builder.insertViews(views);
  // Depth returns that became rays (hits, and returns beyond max_range that only clear space).
  const size_t inserted = stats.depth.hits + stats.depth.beyond_max_range;
  if (stats.depth.out_of_map > 0) {
    std::cerr << "aonav map: warning: " << stats.depth.out_of_map << " of " << stats.depth.pixels
              << " depth pixels of " << options.frames << " fell outside the map's addressable volume and were dropped\n";
  }
  // An empty map "proves" nothing: every point would be unknown. Refuse rather than write it.
  if (stats.occupied_updates + stats.free_updates == 0) {
    throw InvalidArgument("--frames " + shortPrefix(options.frames) + ": nothing was inserted into the map (" +
                          std::to_string(sequence.size()) + " frames, " + std::to_string(stats.depth.pixels) +
                          " pixels, " + std::to_string(inserted) + " points inserted, " +
                          std::to_string(stats.depth.out_of_map) + " outside the map); " + options.out +
                          " not written");
  }
  perception::writeOcTree(builder.tree(), options.out);
  nlohmann::json out = toJson(stats);
  out["points_inserted"] = inserted;
  out["frames"] = sequence.size();
  out["out"] = options.out;
  out["leaves"] = builder.tree().getNumLeafNodes();
  out["resolution"] = builder.tree().getResolution();
  std::cout << dumpAnswer(out) << "\n";
  return 0;
}

namespace {
std::shared_ptr<const octomap::OcTree> loadMap(const std::string& file) {
  return perception::readOcTree(file);
}

// The options as the validator takes them: floor check and the cameras' viewpoint.
CheckOptions withViewpoint(const CheckOptions& given) {
  CheckOptions o = given;
  o.validator.floor_check = !given.no_floor_check;
  if (!given.viewpoint.empty()) {
    const AgentPose v = parseAgentPose(given.viewpoint, "--viewpoint");
    o.validator.viewpoint = planning::Viewpoint{v.p_WB, v.yaw};
  }
  o.validator.validate();
  return o;
}

// check and repair prove a path, not the motion that follows it: say so in the answer.
nlohmann::json guardNote() {
  return {{"used", false},
          {"note", "this answer proves the path; the controller's real motion (15 deg turns, 0.25 m steps) is proven "
                   "by the execution guard: aonav actions --map MAP --path PATH --pose POSE --viewpoint POSE"}};
}

// A point the validator refuses to judge is an error in the path file: say which file.
planning::PathVerdict validateNamed(const planning::PathValidator& validator, const Path3& path,
                                    const std::string& file) {
  try {
    return validator.validate(path);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(file + ": " + e.what());
  }
}
}  // namespace

int runCheck(const CheckOptions& given) {
  const CheckOptions options = withViewpoint(given);
  const auto map = loadMap(options.map);
  const Path3 path = readPathFile(options.path);
  const planning::OctreePathValidator validator(map, options.validator);
  nlohmann::json out = toJson(validateNamed(validator, path, options.path));
  out["policy"] = policyJson(options.validator);
  out["guard"] = guardNote();
  std::cout << dumpAnswer(out) << "\n";
  return 0;
}

int runRepair(const CheckOptions& given) {
  const CheckOptions options = withViewpoint(given);
  const auto map = loadMap(options.map);
  const Path3 path = readPathFile(options.path);
  const planning::OctreePathValidator validator(map, options.validator);
  const planning::OmplPathRepairer repairer(validator, options.repair);
  const planning::PathVerdict verdict = validateNamed(validator, path, options.path);
  nlohmann::json out = toJson(repairer.repair(path, verdict));
  out["input_verdict"] = toJson(verdict);
  out["policy"] = policyJson(options.validator);
  out["guard"] = guardNote();
  std::cout << dumpAnswer(out) << "\n";
  return 0;
}

int runActions(const ActionsOptions& options) {
  const Path3 path = readPathFile(options.path);
  const AgentPose pose = parseAgentPose(options.pose, "--pose");
  const control::RotateThenForwardController controller(options.controller);
  control::ControlPlan plan;
  try {
    plan = controller.plan(path, pose);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(options.path + " (with --pose \"" + shortPrefix(options.pose) + "\"): " + e.what());
  }
  nlohmann::json out = toJson(plan);
  if (plan.poses.empty()) out["final_pose"] = {pose.p_WB.x(), pose.p_WB.y(), pose.p_WB.z(), pose.yaw};
  out["mode"] = control::toString(options.controller.mode);
  if (options.guard.map.empty()) {
    // The guard's options mean nothing without its map: refuse them rather than ignore them.
    if (!options.guard.viewpoint.empty() || options.guard_padding != 0.0) {
      throw InvalidArgument(std::string(!options.guard.viewpoint.empty() ? "--viewpoint" : "--guard-padding") +
                            " needs --map (the execution guard's map)");
    }
    out["guard"] = {{"used", false},
                    {"note", "no --map: the actions are not proven safe (the controller's real motion is checked "
                             "against a map only with --map)"}};
    std::cout << dumpAnswer(out) << "\n";
    return 0;
  }
  const CheckOptions checked = withViewpoint(options.guard);
  const auto map = loadMap(checked.map);
  const planning::OctreePathValidator validator(map, checked.validator);
  try {
    (void)validator.floorHeight(pose.p_WB);  // a pose the map cannot judge is bad input, not a verdict
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("--pose \"" + shortPrefix(options.pose) + "\" with --map " + checked.map + ": " + e.what());
  }
  planning::GuardParams gp;
  gp.forward_step = options.controller.forward_step;
  gp.turn_angle = options.controller.turn_angle;
  gp.padding = options.guard_padding;
  const planning::ExecutionGuard guard(validator, gp);
  const planning::GuardResult guarded = guard.guard(pose, plan.actions);
  // What is handed out is the proven prefix only.
  control::ControlPlan proven;
  proven.actions = guarded.actions;
  proven.poses = guarded.poses;
  proven.truncated = plan.truncated;
  proven.end_distance = (path.back() - (proven.poses.empty() ? pose : proven.poses.back()).p_WB).head<2>().norm();
  nlohmann::json answer = toJson(proven);
  if (proven.poses.empty()) answer["final_pose"] = {pose.p_WB.x(), pose.p_WB.y(), pose.p_WB.z(), pose.yaw};
  answer["mode"] = out["mode"];
  nlohmann::json stop = nullptr;
  if (guarded.stop) {
    stop = {{"index", *guarded.stop_index},
            {"action", control::toString(guarded.stop->action)},
            {"from", {guarded.stop->from.p_WB.x(), guarded.stop->from.p_WB.y(), guarded.stop->from.p_WB.z(),
                      guarded.stop->from.yaw}},
            {"status", planning::toString(guarded.stop->status)},
            {"first_hit", guarded.stop->first_hit ? toJson(*guarded.stop->first_hit) : nlohmann::json()}};
  }
  answer["guard"] = {{"used", true},
                     {"map", checked.map},
                     {"planned_actions", plan.actions.size()},
                     {"guarded_steps", guarded.checked},
                     {"proven_actions", guarded.actions.size()},
                     {"stopped", guarded.stop.has_value()},
                     {"stop", stop},
                     {"padding_m", std::min(1.0, checked.validator.robot.padding + gp.padding) -
                                       checked.validator.robot.padding},
                     {"checks", "each FORWARD: the robot's swept footprint from the pose it really reaches (the "
                                "controller's quantised poses, feet on the observed floor); each TURN: the robot "
                                "standing in place; the first action not proven and every later one are dropped"}};
  answer["policy"] = policyJson(checked.validator);
  std::cout << dumpAnswer(answer) << "\n";
  return 0;
}

}  // namespace aonav::apps
