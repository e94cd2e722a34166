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

/// A mark drawn at each point of an overlay (in its colour, with a white outline so that it shows
/// on a line of its own colour): an octagon (a STOP), a hollow square (an end without STOP), a
/// diamond (a mesh contact), a ring (a robot that did not move, around its start).
enum class Glyph { kNone, kOctagon, kSquare, kDiamond, kRing };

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
  /// When not kNone, this glyph is drawn at each point (the points are then not joined) and in the
  /// legend's sample; an overlay without points and with a label is a legend entry only.
  Glyph glyph = Glyph::kNone;
  double glyph_radius = 7.0;  ///< px: half the glyph's width (a ring's radius)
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
  /// Free voxels outside this region of W's xy plane (m) are not drawn (they stay grey): space that
  /// rays crossed after leaving the scene through a window or a hole in the scan. Unset: all.
  std::optional<Eigen::AlignedBox2d> free_bounds;
  /// Holes in the drawn obstacles up to this width (m) are filled (a morphological closing of the
  /// occupied mask), for display: on furniture tops the cameras' ray grid beats against the voxel
  /// grid and leaves single unobserved or free voxels (moire). 0: none. Range [0, 1].
  double fill_holes_m = 0.0;
};

/// The region of W's xy plane (m) of the occupied leaves that overlap `options`' slice (the
/// scene's surfaces the cameras saw, the floor layer left out); nullopt when there is none.
std::optional<Eigen::AlignedBox2d> occupiedExtent(const octomap::OcTree& tree, const TopDownOptions& options);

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
