// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

namespace aonav::planning::internal {

// One piece of a sweep: foot points a and b and the vertical extent [z_lo, z_hi] in W.
struct SweepPiece {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
  double z_lo;
  double z_hi;
};

// True when test(part) holds for a part of the piece: long pieces are walked in parts of at most
// 0.5 m, so that the voxels a walk over a part's bounding box visits stay near the segment.
template <typename Test>
bool anyPartOf(const SweepPiece& piece, Test&& test) {
  const double length = (piece.b - piece.a).norm();
  const int parts = std::max(1, static_cast<int>(std::ceil(length / 0.5)));
  for (int i = 0; i < parts; ++i) {
    const Eigen::Vector2d p = piece.a + (piece.b - piece.a) * (static_cast<double>(i) / parts);
    const Eigen::Vector2d q = piece.a + (piece.b - piece.a) * (static_cast<double>(i + 1) / parts);
    if (test(SweepPiece{p, q, piece.z_lo, piece.z_hi})) return true;
  }
  return false;
}

}  // namespace aonav::planning::internal
