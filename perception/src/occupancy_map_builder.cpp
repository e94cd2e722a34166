// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/occupancy_map_builder.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "brick_tree_update.hpp"
#include "grid_box.hpp"
#include "ray_traversal.hpp"
#include "return_gathering.hpp"
#include "return_surfaces.hpp"

namespace aonav::perception {

void OccupancyMapParams::validate() const {
  requireParam(std::isfinite(resolution) && resolution >= 0.005 && resolution <= 5.0,
               "map.resolution", resolution, "must be in [0.005, 5] m");
  requireParam(prob_hit > 0.5 && prob_hit < 1.0, "map.prob_hit", prob_hit, "must be in (0.5, 1)");
  requireParam(prob_miss > 0.0 && prob_miss < 0.5, "map.prob_miss", prob_miss,
               "must be in (0, 0.5)");
  requireParam(occupancy_threshold > 0.0 && occupancy_threshold < 1.0, "map.occupancy_threshold",
               occupancy_threshold, "must be in (0, 1)");
  requireParam(clamping_min > 0.0 && clamping_min < occupancy_threshold, "map.clamping_min",
               clamping_min, "must be in (0, occupancy_threshold)");
  requireParam(clamping_max > occupancy_threshold && clamping_max < 1.0, "map.clamping_max",
               clamping_max, "must be in (occupancy_threshold, 1)");
  requireParam(std::isfinite(max_range) && max_range > 0.0, "map.max_range", max_range,
               "must be a finite value > 0 m");
  requireParam(std::isfinite(min_range) && min_range >= 0.0 && min_range < max_range,
               "map.min_range", min_range, "must be in [0, max_range) m");
  requireParam(threads >= 1 && threads <= 64, "map.threads", threads, "must be in [1, 64]");
  requireParam(std::isfinite(evidence_noise) && evidence_noise >= 0.0 && evidence_noise <= resolution,
               "map.evidence_noise", evidence_noise, "must be in [0, map.resolution] m");
  requireParam(std::isfinite(depth_proof_mb) && depth_proof_mb >= 1.0 && depth_proof_mb <= 65536.0,
               "map.depth_proof_mb", depth_proof_mb, "must be in [1, 65536] MiB");

}

void applySensorModel(const OccupancyMapParams& params, octomap::OcTree& tree) {
  tree.setProbHit(params.prob_hit);
  tree.setProbMiss(params.prob_miss);
  tree.setClampingThresMin(params.clamping_min);
  tree.setClampingThresMax(params.clamping_max);
  tree.setOccupancyThres(params.occupancy_threshold);
}

namespace {

using octomap::OcTree;
using octomap::OcTreeKey;
using internal::Endpoints;
using internal::GridBox;
using internal::kClippedEnd;
using internal::kOccupied;

constexpr size_t kMaxGridCells = size_t{512} * 1024 * 1024;
constexpr int kGridPadding = 2;

}  // namespace

// One merged update (the views that share a sensor origin, or a point cloud): the returns
// gathered (ReturnGatherer), de-duplicated per voxel into rays in a dense scratch grid over the
// update's bounding box, the rays walked (RayTraversal), the marked voxels applied to the tree
// (BrickTreeUpdate) and, when kept, the returns' sub-voxel evidence recorded (recordEvidence).
// Keeps every stage's scratch between updates.
class OccupancyMapBuilder::Impl {
 public:
  Impl(const OccupancyMapParams& params, OcTree& tree, SubVoxelEvidence* evidence, DepthProof* proof)
      : params_(params), tree_(tree), evidence_(evidence), proof_(proof),
        gatherer_(params, tree, evidence != nullptr || proof != nullptr),
        rays_(tree), tree_update_(tree) {}

  const internal::ReturnGatherer& gatherer() const { return gatherer_; }

  // Scratch endpoint lists, one per gathering thread, reused across insertions.
  std::vector<Endpoints>& parts(size_t count) {
    if (parts_.size() < count) parts_.resize(count);
    for (size_t i = 0; i < count; ++i) {
      parts_[i].hit_keys.clear();
      parts_[i].hit_boxes.clear();
      parts_[i].far_keys.clear();
      parts_[i].no_return.clear();
      parts_[i].stats = DepthStats{};
    }
    return parts_;
  }

