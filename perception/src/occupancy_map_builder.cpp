// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/occupancy_map_builder.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <thread>

#include <octomap/OcTree.h>

#include "aonav/common/demand.hpp"
#include "aonav/common/errors.hpp"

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

}

void applySensorModel(const OccupancyMapParams& params, octomap::OcTree& tree) {
  tree.setProbHit(params.prob_hit);
  tree.setProbMiss(params.prob_miss);
  tree.setClampingThresMin(params.clamping_min);
  tree.setClampingThresMax(params.clamping_max);
  tree.setOccupancyThres(params.occupancy_threshold);
}

namespace {

// Sub-voxel evidence: two neighbouring returns lie on one surface when a plane through both passes
// at least this far (m) from the camera; a larger jump in inverse depth is an occlusion edge.
constexpr double kEdgeDistance = 0.25;
// ... and down to this (m) when the three returns along the step lie on one plane (a wall the
// camera looks along).
constexpr double kGrazingDistance = 0.02;
// Sub-voxel evidence: voxels a return's box may reach beyond its own along each axis.
constexpr int kMaxSpill = 4;

using octomap::OcTree;
using octomap::OcTreeKey;
using octomap::OcTreeNode;

constexpr uint8_t kFree = 1;
constexpr uint8_t kOccupied = 2;
constexpr uint8_t kClippedEnd = 4;  // de-duplicates no-return rays by their clipped end voxel
constexpr size_t kMaxGridCells = size_t{512} * 1024 * 1024;
constexpr int kGridPadding = 2;
constexpr float kClearMargin = 1e-3f;  // log-odds below the occupancy threshold of a cleared voxel

// Spreads the 16 low bits of v so that bit i lands on bit 3i.
uint64_t spreadBits3(uint64_t v) {
  v &= 0xFFFF;
  v = (v | (v << 32)) & 0x001F00000000FFFFull;
  v = (v | (v << 16)) & 0x001F0000FF0000FFull;
  v = (v | (v << 8)) & 0x100F00F00F00F00Full;
  v = (v | (v << 4)) & 0x10C30C30C30C30C3ull;
  v = (v | (v << 2)) & 0x1249249249249249ull;
  return v;
}

// Morton code whose 3-bit groups are OctoMap's child indices (x bit 0, y bit 1, z bit 2), so
// sorting by it gives the octree's depth-first order.
uint64_t mortonCode(unsigned x, unsigned y, unsigned z) {
  return spreadBits3(x) | (spreadBits3(y) << 1) | (spreadBits3(z) << 2);
}

// One voxel's update: its Morton code and whether it is a hit (else a miss), in one word so
// that the update list of a large insertion stays small.
struct VoxelUpdate {
  uint64_t code;  // morton << 1 | hit
  uint64_t morton() const { return code >> 1; }
  bool hit() const { return (code & 1u) != 0; }
};

// The endpoints of one merged update, gathered from views or a cloud.
struct Endpoints {
  std::vector<OcTreeKey> hit_keys;          // endpoint voxels within range (repeats allowed)
  std::vector<SubVoxelEvidence::Box> hit_boxes;  // with evidence: each hit_keys entry's returns, grown
  std::vector<Eigen::Vector3f> points;      // scratch: with evidence, one view's returns (W; NaN: none)
  std::vector<OcTreeKey> far_keys;          // raw voxels of returns beyond range (repeats allowed)
  std::vector<Eigen::Vector3d> no_return;   // already clipped ends of no-return rays
  DepthStats stats;
  std::vector<double> column;               // scratch: per-column pixel offsets of one view

};

// A dense box of voxels in key space, row-major x fastest.
struct GridBox {
  std::array<int, 3> min{};
  std::array<int, 3> size{};
  size_t cells() const { return static_cast<size_t>(size[0]) * size[1] * size[2]; }
  size_t index(int kx, int ky, int kz) const {
    return (static_cast<size_t>(kz - min[2]) * size[1] + (ky - min[1])) * size[0] + (kx - min[0]);
  }
  size_t index(const OcTreeKey& k) const { return index(k[0], k[1], k[2]); }
};


// The surface each return of one depth view stands for: its sub-voxel evidence box (W). A return
// (u, v) at depth d stands for the surface toward a neighbour on the same surface (sameSurface):
// up to halfway to its return and to the centre of each of the 4 pixel cells between such
// neighbours (the bilinear surface between the returns lies in the box of those points), and where
// the three pixels are not on one plane (a crease, a convex corner bulging beyond the chord), up to
// that neighbour's ray at depth d. Toward a neighbour across a depth jump (an occlusion edge) the
// surface ends somewhere before that neighbour's ray: up to its ray at depth d, not halfway to a
// return on another surface; where the neighbour is the nearer one (this return is beside an
// occluder), what lies behind the occluder in this voxel is unseen and the box is partial. Beside a
// pixel without a return or on the image's border the box reaches that (maybe virtual) neighbour's
// ray and is partial (the surface may go on out of view). Then the part of the voxels behind the
// surface, hidden from this camera, is taken in: the box is swept away from the camera along the
// return's ray as far as any swept point can stay inside a voxel the box touches (a thin object's
// unseen back face, the side of an object behind its silhouette). Then grown by the depth noise.
class ReturnSurfaces {
 public:
  // Fills `points` with every pixel's return (W; NaN where there is none), computed as
  // X_WC * unproject(u, v, d) with the pixel offset `offset`.
  ReturnSurfaces(const DepthView& view, double offset, double resolution, double noise,
                 std::vector<Eigen::Vector3f>& points)
      : view_(view), k_(view.camera.intrinsics()), offset_(offset), res_(resolution), noise_(noise),
        camera_W_(view.X_WC.translation().cast<float>()), points_(points) {
    points_.resize(static_cast<size_t>(k_.width) * k_.height);
    for (int v = 0; v < k_.height; ++v) {
      for (int u = 0; u < k_.width; ++u) {
        const float d = depth(u, v);
        Eigen::Vector3f& q = points_[static_cast<size_t>(v) * k_.width + u];
        q = !(d > 0.0f) || std::isinf(d) ? Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN())
                                         : rayAtDepth(u, v, d);
      }
    }
  }

