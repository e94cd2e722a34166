// SPDX-License-Identifier: Apache-2.0
#include "commands.hpp"

#include <cmath>
#include <iostream>
#include <sstream>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/path_io.hpp"
#include "aonav/common/text.hpp"
#include "aonav/perception/frame_sequence.hpp"
#include "aonav/perception/map_io.hpp"
#include "json_output.hpp"

namespace aonav::apps {

int runMap(const MapOptions& options) {
  const perception::FrameSequence sequence(options.frames, options.depth_scale);
  perception::OccupancyMapBuilder builder(options.map);
  std::vector<perception::DepthView> views;
  views.reserve(sequence.size());
  for (size_t i = 0; i < sequence.size(); ++i) views.push_back(sequence.load(i));
  const perception::InsertStats stats = builder.insertViews(views);
  perception::writeOcTree(builder.tree(), options.out);
  nlohmann::json out = toJson(stats);
  out["frames"] = sequence.size();
  out["out"] = options.out;
  out["leaves"] = builder.tree().getNumLeafNodes();
  out["resolution"] = builder.tree().getResolution();
  std::cout << out.dump(2) << "\n";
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
    const std::vector<double> v = parseNumbers(given.viewpoint, "--viewpoint \"x y z yaw\"", 4);
    for (double x : v) requireParam(std::isfinite(x), "--viewpoint", given.viewpoint, "must be finite");
    o.validator.viewpoint = planning::Viewpoint{Eigen::Vector3d(v[0], v[1], v[2]), v[3]};
  }
  o.validator.validate();
  return o;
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
  std::cout << out.dump(2) << "\n";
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
  std::cout << out.dump(2) << "\n";
  return 0;
}

int runActions(const ActionsOptions& options) {
  const Path3 path = readPathFile(options.path);
  const std::vector<double> p = parseNumbers(options.pose, "--pose \"x y z yaw\"", 4);
  AgentPose pose;
  pose.p_WB = Eigen::Vector3d(p[0], p[1], p[2]);
  pose.yaw = p[3];
  const control::RotateThenForwardController controller(options.controller);
  nlohmann::json out = toJson(controller.plan(path, pose));
  out["mode"] = control::toString(options.controller.mode);
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace aonav::apps
