// SPDX-License-Identifier: Apache-2.0
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <string>
#include <utility>

#include <octomap/OcTree.h>

#include "aonav/common/text.hpp"
#include "aonav/perception/map_io.hpp"
#include "aonav/perception/top_down_image.hpp"
#include "aonav/planning/execution_guard.hpp"
#include "commands.hpp"
#include "demo_scene.hpp"
#include "json_output.hpp"

namespace aonav::apps {

namespace {
// Ground truth from the scene's own boxes, independent of the map.
bool trulyCollides(const sim::BoxScene& scene, const Path3& path, const planning::RobotShape& r) {
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (scene.sweptCylinderCollides(path[i], path[i + 1], r.checkedRadius(), r.checkedBottom(),
                                    r.checkedTop())) {
      return true;
    }
  }
  return false;
}

// The core demo's picture: the raw proposal, its repair, the executed trajectory and the start over
// the map's slice 0.1-1.5 m above the floor; returns the PNG and SVG files written in `out`.
std::pair<std::string, std::string> writeDemoPicture(const octomap::OcTree& tree, const DemoScenario& scenario,
                                                     const Path3& repaired, const Path3& executed,
                                                     const std::string& out) {
  namespace fs = std::filesystem;
  perception::TopDownOptions picture;
  picture.title = "aonav demo --core: a proposed path over the table, its repair and the executed trajectory; OctoMap "
                  "slice 0.1-1.5 m above the floor (dark occupied, light free, grey unobserved)";
  std::vector<perception::Overlay> overlays;
  // Widest first, so that each thinner line stays visible where they overlap.
  overlays.push_back({repaired, {0, 158, 115}, 6, true, "repaired", perception::LineStyle::kSolid, 0.0});
  overlays.push_back({scenario.proposed, {213, 94, 0}, 3, true, "raw proposal", perception::LineStyle::kDashed, 0.0});
  overlays.push_back({executed, {0, 114, 178}, 1, false, "executed (ideal model)", perception::LineStyle::kSolid, 0.0});
  overlays.push_back({{scenario.agent.p_WB}, {0, 0, 0}, 4, true, "start", perception::LineStyle::kSolid, 0.0});
  picture.floor_z = scenario.agent.p_WB.z();
  const std::string png = (fs::path(out) / "topdown.png").string();
  const std::string svg = (fs::path(out) / "topdown.svg").string();
  perception::writeTopDownPng(tree, picture, overlays, png);
  perception::writeTopDownSvg(tree, picture, overlays, svg);
  return {png, svg};
}
}  // namespace

