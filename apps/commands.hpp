// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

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
};

struct DemoOptions {
  std::string out = "aonav-demo";
  unsigned seed = 7;
  int view_size = 512;
};

struct BenchOptions {
  unsigned seed = 7;
  int repeats = 3;
};

// Each prints its result to stdout and returns the process exit code; bad input throws
// InvalidArgument, which main() reports on stderr with exit code 2.
int runMap(const MapOptions& options);
int runCheck(const CheckOptions& options);
int runRepair(const CheckOptions& options);
int runActions(const ActionsOptions& options);
int runDemo(const DemoOptions& options);
int runBench(const BenchOptions& options);

}  // namespace aonav::apps
