// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aonav/common/frames.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::perception {

/// How an overlay's line is stroked: solid, dashed (dashes of 4 line widths) or dotted.
enum class LineStyle { kSolid, kDashed, kDotted };

/// A polyline drawn over the map picture.
struct Overlay {
  Path3 points;                          ///< in W (m); only x and y are drawn
  std::array<std::uint8_t, 3> rgb{255, 0, 0};
  int thickness = 2;                     ///< px; 0 draws only an X at each point
  bool mark_vertices = true;
  std::string label;                     ///< legend text, empty for none
  LineStyle style = LineStyle::kSolid;
  /// When > 0 (m), a circle of this radius is drawn around each point in the line style (a goal's
  /// success radius); the points are then not joined.
  double circle_radius = 0.0;
};

struct TopDownOptions {
  double z_min = 0.1;           ///< slice bottom (m above floor_z): voxels overlapping the slice are drawn
  double z_max = 1.5;           ///< slice top (m above floor_z)
  /// The floor's height (m, W). The slice is [floor_z + z_min, floor_z + z_max]: with z_min above
  /// a voxel, the floor layer the map holds (for the validator's floor check) is not drawn.
  double floor_z = 0.0;
  double pixels_per_metre = 80; ///< scale
  double margin = 0.5;          ///< around the map's known extent and the overlays (m), when no extent is given
  /// The region of W's xy plane drawn (m), e.g. one crop for every picture of a scene; unset: the
  /// map's known extent and the overlays, plus margin.
  std::optional<Eigen::AlignedBox2d> extent;
  std::string title;            ///< drawn above the map, wrapped over as many lines as it needs
};

/// Writes a top-down PNG of an OctoMap slice: occupied voxels dark, free light, unknown grey,
/// with overlays (drawn in order: put the thickest first so that thinner ones stay visible on top),
/// a 1 m grid, a 1 m scale bar, and the title and a legend in a band above the map.
/// @throws InvalidArgument naming the field for bad options, or the file when it cannot be written.
void writeTopDownPng(const octomap::OcTree& tree, const TopDownOptions& options,
                     const std::vector<Overlay>& overlays, const std::string& filename);

/// The same picture as SVG (the map's occupied and free regions as vector outlines at the same
/// pixel scale, overlays as polylines with their line styles, text as text), written atomically.
/// @throws InvalidArgument as writeTopDownPng.
void writeTopDownSvg(const octomap::OcTree& tree, const TopDownOptions& options,
                     const std::vector<Overlay>& overlays, const std::string& filename);

}  // namespace aonav::perception
