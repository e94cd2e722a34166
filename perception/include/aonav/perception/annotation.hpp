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

/// A pixel rectangle: x, y its top-left corner (px), x right, y down.
struct PixelBox {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

/// Places a tag of size `sizes[i]` (px, width and height) near each `anchors[i]` (px) in a
/// `width` x `height` image, in order: the first of the positions around the anchor (above it,
/// below, right, left, the four diagonals, then the same again a step farther out, up to 8 steps
/// of half the tag's height), each moved inside the image, that overlaps no tag placed before; when
/// every one overlaps, the one overlapping the placed tags least. Every box lies inside the image
/// (a tag larger than it is cut to its size). @throws InvalidArgument when the sizes differ in
/// count from the anchors, a size is not positive, or the image is empty.
std::vector<PixelBox> layoutTags(const std::vector<Eigen::Vector2d>& anchors, const std::vector<Eigen::Vector2i>& sizes,
                                 int width, int height);

/// Draws every candidate path with its id on a copy of `rgb` (distinct colours; the id's tag at
/// the path's end, laid out by layoutTags so that tags stay inside the image and apart, with a thin
/// line back to the end when a tag had to move away from it).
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
