// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/benchmarks/bench_driver.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::apps {

struct MapOptions {
  std::string frames;
  std::string out;
  perception::OccupancyMapParams map;
  double depth_scale = 0.001;
};

struct CheckOptions {
  std::string map;
  std::string path;
  planning::ValidatorParams validator;
  planning::RepairParams repair;
  bool no_floor_check = false;
  std::string viewpoint;  ///< "x y z yaw", or empty
};

struct ActionsOptions {
  std::string path;
  std::string pose;
  control::ControllerParams controller;
  CheckOptions guard;         ///< with guard.map set: the execution guard's map and validator
  double guard_padding = 0.0;
};

struct DemoOptions {
  std::string out = "aonav-demo";
  unsigned seed = 7;
  int view_size = 512;
};

/// `aonav bench`'s options are the driver's settings (aonav_binary is filled in by runBench).
using BenchOptions = benchmarks::BenchSettings;

/// Largest coordinate (m) and yaw (rad) magnitude a pose option accepts: 1000 km is beyond any
/// building; beyond it single-precision ray casting (Embree) and 0.25 m steps lose their meaning.
inline constexpr double kMaxOptionCoordinate = 1e6;
inline constexpr double kMaxOptionYaw = 1e6;

/// Parses a pose option "x y z yaw" (m, rad). @throws InvalidArgument naming `option` and the
/// value unless there are four finite numbers within kMaxOptionCoordinate / kMaxOptionYaw.
AgentPose parseAgentPose(const std::string& text, const std::string& option);

/// Refuses `directory` given to `option` when it exists and is not a folder, before any work.
/// @throws InvalidArgument naming the option and the path.
void requireOutputDirectory(const std::string& directory, const std::string& option);

/// Refuses `file` given to `option` unless its name ends in one of `extensions` (".png", any
/// case), it is not a folder, and the folder it goes in exists. @throws InvalidArgument naming
/// the option and the path.
void requireOutputFile(const std::string& file, const std::string& option, const std::vector<std::string>& extensions);

// Each prints its result to stdout and returns the process exit code; bad input throws
// InvalidArgument, which main() reports on stderr with exit code 2.
int runMap(const MapOptions& options);
int runCheck(const CheckOptions& options);
int runRepair(const CheckOptions& options);
int runActions(const ActionsOptions& options);
int runDemo(const DemoOptions& options);
int runBench(const BenchOptions& options);

}  // namespace aonav::apps
