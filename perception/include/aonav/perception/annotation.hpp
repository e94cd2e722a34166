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

/// Marks the chosen candidate on a copy of a drawCandidates picture: a translucent yellow band
/// along its path (its own line stays visible), a ring at its end and "chosen: ID" in the top-left
/// corner. What the PathAgent saw is drawCandidates' picture; this one is for people.
RgbImage highlightChosen(const RgbImage& candidates_image, const CandidateDrawing& chosen);

/// Encodes an RGB image as PNG bytes (for LLM requests). @throws InvalidArgument on failure.
std::string encodePng(const RgbImage& rgb);
/// Writes an RGB image as a PNG file. @throws InvalidArgument naming the file.
void writeRgbPng(const RgbImage& rgb, const std::string& filename);

}  // namespace aonav::perception
