// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::distill {

/// The export's rows (ETPNav's waypoint predictor's training data), gathered scene by scene (each
/// scene is loaded once, for the forward probes and the views) and written once by writeExport.
/// Row r of every array is location `index[r]`.
struct ExportRows {
  std::vector<float> safe, raw;  ///< N x 120 x 12 target heatmaps (safe labels; raw proposals)
  std::vector<std::uint8_t>
      obstacle;  ///< N x 120 x 12: 1 where the forward probe hits the navmesh's edge
  nlohmann::json index =
      nlohmann::json::array();  ///< per row: location, pose, waypoint counts, keep
  std::string reference;        ///< reference.jsonl: the navmesh's reference waypoints per location
  std::size_t kept = 0;         ///< rows none of whose safe waypoints was dropped
};

/// Appends the records of one scene (readRecords' map) to `rows`. `scene_rel` is its path under
/// --scenes-dir ("" for --scene): with `views` 12 each location's 12 RGB-D views (writeViews) go to
/// DIR/views/SCENE_REL/ID.{rgb,depth}.npy, so that location ids of two scenes never share a file.
/// Progress every 100 locations on `log`. @throws InvalidArgument for a record without a pose.
void exportScene(const std::map<std::string, nlohmann::json>& records, const sim::Scene& scene,
                 const std::string& scene_rel, const sim::SimParams& sim_params, int views,
                 const std::filesystem::path& dir, ExportRows& rows, std::ostream& log);

/// Writes DIR/heatmaps_safe.npy and heatmaps_raw.npy (N x 120 x 12 float32), obstacle.npy
/// (N x 120 x 12 uint8), reference.jsonl and index.json (the layout, labelGuarantee() and every
/// row). Returns the answer's "export" object (folder, locations, kept, views, `seconds`).
nlohmann::json writeExport(const ExportRows& rows, const std::filesystem::path& dir, int views,
                           double seconds);

/// The 12 RGB-D views at 30 degree steps clockwise from the agent's heading (ETPNav's image k looks
/// along heading bin 10 k): three renders of the four views, turned by 0, -30 and -60 degrees,
/// written as STEM.rgb.npy (12 x S x S x 3 uint8) and STEM.depth.npy (12 x S x S x 1 float32, m,
/// 0 where no surface).
void writeViews(const sim::Scene& scene, const sim::SimParams& params, const AgentPose& pose,
                const std::string& stem);

}  // namespace aonav::distill
