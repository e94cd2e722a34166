// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "aonav/common/subvoxel_evidence.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"

namespace aonav::perception::internal {

// The endpoints of one merged update, gathered from views or a cloud.
struct Endpoints {
  std::vector<octomap::OcTreeKey> hit_keys;  // endpoint voxels within range (repeats allowed)
  // With evidence: the box of each hit_keys entry's returns, grown.
  std::vector<SubVoxelEvidence::Box> hit_boxes;
  // Scratch: with evidence, one view's returns (W; NaN where there is none).
  std::vector<Eigen::Vector3f> points;
  std::vector<octomap::OcTreeKey> far_keys;  // raw voxels of returns beyond range (repeats allowed)
  std::vector<Eigen::Vector3d> no_return;    // already clipped ends of no-return rays
  DepthStats stats;
  std::vector<double> column;  // scratch: per-column pixel offsets of one view
};

// The first stage of a merged update: the returns of depth views or of a point cloud, each
// converted to its voxel's key as OctoMap does and sorted into hits within range, returns beyond
// range and no-return rays (with evidence, each hit with the box of the surface it stands for).
// Const, with no scratch of its own: views are independent, so several threads gather at once.
class ReturnGatherer {
 public:
  // `boxes`: keep each hit's sub-voxel evidence box (Endpoints::hit_boxes).
  ReturnGatherer(const OccupancyMapParams& params, const octomap::OcTree& tree, bool boxes)
      : params_(params), tree_(tree), boxes_(boxes) {}

  // Gathers one view's endpoints into `out` (appended, with `out.stats`).
  // Each return is computed exactly as `X_WC * camera.unproject(u, v, d)` (the cloud a caller would
  // hand to OctoMap), converted to a key as OctoMap's coordToKeyChecked does (inlined here), and
  // a return in the same voxel as the previous one in its row is recorded once.
  void gatherView(const DepthView& view, const Eigen::Vector3d& origin, Endpoints& out) const;
  // Gathers a point cloud's endpoints (W) seen from `origin` into `out`.
  void gatherCloud(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& origin,
                   Endpoints& out) const;

 private:
  // gatherView with or without boxes: the loop without them carries none of their code.
  template <bool kBoxes>
  void gatherReturns(const DepthView& view, const Eigen::Vector3d& origin, Endpoints& out) const;

  const OccupancyMapParams& params_;
  const octomap::OcTree& tree_;
  bool boxes_;
};

}  // namespace aonav::perception::internal
