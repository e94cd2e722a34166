// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "grid_box.hpp"

namespace aonav::perception::internal {

// The rays of one merged update walked in key space (Amanatides & Woo 1987, with the arithmetic
// of OctoMap's computeRayKeys), marking the voxels they pass free in the update's scratch grid, on
// several threads, each into its own mark grid merged afterwards. Keeps those mark grids between
// updates.
class RayTraversal {
 public:
  explicit RayTraversal(const octomap::OcTree& tree) : tree_(tree) {}

  // Sets kFree in `grid` (laid out as `box`) for every voxel a ray from `origin` to one of `ends`
  // passes, its origin voxel included, its end voxel excluded, on at most `max_threads` threads.
  void markAll(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& ends,
               const GridBox& box, int max_threads, std::vector<uint8_t>& grid);

 private:
  const octomap::OcTree& tree_;
  std::vector<std::vector<uint8_t>> thread_marks_;
};

}  // namespace aonav::perception::internal
