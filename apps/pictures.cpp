// SPDX-License-Identifier: Apache-2.0
#include "pictures.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "aonav/common/text.hpp"
#include "aonav/perception/annotation.hpp"

namespace aonav::apps {

namespace fs = std::filesystem;

namespace {
std::string metres(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}
}  // namespace

perception::Overlay armTrajectoryStyle(const std::string& arm) {
  perception::Overlay o;
  o.mark_vertices = false;
  o.label = arm + " trajectory";
  if (arm == "off") {
    o.rgb = {213, 94, 0};  // vermillion, wide solid
    o.thickness = 7;
  } else if (arm == "check") {
    o.rgb = {0, 114, 178};  // blue, dashed
    o.thickness = 4;
    o.style = perception::LineStyle::kDashed;
  } else {
    o.rgb = {0, 158, 115};  // bluish green, thin solid
    o.thickness = 2;
  }
  return o;
}

Eigen::AlignedBox2d sceneExtent(const std::vector<const executive::EpisodeOutcome*>& outcomes, double margin) {
  Eigen::AlignedBox2d box;
  for (const executive::EpisodeOutcome* o : outcomes) {
    for (const auto& p : o->trajectory.positions) box.extend(p.head<2>());
    for (const auto& p : o->episode.reference_path) box.extend(p.head<2>());
    box.extend(o->episode.start.p_WB.head<2>());
    for (const auto& g : o->episode.goals) {
      box.extend(g.position.head<2>() - Eigen::Vector2d::Constant(g.radius));
      box.extend(g.position.head<2>() + Eigen::Vector2d::Constant(g.radius));
    }
  }
  if (box.isEmpty()) box = Eigen::AlignedBox2d(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones());
  return Eigen::AlignedBox2d(box.min().array() - margin, box.max().array() + margin);
}

double scenePixelsPerMetre(const Eigen::AlignedBox2d& extent) {
  const double side = std::max(extent.sizes().x(), extent.sizes().y());
  return std::clamp(1200.0 / std::max(side, 1e-3), 20.0, 100.0);
}

std::vector<std::string> writeComparePictures(const std::vector<std::string>& arms,
                                              const std::map<std::string, std::vector<executive::EpisodeOutcome>>& outcomes,
                                              const std::string& folder) {
  std::vector<std::string> written;
  createFolders(folder);
  const fs::path dir(folder);
  // One crop and scale per scene, over every arm's episodes of it.
  std::map<std::string, std::vector<const executive::EpisodeOutcome*>> by_scene;
  for (const auto& [arm, list] : outcomes) {
    for (const auto& o : list) by_scene[o.episode.scene_id].push_back(&o);
  }
  std::map<std::string, Eigen::AlignedBox2d> extents;
  for (const auto& [scene, list] : by_scene) extents[scene] = sceneExtent(list, 1.0);
  // Widest first, so that the thinner arms are drawn on top.
  std::vector<std::string> order = arms;
  std::stable_sort(order.begin(), order.end(), [](const std::string& a, const std::string& b) {
    return armTrajectoryStyle(a).thickness > armTrajectoryStyle(b).thickness;
  });
  const auto last = outcomes.find(arms.back());
  if (last == outcomes.end()) return written;
  for (const executive::EpisodeOutcome& reference : last->second) {
    const sim::Episode& e = reference.episode;
    std::vector<perception::Overlay> overlays;
    perception::Overlay path;
    path.points = e.reference_path;
    path.rgb = {110, 110, 110};
    path.thickness = 3;
    path.mark_vertices = false;
    path.style = perception::LineStyle::kDotted;
    path.label = "reference path";
    overlays.push_back(path);
    std::vector<perception::Overlay> collisions;
    for (const auto& arm : order) {
      const auto it = outcomes.find(arm);
      if (it == outcomes.end()) continue;
      for (const auto& out : it->second) {
        if (out.episode.episode_id != e.episode_id) continue;
        perception::Overlay trajectory = armTrajectoryStyle(arm);
        trajectory.points = out.trajectory.positions;
        overlays.push_back(trajectory);
        if (!out.collision_positions.empty()) {
          perception::Overlay x;
          x.points = out.collision_positions;
          x.rgb = trajectory.rgb;
          x.thickness = 0;
          x.label = arm + " collisions (navmesh)";
          collisions.push_back(x);
        }
        if (out.first_choice_image) {
          const std::string file = (dir / ("episode_" + e.episode_id + "_" + arm + "_first_choice.png")).string();
          perception::writeRgbPng(*out.first_choice_image, file);
          written.push_back(file);
        }
      }
    }
    overlays.insert(overlays.end(), collisions.begin(), collisions.end());
    perception::Overlay start;
    start.points = {e.start.p_WB};
    start.rgb = {0, 0, 0};
    start.thickness = 4;
    start.label = "start";
    overlays.push_back(start);
    for (size_t g = 0; g < e.goals.size(); ++g) {
      perception::Overlay goal;
      goal.points = {e.goals[g].position};
      goal.rgb = {204, 121, 167};  // reddish purple
      goal.thickness = 2;
      goal.style = perception::LineStyle::kDashed;
      goal.circle_radius = e.goals[g].radius;
      goal.label = g == 0 ? "goal and its success radius (" + metres(e.goals[g].radius) + " m)" : "";
      overlays.push_back(goal);
    }
    perception::TopDownOptions picture;
    picture.title = "episode " + e.episode_id + " (" + e.scene_id + "): " + e.instruction +
                    "  [map: OctoMap of the " + arms.back() + " arm's run, 0.1-1.5 m above the start's floor; dark "
                    "occupied, light free, grey unobserved]";
    picture.extent = extents.at(e.scene_id);
    picture.pixels_per_metre = scenePixelsPerMetre(*picture.extent);
    // The floor under the start, where the robot stood (snapped to the navmesh).
    picture.floor_z = reference.trajectory.positions.empty() ? e.start.p_WB.z() : reference.trajectory.positions.front().z();
    if (!reference.map) continue;
    const std::string base = (dir / ("episode_" + e.episode_id)).string();
    perception::writeTopDownPng(*reference.map, picture, overlays, base + ".png");
    perception::writeTopDownSvg(*reference.map, picture, overlays, base + ".svg");
    written.push_back(base + ".png");
    written.push_back(base + ".svg");
  }
  return written;
}

}  // namespace aonav::apps
