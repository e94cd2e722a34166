// SPDX-License-Identifier: Apache-2.0
#include "return_gathering.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>

#include "return_surfaces.hpp"

namespace aonav::perception::internal {

using octomap::OcTreeKey;

void ReturnGatherer::gatherView(const DepthView& view, const Eigen::Vector3d& origin,
                                Endpoints& out) const {
  if (boxes_) {
    gatherReturns<true>(view, origin, out);
  } else {
    gatherReturns<false>(view, origin, out);
  }
}

template <bool kBoxes>
void ReturnGatherer::gatherReturns(const DepthView& view, const Eigen::Vector3d& origin,
                                   Endpoints& out) const {
  const CameraIntrinsics& k = view.camera.intrinsics();
  const Eigen::Matrix3d R = view.X_WC.linear();
  const octomap::point3d origin_f(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                                  static_cast<float>(origin.z()));
  // A return this close to the origin has its voxel's centre within range for sure (the centre
  // is at most half a voxel diagonal away); only returns near the range limit take OctoMap's
  // exact centre test.
  const double sure_range = params_.max_range - 0.8661 * params_.resolution - 1e-3;
  const double sure_range_sq = sure_range > 0.0 ? sure_range * sure_range : -1.0;
  const bool test_min_range = params_.min_range > 0.0;
  const double factor = 1.0 / tree_.getResolution();  // OctoMap's resolution_factor
  // OctoMap's tree_max_val: keys are offset by half the 16-bit key range.
  const int key_offset = 1 << (tree_.getTreeDepth() - 1);
  const unsigned key_limit = 2u * static_cast<unsigned>(key_offset);
  DepthStats& stats = out.stats;
  stats.pixels += static_cast<size_t>(k.width) * k.height;
  // The pixel offsets of CameraModel::unproject, (u - offset - cx) and (v - offset - cy), so
  // that each return is the same double it computes.
  const double offset = view.camera.convention() == PixelConvention::kAoPlanner ? 0.5 : 0.0;
  std::vector<double>& column = out.column;
  column.resize(static_cast<size_t>(k.width));
  for (int u = 0; u < k.width; ++u) column[static_cast<size_t>(u)] = u - offset - k.cx;
  const bool zero_is_no_return = params_.zero_depth == ZeroDepth::kNoReturn;
  out.hit_keys.reserve(out.hit_keys.size() + static_cast<size_t>(k.width) * k.height / 4);
  constexpr bool boxes = kBoxes;
  // With evidence, every return's point first (NaN where there is none), for its neighbours.
  std::optional<ReturnSurfaces> surfaces;
  // The depth proof alone marks each return's point grown by the noise (DepthProof: its proving
  // views' rays are too close together for an object it promises to pass between them).
  if (boxes && params_.subvoxel_evidence) {
    surfaces.emplace(view, offset, tree_.getResolution(), params_.evidence_noise, out.points);
  }
  const float proof_noise = static_cast<float>(params_.evidence_noise);
  for (int v = 0; v < k.height; ++v) {
    const float* row = view.depth.data.data() + static_cast<size_t>(v) * k.width;
    const double row_y = v - offset - k.cy;
    bool have_last = false;
    OcTreeKey last(0, 0, 0);
    for (int u = 0; u < k.width; ++u) {
      const float d = row[u];
      if (!(d > 0.0f) || std::isinf(d)) {
        bool no_return = false;
        if (std::isnan(d)) {
          ++stats.nan;
        } else if (d == 0.0f) {
          ++stats.zero;
          no_return = zero_is_no_return;
        } else if (d < 0.0f) {
          ++stats.negative;
        } else {
          ++stats.positive_infinity;
          no_return = true;
        }
        if (no_return) {
          out.no_return.push_back(origin + R * view.camera.rayDirection(u, v) * params_.max_range);
        }
        continue;
      }
      // unproject(u, v, d) = ((u - offset - cx) * d / fx, (v - offset - cy) * d / fy, d).
      const double dd = d;
      const Eigen::Vector3d p_C(column[static_cast<size_t>(u)] * dd / k.fx, row_y * dd / k.fy, dd);
      if (test_min_range && p_C.norm() < params_.min_range) {
        ++stats.below_min_range;
        continue;
      }
      const Eigen::Vector3d p_W = view.X_WC * p_C;
      const float pf[3] = {static_cast<float>(p_W.x()), static_cast<float>(p_W.y()),
                           static_cast<float>(p_W.z())};
      // (int)floor(x) + tree_max_val as OctoMap's coordToKey, floor by truncation (exact for
      // |x| < 2^31; anything beyond 2^30 is far outside the 16-bit key range anyway).
      int scaled[3];
      bool finite_key = true;
      for (int a = 0; a < 3; ++a) {
        const double x = factor * static_cast<double>(pf[a]);
        finite_key = finite_key && std::fabs(x) < 1073741824.0;
        const int t = finite_key ? static_cast<int>(x) : 0;
        scaled[a] = t - (x < t ? 1 : 0) + key_offset;
      }
      if (!finite_key || scaled[0] < 0 || scaled[1] < 0 || scaled[2] < 0 ||
          static_cast<unsigned>(scaled[0]) >= key_limit ||
          static_cast<unsigned>(scaled[1]) >= key_limit ||
          static_cast<unsigned>(scaled[2]) >= key_limit) {
        ++stats.out_of_map;
        continue;
      }
      const OcTreeKey key(static_cast<octomap::key_type>(scaled[0]),
                          static_cast<octomap::key_type>(scaled[1]),
                          static_cast<octomap::key_type>(scaled[2]));
      const double ex = pf[0] - origin_f.x(), ey = pf[1] - origin_f.y(), ez = pf[2] - origin_f.z();
      // As OctoMap's discretized insert: the range test uses the endpoint voxel's centre.
      if (ex * ex + ey * ey + ez * ez <= sure_range_sq ||
          (tree_.keyToCoord(key) - origin_f).norm() <= params_.max_range) {
        ++stats.hits;
        // The depth proof alone keeps every return's own box (a row's union within a voxel would
        // join a corner's two faces across the empty space in front of it); the map dedupes rays.
        const bool new_voxel = !have_last || !(key == last) || (boxes && !params_.subvoxel_evidence);
        if (new_voxel) out.hit_keys.push_back(key);
        if (boxes) {
          const Eigen::Vector3f q(pf[0], pf[1], pf[2]);
          const SubVoxelEvidence::Box b =
              surfaces ? surfaces->box(u, v, dd, q)
                       : SubVoxelEvidence::Box{q.array() - proof_noise, q.array() + proof_noise, false};
          if (new_voxel) {
            out.hit_boxes.push_back(b);
          } else {
            out.hit_boxes.back().lo = out.hit_boxes.back().lo.cwiseMin(b.lo);
            out.hit_boxes.back().hi = out.hit_boxes.back().hi.cwiseMax(b.hi);
            out.hit_boxes.back().partial = out.hit_boxes.back().partial || b.partial;
          }
        }
        last = key;
        have_last = true;
      } else {
        ++stats.beyond_max_range;
        out.far_keys.push_back(key);
      }
    }
  }
}

void ReturnGatherer::gatherCloud(const std::vector<Eigen::Vector3f>& points,
                                 const Eigen::Vector3d& origin, Endpoints& out) const {
  const octomap::point3d origin_f(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                                  static_cast<float>(origin.z()));
  for (const Eigen::Vector3f& p : points) {
    OcTreeKey key;
    if (!p.allFinite() || !tree_.coordToKeyChecked(octomap::point3d(p.x(), p.y(), p.z()), key)) {
      ++out.stats.out_of_map;
      continue;
    }
    if ((tree_.keyToCoord(key) - origin_f).norm() <= params_.max_range) {
      ++out.stats.hits;
      out.hit_keys.push_back(key);
      // A cloud's return has no ray spacing to bound it by: its voxel counts whole.
      if (boxes_) {
        const float inf = std::numeric_limits<float>::infinity();
        out.hit_boxes.push_back({Eigen::Vector3f::Constant(-inf), Eigen::Vector3f::Constant(inf), false});
      }
    } else {
      ++out.stats.beyond_max_range;
      out.far_keys.push_back(key);
    }
  }
}

}  // namespace aonav::perception::internal
