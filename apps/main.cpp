// SPDX-License-Identifier: Apache-2.0
// aonav: the command-line front end. Thin: parses options, calls the libraries, prints JSON.
#include <iostream>

#include <CLI/CLI.hpp>

#include "aonav/common/errors.hpp"
#include "commands.hpp"

namespace {

using aonav::apps::CheckOptions;

void addRobotOptions(CLI::App& cmd, CheckOptions& o) {
  auto& robot = o.validator.robot;
  cmd.add_option("--map", o.map, "OctoMap file (.bt or .ot), z up")->required();
  cmd.add_option("--path", o.path, "PATH.json: {\"points\": [[x, y, z], ...]} foot points")
      ->required();
  cmd.add_option("--radius", robot.radius, "robot radius (m)")->capture_default_str();
  cmd.add_option("--height", robot.height, "robot height (m)")->capture_default_str();
  cmd.add_option("--clearance", robot.ground_clearance,
                 "checked volume starts this far above the foot point (m)")
      ->capture_default_str();
  cmd.add_option("--padding", robot.padding, "safety margin on radius and height (m)")
      ->capture_default_str();
  cmd.add_option_function<std::string>(
         "--unknown",
         [&o](const std::string& v) { o.validator.unknown = aonav::planning::parseUnknownSpace(v); },
         "unknown space is free|occupied (default free)");
  cmd.add_option("--max-floor-deviation", o.validator.max_floor_deviation,
                 "points further than this above/below the first point are unsupported (m)")
      ->capture_default_str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "aonav: a navigation executive that proves LLM-proposed paths safe before the robot "
      "moves (OctoMap + FCL swept checks + OMPL repair + rotate-then-forward control).\n"
      "Run 'aonav demo' for the built-in example."};
  app.require_subcommand(1);

  aonav::apps::MapOptions map_options;
  auto* map = app.add_subcommand("map", "build an OctoMap from a 3DMatch/7-Scenes frame folder");
  map->add_option("--frames", map_options.frames,
                  "folder with camera-intrinsics.txt and seq-*/frame-*.depth.png + .pose.txt")
      ->required();
  map->add_option("--resolution", map_options.map.resolution, "voxel size (m)")
      ->capture_default_str();
  map->add_option("--max-range", map_options.map.max_range,
                  "sensor range (m); beyond it rays only clear free space")
      ->capture_default_str();
  map->add_option("--min-range", map_options.map.min_range, "closer returns are ignored (m)")
      ->capture_default_str();
  map->add_option("--depth-scale", map_options.depth_scale, "metres per depth PNG unit")
      ->capture_default_str();
  map->add_option("--threads", map_options.map.threads, "ray traversal threads")
      ->capture_default_str();
  map->add_option("--out", map_options.out, "output map (.bt or .ot)")->required();

  CheckOptions check_options;
  auto* check = app.add_subcommand(
      "check", "validate a path: per-segment free|collision|unknown|unsupported (JSON on stdout)");
  addRobotOptions(*check, check_options);

  CheckOptions repair_options;
  auto* repair = app.add_subcommand(
      "repair", "repair the failing segments of a path with OMPL, keeping the rest (JSON)");
  addRobotOptions(*repair, repair_options);
  repair->add_option("--time-budget", repair_options.repair.time_budget,
                     "planning time per failing span (s)")
      ->capture_default_str();
  repair->add_option_function<std::string>(
      "--on-failure",
      [&repair_options](const std::string& v) {
        repair_options.repair.on_failure = aonav::planning::parseRepairFailurePolicy(v);
      },
      "truncate (keep up to the last safe point, default) | reject (return the input)");

  aonav::apps::ActionsOptions actions_options;
  auto* actions = app.add_subcommand(
      "actions", "convert a path into VLN-CE actions (TURN_LEFT/TURN_RIGHT 15 deg, FORWARD 0.25 m)");
  actions->add_option("--path", actions_options.path, "PATH.json")->required();
  actions->add_option("--pose", actions_options.pose, "current pose \"x y z yaw\" (m, rad)")
      ->required();
  actions->add_option_function<std::string>(
      "--mode",
      [&actions_options](const std::string& v) {
        actions_options.controller.mode = aonav::control::parseControllerMode(v);
      },
      "reached_pose (default: re-aim from the pose actions really reach) | etpnav");
  actions->add_flag("--stop", actions_options.controller.stop_at_end, "append STOP at the end");

  aonav::apps::DemoOptions demo_options;
  auto* demo = app.add_subcommand(
      "demo", "built-in example: generated room -> 4 depth views -> OctoMap -> check -> repair -> "
              "actions, with a top-down PNG");
  demo->add_option("--out", demo_options.out, "output folder")->capture_default_str();
  demo->add_option("--seed", demo_options.seed, "room layout seed")->capture_default_str();
  demo->add_option("--view-size", demo_options.view_size, "view width and height (px)")
      ->capture_default_str()
      ->check(CLI::Range(32, 2048));

  aonav::apps::BenchOptions bench_options;
  bench_options.repeats = 5;
  auto* bench = app.add_subcommand(
      "bench", "measure map update, swept checks and repair against their anchors (table + JSON)");
  bench->add_option("--seed", bench_options.seed, "scene seed")->capture_default_str();
  bench->add_option("--repeats", bench_options.repeats, "repeats of the map measurement")
      ->capture_default_str()
      ->check(CLI::Range(1, 50));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "aonav: " << e.what() << "\n(see aonav --help)\n";
    return 2;
  } catch (const aonav::InvalidArgument& e) {
    std::cerr << "aonav: " << e.what() << "\n";
    return 2;
  }

  try {
    if (*map) return aonav::apps::runMap(map_options);
    if (*check) return aonav::apps::runCheck(check_options);
    if (*repair) return aonav::apps::runRepair(repair_options);
    if (*actions) return aonav::apps::runActions(actions_options);
    if (*demo) return aonav::apps::runDemo(demo_options);
    if (*bench) return aonav::apps::runBench(bench_options);
  } catch (const aonav::InvalidArgument& e) {
    std::cerr << "aonav: " << e.what() << "\n";
    return 2;
  }
  return 2;
}
