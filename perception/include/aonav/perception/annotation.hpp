// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/common/image.hpp"
#include "aonav/perception/markers.hpp"

namespace aonav::perception {

/// Draws numbered markers (filled discs with their id, sized to stay legible at the model's input
/// size) on a copy of `rgb`. Marker 0 (the foot point) is not drawn.
RgbImage drawMarkers(const RgbImage& rgb, const ViewMarkers& markers);

/// One candidate path to draw for the PathAgent.
struct CandidateDrawing {
  int id = 0;                          ///< candidate number shown to the model
  std::vector<Eigen::Vector2d> pixels; ///< the path's pixels on this view
};

/// Draws every candidate path with its id on a copy of `rgb` (distinct colours, id at the end).
RgbImage drawCandidates(const RgbImage& rgb, const std::vector<CandidateDrawing>& candidates);

/// Encodes an RGB image as PNG bytes (for LLM requests). @throws InvalidArgument on failure.
std::string encodePng(const RgbImage& rgb);
/// Writes an RGB image as a PNG file. @throws InvalidArgument naming the file.
void writeRgbPng(const RgbImage& rgb, const std::string& filename);

}  // namespace aonav::perception
