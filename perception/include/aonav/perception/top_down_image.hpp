// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::perception {

/// A polyline drawn over the map picture.
struct Overlay {
  Path3 points;                          ///< in W (m); only x and y are drawn
  std::array<std::uint8_t, 3> rgb{255, 0, 0};
  int thickness = 2;                     ///< px; 0 draws only an X at each point
  bool mark_vertices = true;
  std::string label;                     ///< legend text, empty for none
};

struct TopDownOptions {
  double z_min = 0.1;           ///< slice bottom (m): voxels overlapping [z_min, z_max] are drawn
  double z_max = 1.5;           ///< slice top (m)
  double pixels_per_metre = 80; ///< scale
  double margin = 0.5;          ///< around the map's known extent and the overlays (m)
  std::string title;            ///< drawn in the top-left corner
};

/// Writes a top-down PNG of an OctoMap slice: occupied voxels dark, free light, unknown grey,
/// with overlays (e.g. the raw path in red, the repaired one in green) and a 1 m scale bar.
/// @throws InvalidArgument naming the file when it cannot be written.
void writeTopDownPng(const octomap::OcTree& tree, const TopDownOptions& options,
                     const std::vector<Overlay>& overlays, const std::string& filename);

}  // namespace aonav::perception