  SubVoxelEvidence::Box box(int u, int v, double d, const Eigen::Vector3f& q) const {
    SubVoxelEvidence::Box b{q, q, false};
    auto grow = [&b](const Eigen::Vector3f& x) {
      b.lo = b.lo.cwiseMin(x);
      b.hi = b.hi.cwiseMax(x);
    };
    bool edge = false;  // an edge or a crease beside this return: a corner may bulge toward the camera
    bool same[3][3] = {};  // [dv + 1][du + 1]: the neighbour has a return on this return's surface
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        if (du == 0 && dv == 0) continue;
        const Eigen::Vector3f* n = at(u + du, v + dv);
        if (n == nullptr) {
          b.partial = true;
          edge = true;
          grow(rayAtDepth(u + du, v + dv, d));
          continue;
        }
        const bool flat = planar(u, v, du, dv, d);
        same[dv + 1][du + 1] = sameSurface(u, v, du, dv, d, flat);
        if (!same[dv + 1][du + 1]) {
          edge = true;
          grow(rayAtDepth(u + du, v + dv, d));
          // Beside a nearer return the jump may be one surface seen edge-on (a curved surface near
          // its silhouette, a wall the camera stands beside): the surface between them, up to halfway,
          // is this return's; and what the nearer surface hides in this voxel is unseen (partial).
          if (depth(u + du, v + dv) < d) {
            grow(0.5f * (q + *n));
            b.partial = true;
          }
        } else {
          grow(0.5f * (q + *n));
          if (!flat) {
            edge = true;
            grow(rayAtDepth(u + du, v + dv, d));
            // A bend toward a nearer return may be an occlusion the same-surface test let through
            // (a jump of 0.3 m at 2 m for 128 px): what it hides in this voxel is unseen.
            if (depth(u + du, v + dv) < d) b.partial = true;
          }
        }
      }
    }
    for (int dv : {-1, 1}) {
      for (int du : {-1, 1}) {
        if (same[1][du + 1] && same[dv + 1][1] && same[dv + 1][du + 1]) {
          grow(0.25f * (q + *at(u + du, v) + *at(u, v + dv) + *at(u + du, v + dv)));
        }
      }
    }
    // A convex corner between two rays (two faces meeting toward the camera, a silhouette's apex)
    // lies nearer than the returns beside it: by up to half a ray's spacing for a right angle, more
    // for sharper ones. At an edge the box reaches one ray's spacing at depth d toward the camera
    // (corners of 53 degrees and wider; nothing thinner than the rays' spacing is promised).
    const Eigen::Vector3f dir = (q - camera_W_).normalized();
    if (edge) {
      const Eigen::Vector3f toward = -dir * static_cast<float>(d / std::min(k_.fx, k_.fy));
      const Eigen::Vector3f lo = b.lo, hi = b.hi;
      grow(lo + toward);
      grow(hi + toward);
    }
    const Eigen::Vector3f away = behind(dir, b);
    const Eigen::Vector3f lo = b.lo, hi = b.hi;
    grow(lo + away);
    grow(hi + away);
    b.lo.array() -= static_cast<float>(noise_);
    b.hi.array() += static_cast<float>(noise_);
    return b;
  }

 private:
  float depth(int u, int v) const { return view_.depth.data[static_cast<size_t>(v) * k_.width + u]; }
  const Eigen::Vector3f* at(int u, int v) const {
    if (u < 0 || v < 0 || u >= k_.width || v >= k_.height) return nullptr;
    const Eigen::Vector3f& x = points_[static_cast<size_t>(v) * k_.width + u];
    return std::isnan(x.x()) ? nullptr : &x;
  }
  // The point of pixel (u, v)'s ray at depth d (W), as CameraModel::unproject computes it.
  Eigen::Vector3f rayAtDepth(int u, int v, double d) const {
    const double x = u - offset_ - k_.cx, y = v - offset_ - k_.cy;
    return (view_.X_WC * Eigen::Vector3d(x * d / k_.fx, y * d / k_.fy, d)).cast<float>();
  }
  // The middle return lies off the chord of its two neighbours by about |second difference of
  // 1/z| * z^2 / 2 in depth: planar when that is within the noise (0.1 mm at least).
  bool planar(int u, int v, int du, int dv, double d) const {
    if (at(u - du, v - dv) == nullptr) return false;
    const double inv = 1.0 / d, inv_n = 1.0 / depth(u + du, v + dv), inv_o = 1.0 / depth(u - du, v - dv);
    return 0.5 * std::fabs(inv_n + inv_o - 2.0 * inv) * d * d <= std::max(noise_, 1e-4);
  }
  // On the same surface as the return at depth d: a plane through both returns passing at least
  // `distance` from the camera changes the inverse depth by at most (|du| / fx + |dv| / fy) /
  // distance between them. Any such plane at kEdgeDistance; down to kGrazingDistance (a wall the
  // camera looks along) when the three returns lie on one plane.
  bool within(int u, int v, int du, int dv, double d, double distance) const {
    const double step = (std::abs(du) / k_.fx + std::abs(dv) / k_.fy) / distance;
    return std::fabs(1.0 / depth(u + du, v + dv) - 1.0 / d) <= step;
  }
  // `flat`: planar(u, v, du, dv, d), which the caller has at hand.
  bool sameSurface(int u, int v, int du, int dv, double d, bool flat) const {
    return within(u, v, du, dv, d, kEdgeDistance) || (flat && within(u, v, du, dv, d, kGrazingDistance));
  }
  // How far behind the surface to sweep the box b along the return's ray direction dir: while any
  // swept point can still be inside a voxel the box touches (the box grown to voxel faces, G): along
  // each axis the point of the box nearest G's far face in the ray's direction leaves G last, so no
  // swept point is inside G beyond the least of those distances.
  Eigen::Vector3f behind(const Eigen::Vector3f& dir, const SubVoxelEvidence::Box& b) const {
    double reach = std::sqrt(3.0) * res_ * (2 * kMaxSpill + 1);  // at most the spill's reach
    for (int a = 0; a < 3; ++a) {
      const double step = std::fabs(static_cast<double>(dir[a]));
      if (step < 1e-9) continue;
      const double far = dir[a] > 0 ? (std::floor(b.hi[a] / res_) + 1.0) * res_ - b.lo[a]
                                    : b.hi[a] - std::floor(b.lo[a] / res_) * res_;
      reach = std::min(reach, far / step);
    }
    return dir * static_cast<float>(reach);
  }

  const DepthView& view_;
  const CameraIntrinsics& k_;
  double offset_, res_, noise_;
  Eigen::Vector3f camera_W_;
  std::vector<Eigen::Vector3f>& points_;
};

}  // namespace