  InsertStats insert(const Eigen::Vector3d& origin, size_t part_count) {
    InsertStats result;
    for (size_t i = 0; i < part_count; ++i) result.depth += parts_[i].stats;
    OcTreeKey origin_key;
    if (!tree_.coordToKeyChecked(origin.x(), origin.y(), origin.z(), origin_key)) {
      throwInvalid("sensor origin", origin.transpose(), "outside the map's addressable volume");
    }

    // Rays beyond range end at the range limit, as OctoMap does for its discretized points.
    const std::vector<Eigen::Vector3d> far_ends = farRayEnds(origin, part_count);

    // Bounding box of everything the rays can touch.
    std::array<int, 3> lo{origin_key[0], origin_key[1], origin_key[2]};
    std::array<int, 3> hi = lo;
    auto extend = [&](const OcTreeKey& k) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min<int>(lo[a], k[a]);
        hi[a] = std::max<int>(hi[a], k[a]);
      }
    };
    for (size_t i = 0; i < part_count; ++i) {
      for (const OcTreeKey& k : parts_[i].hit_keys) extend(k);
    }
    std::vector<OcTreeKey> clipped_keys;
    auto keyOf = [&](const Eigen::Vector3d& p) -> bool {
      OcTreeKey k;
      if (!tree_.coordToKeyChecked(p.x(), p.y(), p.z(), k)) return false;
      clipped_keys.push_back(k);
      extend(k);
      return true;
    };
    std::vector<Eigen::Vector3d>& ray_ends = ray_ends_;
    ray_ends.clear();
    for (const Eigen::Vector3d& e : far_ends) {
      if (keyOf(e)) ray_ends.push_back(e);
    }
    const size_t far_count = ray_ends.size();
    std::vector<Eigen::Vector3d> no_return_candidates;
    for (size_t i = 0; i < part_count; ++i) {
      for (const Eigen::Vector3d& e : parts_[i].no_return) {
        if (keyOf(e)) no_return_candidates.push_back(e);
      }
    }
    GridBox box;
    for (int a = 0; a < 3; ++a) {
      box.min[a] = lo[a] - kGridPadding;
      box.size[a] = hi[a] - lo[a] + 1 + 2 * kGridPadding;
    }
    if (box.cells() > kMaxGridCells) {
      throwInvalid("map.max_range", params_.max_range,
                   "the update spans " + std::to_string(box.cells()) +
                       " voxels at this resolution (limit " + std::to_string(kMaxGridCells) +
                       "); lower max_range or coarsen map.resolution");
    }
    grid_.assign(box.cells(), 0);

    // Occupied endpoints, de-duplicated per voxel: each becomes one ray to the voxel's centre.
    for (size_t i = 0; i < part_count; ++i) {
      for (const OcTreeKey& k : parts_[i].hit_keys) {
        uint8_t& cell = grid_[box.index(k)];
        if (cell & kOccupied) continue;
        cell |= kOccupied;
        const octomap::point3d c = tree_.keyToCoord(k);
        ray_ends.emplace_back(c.x(), c.y(), c.z());
      }
    }
    for (size_t i = 0; i < no_return_candidates.size(); ++i) {
      uint8_t& cell = grid_[box.index(clipped_keys[far_count + i])];
      if (cell & kClippedEnd) continue;
      cell |= kClippedEnd;
      ray_ends.push_back(no_return_candidates[i]);
    }
    result.rays = ray_ends.size();

    rays_.markAll(origin, ray_ends, box, params_.threads, grid_);
    tree_update_.apply(grid_, box, result);
    if (evidence_ != nullptr) {
      // Each view's boxes on their own first: a view vouches for a voxel (SubVoxelEvidence::Box::
      // partial) by the whole of what it put there.
      for (size_t i = 0; i < part_count; ++i) {
        view_evidence_.clear();
        internal::recordEvidence(parts_[i].hit_keys, parts_[i].hit_boxes, tree_, view_evidence_);
        internal::joinView(view_evidence_, *evidence_);
      }
    }
    if (proof_ != nullptr) {
      // Every return's box (the return grown by the noise; with evidence, the evidence's) marks its
      // sub-cells: no sub-cell a return lies in is proven free.
      for (size_t i = 0; i < part_count; ++i) {
        const Endpoints& part = parts_[i];
        for (size_t j = 0; j < part.hit_keys.size(); ++j) {
          const OcTreeKey& k = part.hit_keys[j];
          const std::array<std::uint16_t, 3> key{k[0], k[1], k[2]};
          if (j < part.hit_boxes.size()) {
            proof_->markSurface(key, part.hit_boxes[j].lo, part.hit_boxes[j].hi);
          } else {
            proof_->markWhole(key);
          }
        }
      }
    }
    return result;
  }

 private:
  // The end of each ray beyond range: one per raw voxel of such returns, at the range limit along
  // the ray to that voxel's centre, as OctoMap does for its discretized points.
  std::vector<Eigen::Vector3d> farRayEnds(const Eigen::Vector3d& origin, size_t part_count) const {
    std::vector<Eigen::Vector3d> far_ends;
    std::vector<uint64_t> packed;
    for (size_t i = 0; i < part_count; ++i) {
      for (const OcTreeKey& k : parts_[i].far_keys) {
        packed.push_back((uint64_t{k[0]} << 32) | (uint64_t{k[1]} << 16) | k[2]);
      }
    }
    std::sort(packed.begin(), packed.end());
    packed.erase(std::unique(packed.begin(), packed.end()), packed.end());
    const octomap::point3d origin_f(static_cast<float>(origin.x()),
                                    static_cast<float>(origin.y()),
                                    static_cast<float>(origin.z()));
    for (uint64_t p : packed) {
      const OcTreeKey k(static_cast<uint16_t>(p >> 32), static_cast<uint16_t>(p >> 16),
                        static_cast<uint16_t>(p));
      const octomap::point3d direction = (tree_.keyToCoord(k) - origin_f).normalized();
      const octomap::point3d end = origin_f + direction * static_cast<float>(params_.max_range);
      far_ends.emplace_back(end.x(), end.y(), end.z());
    }
    return far_ends;
  }

  const OccupancyMapParams& params_;
  OcTree& tree_;
  SubVoxelEvidence* evidence_;  // null: none kept
  DepthProof* proof_;           // null: none kept
  std::vector<Endpoints> parts_;
  std::vector<Eigen::Vector3d> ray_ends_;
  internal::ViewEvidence view_evidence_;  // scratch: one view's accounts before they join evidence_
  std::vector<uint8_t> grid_;
  internal::ReturnGatherer gatherer_;
  internal::RayTraversal rays_;
  internal::BrickTreeUpdate tree_update_;
};

