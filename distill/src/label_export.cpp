// SPDX-License-Identifier: Apache-2.0
#include "aonav/distill/label_export.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "aonav/common/output_paths.hpp"
#include "aonav/common/text.hpp"
#include "aonav/distill/label_check.hpp"
#include "aonav/distill/label_records.hpp"
#include "aonav/sim/waypoint_labels.hpp"

namespace aonav::distill {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::vector<sim::PolarPoint> polarOf(const json& record, const char* which) {
  std::vector<sim::PolarPoint> out;
  for (const json& w : record["waypoints"]) {
    const json& p = w.value(which, json());
    if (p.is_object()) out.push_back({p["angle"].get<double>(), p["distance"].get<double>()});
  }
  return out;
}

}  // namespace

void writeViews(const sim::Scene& scene, const sim::SimParams& params, const AgentPose& pose,
                const std::string& stem) {
  const int side = params.view_size;
  const size_t pixels = static_cast<size_t>(side) * static_cast<size_t>(side);
  std::vector<std::uint8_t> rgb(12 * pixels * 3);
  std::vector<float> depth(12 * pixels);
  for (int turn = 0; turn < 3; ++turn) {
    AgentPose turned = pose;
    turned.yaw = pose.yaw - turn * kPi / 6;
    const Observation obs = sim::renderObservation(scene, turned, params);
    for (const ObservationView& v : obs.views) {
      // front 0, right 90, back 180, left 270 degrees clockwise, plus the turn.
      const int clockwise = v.direction == ViewDirection::kFront   ? 0
                            : v.direction == ViewDirection::kRight ? 3
                            : v.direction == ViewDirection::kBack  ? 6
                                                                   : 9;
      const size_t k = static_cast<size_t>(clockwise + turn);
      std::copy(v.rgb.data.begin(), v.rgb.data.end(),
                rgb.begin() + static_cast<std::ptrdiff_t>(k * pixels * 3));
      for (size_t i = 0; i < pixels; ++i) {
        const float d = v.depth.data[i];
        depth[k * pixels + i] = std::isfinite(d) ? d : 0.0F;  // 0 = no surface, as in the PNG depth
      }
    }
  }
  const size_t s = static_cast<size_t>(side);
  sim::writeNpy(stem + ".rgb.npy", rgb, {12, s, s, 3});
  sim::writeNpy(stem + ".depth.npy", depth, {12, s, s, 1});
}

void exportScene(const std::map<std::string, json>& records, const sim::Scene& scene,
                 const std::string& scene_rel, const sim::SimParams& sim_params, int views,
                 const fs::path& dir, ExportRows& rows, std::ostream& log) {
  const fs::path view_dir = scene_rel.empty() ? dir / "views" : dir / "views" / scene_rel;
  if (views > 0) createFolders(view_dir.string());
  size_t done = 0;
  for (const auto& [id, r] : records) {
    const AgentPose pose = poseFrom(r["pose"], "location " + id);
    const auto probe = sim::forwardProbe(scene.navmesh(), pose);
    const sim::WaypointHeatmap s = sim::buildHeatmap(polarOf(r, "safe"), probe);
    const sim::WaypointHeatmap w = sim::buildHeatmap(polarOf(r, "raw"), probe);
    rows.safe.insert(rows.safe.end(), s.target.begin(), s.target.end());
    rows.raw.insert(rows.raw.end(), w.target.begin(), w.target.end());
    rows.obstacle.insert(rows.obstacle.end(), s.obstacle.begin(), s.obstacle.end());
    json entry = {{"row", rows.index.size()},
                  {"location_id", id},
                  {"scene", r["scene"]},
                  {"pose", r["pose"]},
                  {"safe_waypoints", s.used.size()},
                  {"raw_waypoints", w.used.size()},
                  {"keep", s.dropped.empty()},
                  {"dropped", s.dropped},
                  {"raw_dropped", w.dropped}};
    rows.kept += s.dropped.empty();
    if (views > 0) {
      const std::string stem =
          (fs::path("views") / scene_rel / id).lexically_normal().generic_string();
      writeViews(scene, sim_params, pose, pathUnder(dir.string(), stem));
      entry["rgb"] = stem + ".rgb.npy";
      entry["depth"] = stem + ".depth.npy";
    }
    rows.index.push_back(std::move(entry));
    rows.reference += json{{"location_id", id},
                           {"scene", r["scene"]},
                           {"pose", r["pose"]},
                           {"waypoints", r["reference"]}}
                          .dump() +
                      "\n";
    if (++done % 100 == 0) {
      log << "aonav pseudolabels: exported " << done << "/" << records.size() << " locations"
          << (scene_rel.empty() ? std::string() : " of " + scene_rel) << "\n";
    }
  }
}

json writeExport(const ExportRows& rows, const fs::path& dir, int views, double seconds) {
  createFolders(dir.string());
  const size_t n = rows.index.size();
  const std::vector<size_t> shape = {n, static_cast<size_t>(sim::kLabelAngles),
                                     static_cast<size_t>(sim::kLabelDistances)};
  sim::writeNpy((dir / "heatmaps_safe.npy").string(), rows.safe, shape);
  sim::writeNpy((dir / "heatmaps_raw.npy").string(), rows.raw, shape);
  sim::writeNpy((dir / "obstacle.npy").string(), rows.obstacle, shape);
  writeTextFileAtomic((dir / "reference.jsonl").string(), rows.reference);
  const json doc = {{"angles", sim::kLabelAngles},
                    {"distances", sim::kLabelDistances},
                    {"distance_bin_m", sim::kLabelBin},
                    {"first_bin_starts_m", sim::kLabelBin},
                    {"peak", sim::kLabelPeak},
                    {"angle", "clockwise from the agent's heading; bin k = 3k degrees (nearest)"},
                    {"targets", "heatmaps_safe.npy"},
                    {"raw_targets", "heatmaps_raw.npy"},
                    {"obstacle", "obstacle.npy"},
                    {"safe_labels", labelGuarantee()},
                    {"views", views},
                    {"view_order", "image k looks 30 k degrees clockwise from the heading"},
                    {"locations", rows.index}};
  writeTextFileAtomic((dir / "index.json").string(), doc.dump(1) + "\n");
  return {{"folder", dir.string()},
          {"locations", n},
          {"kept", rows.kept},
          {"views", views},
          {"seconds", seconds}};
}

}  // namespace aonav::distill