class OccupancyMapBuilder::Impl {
 public:
  Impl(const OccupancyMapParams& params, OcTree& tree, SubVoxelEvidence* evidence)
      : params_(params), tree_(tree), evidence_(evidence) {}

  // Gathers one view's endpoints; views are independent, so this runs on several threads.
  // Each return is computed exactly as `X_WC * camera.unproject(u, v, d)` (the cloud a caller would
  // hand to OctoMap), converted to a key as OctoMap's coordToKeyChecked does (inlined here), and
  // a return in the same voxel as the previous one in its row is recorded once.
  void gatherView(const DepthView& view, const Eigen::Vector3d& origin, Endpoints& out) const {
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
    const bool boxes = evidence_ != nullptr;
    // With evidence, every return's point first (NaN where there is none), for its neighbours.
    std::optional<ReturnSurfaces> surfaces;
    if (boxes) surfaces.emplace(view, offset, tree_.getResolution(), params_.evidence_noise, out.points);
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
          const bool new_voxel = !have_last || !(key == last);
          if (new_voxel) out.hit_keys.push_back(key);
          if (boxes) {
            const SubVoxelEvidence::Box b = surfaces->box(u, v, dd, Eigen::Vector3f(pf[0], pf[1], pf[2]));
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

  void gatherCloud(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& origin,
                   Endpoints& out) const {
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
        if (evidence_ != nullptr) {
          const float inf = std::numeric_limits<float>::infinity();
          out.hit_boxes.push_back({Eigen::Vector3f::Constant(-inf), Eigen::Vector3f::Constant(inf), false});
        }
      } else {
        ++out.stats.beyond_max_range;
        out.far_keys.push_back(key);
      }
    }
  }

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
    std::vector<Eigen::Vector3d> far_ends;
    {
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
    }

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