int runDemo(const DemoOptions& options) {
  namespace fs = std::filesystem;
  createFolders(options.out);
  const DemoScenario scenario = makeDemoScenario(options.seed);
  std::cerr << "aonav demo: the geometric safety core on a generated room (seed " << options.seed
            << ")\n\n";

  // The robot looked from where it came, then from where it stands: its own cameras never see the
  // floor within about 1.25 m of its feet, and a detour is planned only through observed space.
  auto views = renderDemoViews(scenario, scenario.approach, options.view_size);
  for (auto& v : renderDemoViews(scenario, options.view_size)) views.push_back(std::move(v));
  std::cerr << "1. observe   4 depth views " << options.view_size << "x" << options.view_size
            << ", HFOV 90 deg, camera " << scenario.camera_height << " m above the floor, from ("
            << std::setprecision(3) << scenario.approach.p_WB.x() << ", " << scenario.approach.p_WB.y()
            << ") where the robot came from, then from where it stands (" << scenario.agent.p_WB.x() << ", "
            << scenario.agent.p_WB.y() << ")\n";

  perception::OccupancyMapParams map_params;
  perception::OccupancyMapBuilder builder(map_params);
  const perception::InsertStats stats = builder.insertViews(views);
  const std::string map_file = (fs::path(options.out) / "map.bt").string();
  perception::writeOcTree(builder.tree(), map_file);
  std::cerr << "2. map       OctoMap " << map_params.resolution << " m: " << stats.rays
            << " rays, " << stats.occupied_updates << " occupied and " << stats.free_updates
            << " free voxels in " << std::fixed << std::setprecision(1) << stats.seconds * 1e3
            << " ms -> " << map_file << "\n";

  // The blind region of the four views just taken, from where the robot stands and faces.
  planning::ValidatorParams vp;
  vp.viewpoint = planning::Viewpoint{scenario.agent.p_WB, scenario.agent.yaw};
  vp.camera_height = scenario.camera_height;
  const planning::OctreePathValidator validator(builder.shared(), vp);
  const planning::PathVerdict verdict = validator.validate(scenario.proposed);
  std::cerr << "3. propose   " << scenario.proposed.size() << " foot points from the (offline) "
            << "proposer, " << std::setprecision(2) << pathLength(scenario.proposed) << " m\n";
  std::cerr << "4. validate  robot r=" << vp.robot.radius << " h=" << vp.robot.height
            << " clearance=" << vp.robot.ground_clearance << " in " << std::setprecision(2)
            << verdict.check_seconds * 1e3 << " ms\n";
  for (const auto& s : verdict.segments) {
    std::cerr << "              segment " << s.index << ": " << planning::toString(s.status);
    if (s.first_hit) {
      std::cerr << ", first blocked at (" << s.first_hit->x() << ", " << s.first_hit->y() << ")";
    }
    std::cerr << "\n";
  }

  const planning::OmplPathRepairer repairer(validator, planning::RepairParams{});
  const planning::RepairResult repaired = repairer.repair(scenario.proposed, verdict);
  std::cerr << "5. repair    " << planning::toString(repaired.status) << ": "
            << repaired.repaired_segments.size() << " segment(s) replaced, +"
            << repaired.added_length_m << " m, " << repaired.planning_ms << " ms planning";
  if (!repaired.message.empty()) std::cerr << " (" << repaired.message << ")";
  std::cerr << "\n";

  const control::RotateThenForwardController controller(control::ControllerParams{});
  const control::ControlPlan planned = controller.plan(repaired.points, scenario.agent);
  // What runs is what the execution guard proves: each FORWARD's sweep from the pose the controller
  // really reaches, each TURN in place (the same validator).
  const planning::ExecutionGuard guard(validator, planning::GuardParams{});
  const planning::GuardResult guarded = guard.guard(scenario.agent, planned.actions);
  control::ControlPlan plan = planned;
  plan.actions = guarded.actions;
  plan.poses = guarded.poses;
  std::cerr << "6. act       " << plan.actions.size() << " of " << planned.actions.size()
            << " actions proven by the execution guard";
  if (guarded.stop) {
    std::cerr << " (stopped before action " << *guarded.stop_index << ", " << control::toString(guarded.stop->action)
              << ": " << planning::toString(guarded.stop->status) << ")";
  }
  std::cerr << (plan.actions.empty() ? " (nothing to run)" : ":");
  for (size_t i = 0; i < plan.actions.size(); ++i) {
    if (i % 12 == 0) std::cerr << "\n              ";
    std::cerr << control::toString(plan.actions[i]) << " ";
  }
  std::cerr << "\n";

  const bool raw_collides = trulyCollides(scenario.scene, scenario.proposed, vp.robot);
  const bool repaired_collides = trulyCollides(scenario.scene, repaired.points, vp.robot);
  Path3 executed{scenario.agent.p_WB};
  for (const auto& p : plan.poses) executed.push_back(p.p_WB);
  const bool executed_collides = trulyCollides(scenario.scene, executed, vp.robot);
  std::cerr << "7. truth     against the scene's own geometry: raw path "
            << (raw_collides ? "COLLIDES" : "free") << ", repaired path "
            << (repaired_collides ? "COLLIDES" : "free") << ", executed trajectory "
            << (executed_collides ? "COLLIDES" : "free") << "\n";

  const auto [png, svg] = writeDemoPicture(builder.tree(), scenario, repaired.points, executed, options.out);

  nlohmann::json result = {{"verdict", toJson(verdict)},
                           {"repair", toJson(repaired)},
                           {"actions", toJson(plan)},
                           {"guard", {{"used", true},
                                      {"planned_actions", planned.actions.size()},
                                      {"proven_actions", guarded.actions.size()},
                                      {"guarded_steps", guarded.checked},
                                      {"stopped", guarded.stop.has_value()}}},
                           {"policy", policyJson(vp)},
                           {"map", toJson(stats)},
                           {"ground_truth",
                            {{"raw_collides", raw_collides},
                             {"repaired_collides", repaired_collides},
                             {"executed_collides", executed_collides}}}};
  const std::string json_file = (fs::path(options.out) / "result.json").string();
  writeTextFileAtomic(json_file, result.dump(2) + "\n");
  std::cerr << "\npicture: " << png << " and " << svg << "\nresult:  " << json_file << "\nmap:     " << map_file
            << " (open with octovis)\n";
  // The narrative above is on stderr; stdout holds the JSON answer.
  result["files"] = {{"picture_png", png}, {"picture_svg", svg}, {"result", json_file}, {"map", map_file}};
  std::cout << dumpAnswer(result) << "\n";
  return 0;
}

}  // namespace aonav::apps
