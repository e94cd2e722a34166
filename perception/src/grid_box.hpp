// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include <octomap/OcTreeKey.h>

namespace aonav::perception::internal {

// What one merged map update has seen of a voxel of its scratch grid (GridBox), as bit flags.
constexpr uint8_t kFree = 1;
constexpr uint8_t kOccupied = 2;
constexpr uint8_t kClippedEnd = 4;  // de-duplicates no-return rays by their clipped end voxel

// A dense box of voxels in key space, row-major x fastest.
struct GridBox {
  std::array<int, 3> min{};
  std::array<int, 3> size{};
  size_t cells() const { return static_cast<size_t>(size[0]) * size[1] * size[2]; }
  size_t index(int kx, int ky, int kz) const {
    return (static_cast<size_t>(kz - min[2]) * size[1] + (ky - min[1])) * size[0] + (kx - min[0]);
  }
  size_t index(const octomap::OcTreeKey& k) const { return index(k[0], k[1], k[2]); }
};

}  // namespace aonav::perception::internal