    traverseAll(origin, ray_ends, box);
    applyGrid(box, result);
    recordEvidence(part_count);
    return result;
  }

  // Grows the evidence of every voxel a return's box reaches (its own, and others where the
  // surface it stands for crosses a voxel face, up to kMaxSpill voxels along each axis; a box
  // reaching further leaves the return's own voxel whole) by that box clipped to the voxel. An
  // unbounded box (the voxel counts whole) is kept to the return's own voxel.
  void recordEvidence(size_t part_count) const {
    if (evidence_ == nullptr) return;
    const double res = tree_.getResolution();
    for (size_t i = 0; i < part_count; ++i) {
      const Endpoints& part = parts_[i];
      for (size_t j = 0; j < part.hit_keys.size() && j < part.hit_boxes.size(); ++j) {
        const OcTreeKey& own = part.hit_keys[j];
        const SubVoxelEvidence::Box& b = part.hit_boxes[j];
        bool whole_own = false;
        int lo_key[3], hi_key[3];
        for (int a = 0; a < 3; ++a) {
          lo_key[a] = own[a];
          hi_key[a] = own[a];
          if (!std::isfinite(b.lo[a]) || !std::isfinite(b.hi[a])) continue;
          const double c = tree_.keyToCoord(own[a]);
          const int below = static_cast<int>(std::ceil((c - 0.5 * res - b.lo[a]) / res - 1e-9));
          const int above = static_cast<int>(std::ceil((b.hi[a] - c - 0.5 * res) / res - 1e-9));
          lo_key[a] = std::max(0, lo_key[a] - std::clamp(below, 0, kMaxSpill));
          hi_key[a] = std::min(65535, hi_key[a] + std::clamp(above, 0, kMaxSpill));
          // A box reaching further than that: its own voxel counts whole (fail closed).
          if (below > kMaxSpill || above > kMaxSpill) whole_own = true;
        }
        if (whole_own) {
          const octomap::point3d c = tree_.keyToCoord(own);
          const Eigen::Vector3f lo(static_cast<float>(c.x() - 0.5 * res), static_cast<float>(c.y() - 0.5 * res),
                                   static_cast<float>(c.z() - 0.5 * res));
          evidence_->add(own[0], own[1], own[2], lo, lo.array() + static_cast<float>(res), false);
        }
        for (int kx = lo_key[0]; kx <= hi_key[0]; ++kx) {
          for (int ky = lo_key[1]; ky <= hi_key[1]; ++ky) {
            for (int kz = lo_key[2]; kz <= hi_key[2]; ++kz) {
              const OcTreeKey k(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky),
                                static_cast<octomap::key_type>(kz));
              const octomap::point3d c = tree_.keyToCoord(k);
              const Eigen::Vector3f lo(static_cast<float>(c.x() - 0.5 * res), static_cast<float>(c.y() - 0.5 * res),
                                       static_cast<float>(c.z() - 0.5 * res));
              const Eigen::Vector3f hi = lo.array() + static_cast<float>(res);
              const Eigen::Vector3f clipped_lo = b.lo.cwiseMax(lo), clipped_hi = b.hi.cwiseMin(hi);
              if ((clipped_lo.array() > clipped_hi.array()).any()) continue;
              evidence_->add(k[0], k[1], k[2], clipped_lo, clipped_hi, b.partial);
            }
          }
        }
      }
    }
  }

 private:
  // Marks the voxels a ray passes, origin voxel included, end voxel excluded, with OctoMap's
  // computeRayKeys arithmetic (Amanatides & Woo 1987 in OctoMap's float and double mix, and its
  // stop when the ray passes beside the end voxel), so the free voxels are OctoMap's.
  // kMerge: `marks` is the grid itself, whose other flags are kept.
  template <bool kMerge>
  void traverseRay(const Eigen::Vector3d& origin_d, const Eigen::Vector3d& end_d, const GridBox& box,
                   uint8_t* marks) const {
    const octomap::point3d origin(static_cast<float>(origin_d.x()), static_cast<float>(origin_d.y()),
                                  static_cast<float>(origin_d.z()));
    const octomap::point3d end(static_cast<float>(end_d.x()), static_cast<float>(end_d.y()),
                               static_cast<float>(end_d.z()));
    const OcTreeKey k0 = tree_.coordToKey(origin);
    const OcTreeKey k1 = tree_.coordToKey(end);
    if (k0 == k1) return;
    octomap::point3d direction = end - origin;
    const float length = static_cast<float>(direction.norm());
    direction /= length;
    const double resolution = tree_.getResolution();
    const std::array<ptrdiff_t, 3> stride{1, box.size[0],
                                          static_cast<ptrdiff_t>(box.size[0]) * box.size[1]};
    double t_max[3];
    double t_delta[3];
    ptrdiff_t step[3];
    int remaining[3];  // signed key distance to the end voxel along each axis's step
    for (int a = 0; a < 3; ++a) {
      const int sign = direction(a) > 0.0f ? 1 : (direction(a) < 0.0f ? -1 : 0);
      step[a] = sign * stride[a];
      remaining[a] = sign >= 0 ? k1[a] - k0[a] : k0[a] - k1[a];
      if (sign != 0) {
        double border = tree_.keyToCoord(k0[a]);
        border += static_cast<float>(sign * resolution * 0.5);
        t_max[a] = (border - origin(a)) / direction(a);
        t_delta[a] = resolution / std::fabs(direction(a));
      } else {
        t_max[a] = std::numeric_limits<double>::max();
        t_delta[a] = std::numeric_limits<double>::max();
      }
    }
    // The key equals the end key when no axis has any distance left; `left` sums them.
    int left = std::abs(remaining[0]) + std::abs(remaining[1]) + std::abs(remaining[2]);
    auto mark = [&](size_t i) {
      if (kMerge) {
        marks[i] |= kFree;
      } else {
        marks[i] = kFree;
      }
    };
    size_t index = box.index(k0);
    mark(index);
    const double len = length;
    // Far from the end voxel the ray cannot have passed it: the voxel holding the point at the
    // ray's length is the end voxel or, by rounding, one of its neighbours (key distance <= 3), and
    // no axis overshoots before that, so each step brings the key one closer. Those steps run with
    // the state in registers.
    if (left > 3) {
      double tx = t_max[0], ty = t_max[1], tz = t_max[2];
      const double dx = t_delta[0], dy = t_delta[1], dz = t_delta[2];
      const ptrdiff_t sx = step[0], sy = step[1], sz = step[2];
      int nx = 0, ny = 0, nz = 0;
      for (int i = left - 3; i > 0; --i) {
        if (tx < ty) {
          if (tx < tz) {
            index += sx;
            tx += dx;
            ++nx;
          } else {
            index += sz;
            tz += dz;
            ++nz;
          }
        } else if (ty < tz) {
          index += sy;
          ty += dy;
          ++ny;
        } else {
          index += sz;
          tz += dz;
          ++nz;
        }
        mark(index);
      }
      t_max[0] = tx;
      t_max[1] = ty;
      t_max[2] = tz;
      remaining[0] -= nx;
      remaining[1] -= ny;
      remaining[2] -= nz;
      left = std::abs(remaining[0]) + std::abs(remaining[1]) + std::abs(remaining[2]);
    }
    while (true) {
      int dim;
      if (t_max[0] < t_max[1]) {
        dim = t_max[0] < t_max[2] ? 0 : 2;
      } else {
        dim = t_max[1] < t_max[2] ? 1 : 2;
      }
      index += step[dim];
      t_max[dim] += t_delta[dim];
      left += remaining[dim] > 0 ? -1 : 1;
      --remaining[dim];
      if (left == 0) break;  // the end voxel
      // Passed beside the end voxel (rounding): OctoMap stops here.
      if (std::min(std::min(t_max[0], t_max[1]), t_max[2]) > len) break;
      mark(index);
    }
  }

  void traverseAll(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& ends,
                   const GridBox& box) {
    const int threads =
        static_cast<int>(std::min<size_t>(static_cast<size_t>(params_.threads),
                                          std::max<size_t>(1, ends.size() / 4096)));
    thread_marks_.resize(static_cast<size_t>(std::max(0, threads - 1)));
    for (auto& marks : thread_marks_) marks.assign(box.cells(), 0);
    // Thread 0 marks the grid itself; the others mark their own grids, merged afterwards, so no
    // byte is written by two threads.
    auto work = [&](int t) {
      if (t == 0) {
        for (size_t i = 0; i < ends.size(); i += static_cast<size_t>(threads)) {
          traverseRay<true>(origin, ends[i], box, grid_.data());
        }
      } else {
        uint8_t* marks = thread_marks_[static_cast<size_t>(t - 1)].data();
        for (size_t i = static_cast<size_t>(t); i < ends.size(); i += static_cast<size_t>(threads)) {
          traverseRay<false>(origin, ends[i], box, marks);
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& th : pool) th.join();
    for (const auto& marks : thread_marks_) {
      for (size_t i = 0; i < marks.size(); ++i) grid_[i] |= marks[i];
    }
  }

  // Applies one update per marked voxel to the tree, occupied beating free. The box is cut into
  // bricks of 8^3 voxels aligned in key space, which are octree subtrees three levels above the
  // leaves; bricks are visited in Morton (depth-first) order, each brick's updates gathered into
  // a small buffer and applied below its node, while the path of nodes from the root is kept
  // from one brick to the next (a leaf-block cache: only the part of the path that changes is
  // walked, and a node is finished, pruned or its occupancy updated, once when it is left).
  void applyGrid(const GridBox& box, InsertStats& result) {
    hit_log_odds_ = tree_.getProbHitLog();
    miss_log_odds_ = tree_.getProbMissLog();
    if (!updates_) updates_.reset(new VoxelUpdate[512]);
    path_top_ = -1;
    // Bricks of 8^3 voxels aligned in key space are octree subtrees three levels above the leaves.
    std::array<int, 3> brick_lo{};
    std::array<int, 3> brick_hi{};
    for (int a = 0; a < 3; ++a) {
      brick_lo[a] = box.min[a] >> 3;
      brick_hi[a] = (box.min[a] + box.size[a] - 1) >> 3;
    }
    bricks_.clear();
    for (int bz = brick_lo[2]; bz <= brick_hi[2]; ++bz) {
      for (int by = brick_lo[1]; by <= brick_hi[1]; ++by) {
        for (int bx = brick_lo[0]; bx <= brick_hi[0]; ++bx) {
          bricks_.push_back(mortonCode(static_cast<unsigned>(bx), static_cast<unsigned>(by),
                                       static_cast<unsigned>(bz)));
        }
      }
    }
    std::sort(bricks_.begin(), bricks_.end());
    static const std::array<std::array<uint8_t, 3>, 512> kBrickOrder = [] {
      std::array<std::array<uint8_t, 3>, 512> order{};
      for (unsigned m = 0; m < 512; ++m) {
        std::array<uint8_t, 3> xyz{};
        for (unsigned bit = 0; bit < 3; ++bit) {
          for (unsigned a = 0; a < 3; ++a) {
            xyz[a] = static_cast<uint8_t>(xyz[a] | (((m >> (3 * bit + a)) & 1u) << bit));
          }
        }
        order[m] = xyz;
      }
      return order;
    }();
    const std::array<int, 3> box_hi{box.min[0] + box.size[0], box.min[1] + box.size[1],
                                     box.min[2] + box.size[2]};
    // Grid offsets of a brick's voxels in Morton order, for bricks wholly inside the box.
    std::array<ptrdiff_t, 512> offsets{};
    for (unsigned m = 0; m < 512; ++m) {
      offsets[m] = (static_cast<ptrdiff_t>(kBrickOrder[m][2]) * box.size[1] + kBrickOrder[m][1]) *
                       box.size[0] + kBrickOrder[m][0];
    }
    for (uint64_t brick : bricks_) {
      // Decode the brick's coordinates from its Morton code.
      std::array<int, 3> b{};
      for (unsigned bit = 0; bit < 16; ++bit) {
        for (unsigned a = 0; a < 3; ++a) b[a] |= static_cast<int>(((brick >> (3 * bit + a)) & 1u) << bit);
      }
      const uint64_t base = brick << 9;
      const int x0 = b[0] << 3, y0 = b[1] << 3, z0 = b[2] << 3;
      if (x0 >= box.min[0] && y0 >= box.min[1] && z0 >= box.min[2] && x0 + 8 <= box_hi[0] &&
          y0 + 8 <= box_hi[1] && z0 + 8 <= box_hi[2]) {
        const uint8_t* origin_cell = grid_.data() + box.index(x0, y0, z0);
        // Most bricks are untouched: test the 64 rows of 8 voxels a word at a time.
        uint64_t any = 0;
        for (int z = 0; z < 8; ++z) {
          for (int y = 0; y < 8; ++y) {
            uint64_t row;
            std::memcpy(&row, origin_cell + (static_cast<ptrdiff_t>(z) * box.size[1] + y) * box.size[0],
                        sizeof(row));
            any |= row;
          }
        }
        if (any == 0) continue;
        VoxelUpdate* out = updates_.get();
        size_t n = 0;
        for (unsigned m = 0; m < 512; ++m) {
          // Written unconditionally and kept only when the voxel was touched: no branch to mispredict.
          const uint8_t cell = origin_cell[offsets[m]];
          out[n].code = ((base | m) << 1) | ((cell & kOccupied) ? 1u : 0u);
          n += (cell & (kOccupied | kFree)) != 0;
        }
        if (n > 0) applyBrick(brick, n, result);
        continue;
      }
      size_t n = 0;
      for (unsigned m = 0; m < 512; ++m) {
        const int kx = x0 | kBrickOrder[m][0];
        const int ky = y0 | kBrickOrder[m][1];
        const int kz = z0 | kBrickOrder[m][2];
        if (kx < box.min[0] || ky < box.min[1] || kz < box.min[2] || kx >= box_hi[0] ||
            ky >= box_hi[1] || kz >= box_hi[2]) {
          continue;
        }
        const uint8_t cell = grid_[box.index(kx, ky, kz)];
        if (cell & (kOccupied | kFree)) {
          updates_[n++].code = ((base | m) << 1) | ((cell & kOccupied) ? 1u : 0u);
        }
      }
      if (n > 0) applyBrick(brick, n, result);
    }
    for (; path_top_ >= 0; --path_top_) finish(path_[static_cast<size_t>(path_top_)]);
  }

  // A node left for good: pruned when its children allow it, else its occupancy is theirs.
  void finish(OcTreeNode* node) {
    if (!tree_.nodeHasChildren(node)) return;  // a leaf (e.g. a pruned block left alone)
    if (!tree_.pruneNode(node)) node->updateOccupancyChildren();
  }

  static constexpr int kBrickDepth = 13;  // tree depth of an 8^3 brick's node (16 - 3)

  // Applies the brick's `count` updates (in updates_, Morton order) below the brick's node.
  void applyBrick(uint64_t brick, size_t count, InsertStats& result) {
    for (size_t i = 0; i < count; ++i) {
      if (updates_[i].hit()) {
        ++result.occupied_updates;
      } else {
        ++result.free_updates;
      }
    }
    size_t begin = 0;
    if (tree_.getRoot() == nullptr) {
      // OctoMap creates the root only inside its own update; let it apply the first voxel.
      const uint64_t m = updates_[0].morton();
      OcTreeKey key;
      for (int a = 0; a < 3; ++a) {
        unsigned value = 0;
        for (unsigned bit = 0; bit < 16; ++bit) value |= ((m >> (3 * bit + a)) & 1u) << bit;
        key[a] = static_cast<uint16_t>(value);
      }
      tree_.updateNode(key, logOdds(updates_[0]), false);
      begin = 1;
      if (begin == count) return;
    }
    if (path_top_ < 0) {
      path_[0] = tree_.getRoot();
      path_top_ = 0;
      path_brick_ = brick;
    }
    // Leave the nodes the new brick does not share with the previous one.
    int common = path_top_;
    while (common > 0 && (brick >> (3 * (kBrickDepth - common))) !=
                             (path_brick_ >> (3 * (kBrickDepth - common)))) {
      --common;
    }
    for (; path_top_ > common; --path_top_) finish(path_[static_cast<size_t>(path_top_)]);
    path_brick_ = brick;
    bool created = false;
    for (int d = common; d < kBrickDepth; ++d) {
      OcTreeNode* node = path_[static_cast<size_t>(d)];
      if (!created && !tree_.nodeHasChildren(node)) {
        // A pruned region: skip this brick when no update would change it.
        if (allUnchanged(node, begin, count)) {
          result.skipped_clamped += count - begin;
          return;
        }
        tree_.expandNode(node);
      }
      const unsigned child = static_cast<unsigned>(brick >> (3 * (kBrickDepth - 1 - d))) & 7u;
      created = false;
      OcTreeNode* child_node = nullptr;
      if (tree_.nodeChildExists(node, child)) {
        child_node = tree_.getNodeChild(node, child);
      } else {
        child_node = tree_.createNodeChild(node, child);
        created = true;
      }
      path_[static_cast<size_t>(d + 1)] = child_node;
      path_top_ = d + 1;
    }
    // The brick's node is finished by applyRange itself.
    applyRange(path_[kBrickDepth], kBrickDepth, begin, count, created, result);
    path_top_ = kBrickDepth - 1;
  }

  float logOdds(const VoxelUpdate& u) const { return u.hit() ? hit_log_odds_ : miss_log_odds_; }

  bool unchanged(const OcTreeNode* node, float update) const {
    return (update >= 0.0f && node->getLogOdds() >= tree_.getClampingThresMaxLog()) ||
           (update <= 0.0f && node->getLogOdds() <= tree_.getClampingThresMinLog());
  }

  // Whether none of updates [begin, end) would change the clamped value of the leaf `node`.
  bool allUnchanged(const OcTreeNode* node, size_t begin, size_t end) const {
    for (size_t i = begin; i < end; ++i) {
      if (!unchanged(node, logOdds(updates_[i]))) return false;
    }
    return true;
  }

  void applyRange(OcTreeNode* node, unsigned depth, size_t begin, size_t end, bool just_created,
                  InsertStats& result) {
    const unsigned tree_depth = tree_.getTreeDepth();
    if (depth == tree_depth) {
      AONAV_DEMAND(end == begin + 1, "one update per voxel");
      if (!just_created && unchanged(node, logOdds(updates_[begin]))) {
        ++result.skipped_clamped;
        return;
      }
      tree_.updateNodeLogOdds(node, logOdds(updates_[begin]));
      return;
    }
    const bool is_leaf = just_created || !tree_.nodeHasChildren(node);
    const size_t subtree_voxels = size_t{1} << (3 * (tree_depth - depth));
    if (is_leaf && end - begin == subtree_voxels) {
      // Every voxel below a leaf gets the same update: the result is that leaf with the
      // updated value, which is what creating the children and pruning them would give.
      bool uniform = true;
      for (size_t i = begin + 1; i < end && uniform; ++i) {
        uniform = logOdds(updates_[i]) == logOdds(updates_[begin]);
      }
      if (uniform) {
        if (!just_created && unchanged(node, logOdds(updates_[begin]))) {
          result.skipped_clamped += end - begin;
        } else {
          tree_.updateNodeLogOdds(node, logOdds(updates_[begin]));
        }
        return;
      }
    }
    if (!just_created && !tree_.nodeHasChildren(node)) {
      // A pruned region: skip it whole when no update would change it.
      if (allUnchanged(node, begin, end)) {
        result.skipped_clamped += end - begin;
        return;
      }
      tree_.expandNode(node);
    }
    const unsigned shift = 3 * (tree_depth - 1 - depth);
    size_t i = begin;
    const VoxelUpdate* updates = updates_.get();
    while (i < end) {
      const unsigned child = static_cast<unsigned>(updates[i].morton() >> shift) & 7u;
      // The updates are sorted, so this child's run ends at the first code of a later child.
      const uint64_t next = ((updates[i].morton() >> shift) + 1) << shift;
      const size_t j = static_cast<size_t>(
          std::partition_point(updates + i + 1, updates + end,
                               [next](const VoxelUpdate& u) { return u.morton() < next; }) -
          updates);
      bool created = false;
      OcTreeNode* child_node = nullptr;
      if (tree_.nodeChildExists(node, child)) {
        child_node = tree_.getNodeChild(node, child);
      } else {
        child_node = tree_.createNodeChild(node, child);
        created = true;
      }
      applyRange(child_node, depth + 1, i, j, created, result);
      i = j;
    }
    if (!tree_.pruneNode(node)) node->updateOccupancyChildren();
  }

  const OccupancyMapParams& params_;
  OcTree& tree_;
  SubVoxelEvidence* evidence_;  // null: none kept
  std::vector<Endpoints> parts_;
  std::vector<Eigen::Vector3d> ray_ends_;
  std::vector<uint8_t> grid_;
  std::vector<std::vector<uint8_t>> thread_marks_;
  std::vector<uint64_t> bricks_;
  std::unique_ptr<VoxelUpdate[]> updates_;  // one brick's updates
  std::array<OcTreeNode*, 14> path_{};      // nodes from the root to the current brick's node
  int path_top_ = -1;                       // depth of the deepest valid entry of path_
  uint64_t path_brick_ = 0;                 // the brick path_ leads to
  float hit_log_odds_ = 0.0f;
  float miss_log_odds_ = 0.0f;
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
  impl_ = std::make_unique<Impl>(params_, *tree_, evidence_.get());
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
        impl_->gatherView(views[group[g]], origin, parts[g]);
      }
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& th : pool) th.join();
    const InsertStats s = impl_->insert(origin, group.size());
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
  impl_->gatherCloud(points_W, origin_W, impl_->parts(1)[0]);
  InsertStats s = impl_->insert(origin_W, 1);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