OccupancyMapBuilder::OccupancyMapBuilder(const OccupancyMapParams& params)
    : OccupancyMapBuilder(params, nullptr) {}

OccupancyMapBuilder::OccupancyMapBuilder(const OccupancyMapParams& params,
                                         std::shared_ptr<octomap::OcTree> tree)
    : params_(params) {
  params_.validate();
  const bool continued = tree != nullptr;
  if (tree) {
    if (std::fabs(tree->getResolution() - params_.resolution) > 1e-9) {
      throwInvalid("map.resolution", params_.resolution,
                   "differs from the existing map's resolution " +
                       std::to_string(tree->getResolution()));
    }
    tree_ = std::move(tree);
  } else {
    tree_ = std::make_shared<octomap::OcTree>(params_.resolution);
  }
  applySensorModel(params_, *tree_);
  // A map continued from elsewhere holds returns nobody recorded: no evidence, every voxel whole.
  if (params_.subvoxel_evidence && !continued) evidence_ = std::make_shared<SubVoxelEvidence>();
  if (params_.depth_proof && !continued) {
    proof_ = std::make_shared<DepthProof>(params_.resolution, params_.evidence_noise, params_.max_range,
                                          static_cast<size_t>(params_.depth_proof_mb * 1024.0 * 1024.0),
                                          params_.resolution / DepthProof::kSide);
  }
  impl_ = std::make_unique<Impl>(params_, *tree_, evidence_.get(), proof_.get());
}

OccupancyMapBuilder::~OccupancyMapBuilder() = default;

InsertStats OccupancyMapBuilder::insertViews(const std::vector<DepthView>& views) {
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < views.size(); ++i) {
    validateDepthView(views[i], "views[" + std::to_string(i) + "].depth");
  }
  InsertStats total;
  std::vector<bool> done(views.size(), false);
  for (size_t first = 0; first < views.size(); ++first) {
    if (done[first]) continue;
    const Eigen::Vector3d origin = views[first].X_WC.translation();
    std::vector<size_t> group;
    for (size_t j = first; j < views.size(); ++j) {
      if (!done[j] && (views[j].X_WC.translation() - origin).norm() < 1e-9) {
        group.push_back(j);
        done[j] = true;
      }
    }
    std::vector<Endpoints>& parts = impl_->parts(group.size());
    const size_t threads = std::min<size_t>(static_cast<size_t>(params_.threads), group.size());
    auto work = [&](size_t t) {
      for (size_t g = t; g < group.size(); g += threads) {
        impl_->gatherer().gatherView(views[group[g]], origin, parts[g]);
      }
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& th : pool) th.join();
    const InsertStats s = impl_->insert(origin, group.size());
    if (proof_) {
      for (size_t g : group) proof_->addView(views[g].depth, views[g].camera, views[g].X_WC);
    }
    total.depth += s.depth;
    total.rays += s.rays;
    total.occupied_updates += s.occupied_updates;
    total.free_updates += s.free_updates;
    total.skipped_clamped += s.skipped_clamped;
  }
  total.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return total;
}

InsertStats OccupancyMapBuilder::insertPointCloud(const std::vector<Eigen::Vector3f>& points_W,
                                                  const Eigen::Vector3d& origin_W) {
  const auto start = std::chrono::steady_clock::now();
  impl_->gatherer().gatherCloud(points_W, origin_W, impl_->parts(1)[0]);
  InsertStats s = impl_->insert(origin_W, 1);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

void OccupancyMapBuilder::clear() {
  tree_->clear();
  if (evidence_) evidence_->clear();
  if (proof_) proof_->clear();
}

std::shared_ptr<const octomap::OcTree> OccupancyMapBuilder::snapshot() const {
  return std::make_shared<const octomap::OcTree>(*tree_);
}

}  // namespace aonav::perception
