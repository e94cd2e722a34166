// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/comparison_pictures.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <octomap/OcTree.h>

#include "aonav/common/text.hpp"
#include "aonav/perception/annotation.hpp"

namespace aonav::evaluation {

namespace fs = std::filesystem;

namespace {

constexpr double kDefaultVoxel = 0.05;  // m: the grid a crop snaps to when no outcome has a map
constexpr std::array<std::uint8_t, 3> kLegendGrey{60, 60, 60};
constexpr int kFilledHoleVoxels = 2;  // obstacle holes up to this many voxels wide are drawn filled

std::string metres(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Glyph sizes follow the arm's line width, so that arms ending at one point draw concentric marks.
double glyphRadius(const std::string& arm) { return 4.0 + 0.75 * armTrajectoryStyle(arm).thickness; }
double ringRadius(const std::string& arm) { return 12.0 + 1.5 * armTrajectoryStyle(arm).thickness; }

perception::Overlay glyphOverlay(Path3 points, const std::array<std::uint8_t, 3>& rgb, perception::Glyph glyph,
                                 double radius, std::string label = "") {
  perception::Overlay o;
  o.points = std::move(points);
  o.rgb = rgb;
  o.glyph = glyph;
  o.glyph_radius = radius;
  o.mark_vertices = false;
  o.label = std::move(label);
  return o;
}

double voxelSizeOf(const std::vector<const EpisodeOutcome*>& outcomes) {
  for (const EpisodeOutcome* o : outcomes) {
    if (o->map) return o->map->getResolution();
  }
  return kDefaultVoxel;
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

perception::TopDownOptions sliceOf(const EpisodeOutcome& outcome) {
  perception::TopDownOptions slice;
  const auto& positions = outcome.trajectory.positions;
  slice.floor_z = positions.empty() ? outcome.episode.start.p_WB.z() : positions.front().z();
  return slice;
}

Eigen::AlignedBox2d sceneExtent(const std::vector<const EpisodeOutcome*>& outcomes, double margin) {
  Eigen::AlignedBox2d box;
  for (const EpisodeOutcome* o : outcomes) {
    if (o->map) {
      if (const auto observed = perception::occupiedExtent(*o->map, sliceOf(*o))) box.extend(*observed);
    }
    for (const auto& p : o->trajectory.positions) box.extend(p.head<2>());
    for (const auto& p : o->episode.reference_path) box.extend(p.head<2>());
    box.extend(o->episode.start.p_WB.head<2>());
    for (const auto& g : o->episode.goals) box.extend(g.position.head<2>());
  }
  if (box.isEmpty()) box = Eigen::AlignedBox2d(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones());
  // On the voxel grid (voxel edges lie at multiples of the resolution), so that with a whole
  // number of pixels per voxel every voxel edge falls on a pixel edge.
  const double voxel = voxelSizeOf(outcomes);
  constexpr double kSlack = 1e-6;  // voxels: a bound on the grid up to rounding stays where it is
  const Eigen::Vector2d lo = ((box.min().array() - margin) / voxel + kSlack).floor() * voxel;
  const Eigen::Vector2d hi = ((box.max().array() + margin) / voxel - kSlack).ceil() * voxel;
  return Eigen::AlignedBox2d(lo, hi);
}

double scenePixelsPerMetre(const Eigen::AlignedBox2d& extent, double voxel_size) {
  const double side = std::max(extent.sizes().x(), extent.sizes().y());
  const double s = std::clamp(1200.0 / std::max(side, 1e-3), 20.0, 100.0);
  if (!(voxel_size > 0.0)) return s;
  // Whole pixels per voxel, rounded down (the crop stays within about 1200 px), at least one
  // pixel, and back inside [20, 100] px/m by whole pixels.
  double per_voxel = std::max(1.0, std::floor(s * voxel_size + 1e-9));
  while (per_voxel / voxel_size < 20.0 - 1e-9) ++per_voxel;
  while (per_voxel > 1.0 && per_voxel / voxel_size > 100.0 + 1e-9) --per_voxel;
  return per_voxel / voxel_size;
}

std::string episodeTitle(const sim::Episode& episode, const std::string& map_arm) {
  // The scene by its file name: a dataset's absolute path says where it lies on one machine only.
  std::string scene = fs::path(episode.scene_id).filename().string();
  if (scene.empty()) scene = fs::path(episode.scene_id).parent_path().filename().string();
  if (scene.empty()) scene = episode.scene_id;
  // Say what the drawing does to the map: holes filled dark, free space past the scene left grey.
  return "episode " + episode.episode_id + " (" + scene + "): " + episode.instruction + "  [map: OctoMap of the " +
         map_arm + " arm's run, 0.1-1.5 m above the start's floor; dark occupied (gaps of up to " +
         std::to_string(kFilledHoleVoxels) +
         " voxels in obstacles filled), light free, grey unobserved or outside the obstacles' bounding box]";
}

bool didNotMove(const sim::Trajectory& trajectory) {
  const auto& p = trajectory.positions;
  return std::all_of(p.begin(), p.end(), [&](const Eigen::Vector3d& q) { return (q - p.front()).head<2>().norm() <= 0.05; });
}

std::vector<perception::Overlay> episodeOverlays(const sim::Episode& e, const std::vector<std::string>& order,
                                                 const std::map<std::string, const EpisodeOutcome*>& outcomes,
                                                 const Eigen::AlignedBox2d& extent) {
  using perception::Glyph;
  std::vector<perception::Overlay> overlays;
  perception::Overlay path;
  path.points = e.reference_path;
  path.rgb = {110, 110, 110};
  path.thickness = 3;
  path.mark_vertices = false;
  path.style = perception::LineStyle::kDotted;
  path.label = "reference path";
  overlays.push_back(path);
  std::vector<perception::Overlay> marks;  // drawn over every trajectory
  std::vector<perception::Overlay> rings;
  bool stopped = false, ended = false, touched = false;
  for (const auto& arm : order) {
    const auto it = outcomes.find(arm);
    if (it == outcomes.end() || it->second == nullptr) continue;
    const EpisodeOutcome& out = *it->second;
    perception::Overlay trajectory = armTrajectoryStyle(arm);
    trajectory.points = out.trajectory.positions;
    overlays.push_back(trajectory);
    if (!out.collision_positions.empty()) {
      perception::Overlay x;
      x.points = out.collision_positions;
      x.rgb = trajectory.rgb;
      x.thickness = 0;
      x.label = arm + " collisions (navmesh)";
      marks.push_back(x);
    }
    if (!out.judged.contact_positions.empty()) {
      marks.push_back(glyphOverlay(out.judged.contact_positions, trajectory.rgb, Glyph::kDiamond, glyphRadius(arm) - 1));
      touched = true;
    }
    if (!out.trajectory.positions.empty()) {
      const bool stop = out.trajectory.called_stop;
      marks.push_back(glyphOverlay({out.trajectory.positions.back()}, trajectory.rgb, stop ? Glyph::kOctagon : Glyph::kSquare,
                                   glyphRadius(arm)));
      (stop ? stopped : ended) = true;
    }
    if (didNotMove(out.trajectory)) {
      rings.push_back(glyphOverlay({e.start.p_WB}, trajectory.rgb, Glyph::kRing, ringRadius(arm),
                                   arm + " did not move (ring around the start)"));
    }
  }
  overlays.insert(overlays.end(), marks.begin(), marks.end());
  overlays.insert(overlays.end(), rings.begin(), rings.end());
  // One legend entry per glyph shown, in grey: each arm draws it in its own colour.
  if (stopped) overlays.push_back(glyphOverlay({}, kLegendGrey, Glyph::kOctagon, 7, "STOP (in the arm's colour)"));
  if (ended) overlays.push_back(glyphOverlay({}, kLegendGrey, Glyph::kSquare, 6, "end without STOP"));
  // The mesh judge records where the FORWARD ended (after.p_WB), not where it touched.
  if (touched) {
    overlays.push_back(glyphOverlay({}, kLegendGrey, Glyph::kDiamond, 6, "mesh contact (end of the FORWARD that touched)"));
  }
  perception::Overlay start;
  start.points = {e.start.p_WB};
  start.rgb = {0, 0, 0};
  start.thickness = 4;
  start.label = "start";
  overlays.push_back(start);
  for (size_t g = 0; g < e.goals.size(); ++g) {
    const Eigen::Vector2d centre = e.goals[g].position.head<2>();
    const Eigen::Vector2d reach = Eigen::Vector2d::Constant(e.goals[g].radius);
    const bool cut = !extent.contains(Eigen::AlignedBox2d(centre - reach, centre + reach));
    perception::Overlay goal;
    goal.points = {e.goals[g].position};
    goal.rgb = {204, 121, 167};  // reddish purple
    goal.thickness = 2;
    goal.style = perception::LineStyle::kDashed;
    goal.circle_radius = e.goals[g].radius;
    goal.label = g == 0 ? "goal and its success radius (" + metres(e.goals[g].radius) + " m" +
                              (cut ? ", cut at the picture's edge)" : ")")
                        : "";
    overlays.push_back(goal);
  }
  return overlays;
}

perception::TopDownOptions pictureOptions(const EpisodeOutcome& map_outcome, const std::string& map_arm,
                                          const Eigen::AlignedBox2d& extent) {
  perception::TopDownOptions picture = sliceOf(map_outcome);
  picture.title = episodeTitle(map_outcome.episode, map_arm);
  picture.extent = extent;
  const double voxel = map_outcome.map ? map_outcome.map->getResolution() : kDefaultVoxel;
  picture.pixels_per_metre = scenePixelsPerMetre(extent, voxel);
  if (map_outcome.map) picture.free_bounds = perception::occupiedExtent(*map_outcome.map, picture);
  picture.fill_holes_m = kFilledHoleVoxels * voxel;
  return picture;
}

std::vector<std::string> writeComparePictures(const std::vector<std::string>& arms,
                                              const std::map<std::string, std::vector<EpisodeOutcome>>& outcomes,
                                              const std::string& folder) {
  std::vector<std::string> written;
  createFolders(folder);
  const fs::path dir(folder);
  // One crop and scale per scene, over every arm's episodes of it.
  std::map<std::string, std::vector<const EpisodeOutcome*>> by_scene;
  for (const auto& [arm, list] : outcomes) {
    for (const auto& o : list) by_scene[o.episode.scene_id].push_back(&o);
  }
  std::map<std::string, Eigen::AlignedBox2d> extents;
  for (const auto& [scene, list] : by_scene) extents[scene] = sceneExtent(list, 0.5);
  // Widest first, so that the thinner arms are drawn on top.
  std::vector<std::string> order = arms;
  std::stable_sort(order.begin(), order.end(), [](const std::string& a, const std::string& b) {
    return armTrajectoryStyle(a).thickness > armTrajectoryStyle(b).thickness;
  });
  const auto last = outcomes.find(arms.back());
  if (last == outcomes.end()) return written;
  for (const EpisodeOutcome& reference : last->second) {
    const sim::Episode& e = reference.episode;
    std::map<std::string, const EpisodeOutcome*> of_episode;
    for (const auto& arm : order) {
      const auto it = outcomes.find(arm);
      if (it == outcomes.end()) continue;
      for (const auto& out : it->second) {
        if (out.episode.episode_id != e.episode_id) continue;
        of_episode[arm] = &out;
        if (out.first_choice_image) {
          const std::string file = (dir / ("episode_" + e.episode_id + "_" + arm + "_first_choice.png")).string();
          perception::writeRgbPng(*out.first_choice_image, file);
          written.push_back(file);
        }
      }
    }
    if (!reference.map) continue;
    const Eigen::AlignedBox2d& extent = extents.at(e.scene_id);
    const std::vector<perception::Overlay> overlays = episodeOverlays(e, order, of_episode, extent);
    const perception::TopDownOptions picture = pictureOptions(reference, arms.back(), extent);
    const std::string base = (dir / ("episode_" + e.episode_id)).string();
    perception::writeTopDownPng(*reference.map, picture, overlays, base + ".png");
    perception::writeTopDownSvg(*reference.map, picture, overlays, base + ".svg");
    written.push_back(base + ".png");
    written.push_back(base + ".svg");
  }
  return written;
}

}  // namespace aonav::evaluation