size_t OccupancyMapBuilder::clearCylinder(const Eigen::Vector3d& foot_W, double radius, double z_lo, double z_hi) {
  requireParam(std::isfinite(radius) && radius > 0.0 && z_hi > z_lo, "clearCylinder", radius,
               "needs a positive radius and z_hi > z_lo");
  if (!foot_W.allFinite() || !std::isfinite(z_lo) || !std::isfinite(z_hi)) {
    throw InvalidArgument("clearCylinder: the foot point (" + std::to_string(foot_W.x()) + ", " +
                          std::to_string(foot_W.y()) + ", " + std::to_string(foot_W.z()) + ") and heights must be finite");
  }
  // Just below the occupancy threshold, so that one hit (at least prob_hit's log-odds) makes the
  // voxel occupied again; never below the clamping minimum.
  const float lowered_log_odds =
      std::max(tree_->getOccupancyThresLog() - std::min(kClearMargin, 0.5f * tree_->getProbHitLog()),
               tree_->getClampingThresMinLog());
  const double bottom = foot_W.z() + z_lo;
  const double top = foot_W.z() + z_hi;
  octomap::OcTreeKey klo, khi;
  if (!tree_->coordToKeyChecked(foot_W.x() - radius, foot_W.y() - radius, bottom, klo) ||
      !tree_->coordToKeyChecked(foot_W.x() + radius, foot_W.y() + radius, top, khi)) {
    return 0;  // outside the addressable volume
  }
  // One voxel of margin against rounding in the key conversion; the voxel tests decide.
  constexpr unsigned key_max = std::numeric_limits<octomap::key_type>::max();
  std::array<unsigned, 3> first{}, last{};
  for (int a = 0; a < 3; ++a) {
    first[a] = klo[a] > 0 ? klo[a] - 1u : 0u;
    last[a] = std::min<unsigned>(khi[a] + 1u, key_max);
  }
  // Voxel k spans [(k - offset) * resolution, (k - offset + 1) * resolution) on each axis, as
  // OctoMap's coordToKey floors; its edges, not its centre, are tested.
  const double resolution = tree_->getResolution();
  const int key_offset = 1 << (tree_->getTreeDepth() - 1);
  auto lowEdge = [&](unsigned k) { return (static_cast<int>(k) - key_offset) * resolution; };
  auto highEdge = [&](unsigned k) { return (static_cast<int>(k) - key_offset + 1) * resolution; };
  // Distance from the axis to the far side of a voxel's span along one horizontal axis.
  auto farSide = [&](unsigned k, double axis) {
    return std::max(std::fabs(lowEdge(k) - axis), std::fabs(highEdge(k) - axis));
  };
  size_t lowered = 0;
  for (unsigned kx = first[0]; kx <= last[0]; ++kx) {
    const double dx = farSide(kx, foot_W.x());
    for (unsigned ky = first[1]; ky <= last[1]; ++ky) {
      // The voxel's whole square must lie inside, its farthest corner included: a surface beside
      // the robot whose voxel reaches into the cylinder (a table leg, a wall) stays.
      const double dy = farSide(ky, foot_W.y());
      if (dx * dx + dy * dy > radius * radius) continue;
      for (unsigned kz = first[2]; kz <= last[2]; ++kz) {
        // So must its whole height: a voxel reaching below the clearance or above the top stays.
        if (lowEdge(kz) < bottom || highEdge(kz) > top) continue;
        const octomap::OcTreeKey key(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky),
                                     static_cast<octomap::key_type>(kz));
        // Unknown stays unknown and free stays as it is: only observed obstacles are lowered.
        const octomap::OcTreeNode* node = tree_->search(key);
        if (node == nullptr || !tree_->isNodeOccupied(node)) continue;
        // OctoMap's eager update: expands a pruned block (its voxels were all observed), then
        // updates every parent on the way up and prunes, as insertion does.
        tree_->setNodeValue(key, lowered_log_odds, false);
        ++lowered;
      }
    }
  }
  return lowered;
}

void OccupancyMapBuilder::clear() {
  tree_->clear();
  if (evidence_) evidence_->clear();
}

std::shared_ptr<const octomap::OcTree> OccupancyMapBuilder::snapshot() const {
  return std::make_shared<const octomap::OcTree>(*tree_);
}

}  // namespace aonav::perception
