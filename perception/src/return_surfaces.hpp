// SPDX-License-Identifier: Apache-2.0
#pragma once

// The opt-in sub-voxel evidence (map.subvoxel_evidence) of a depth view's returns: the box of the
// surface each return stands for (ReturnSurfaces, defined here: it runs once per return, inside
// the gathering loop) and the voxels that box reaches (recordEvidence, once per update).

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "aonav/common/subvoxel_evidence.hpp"
#include "aonav/perception/depth_view.hpp"

namespace aonav::perception::internal {

// Sub-voxel evidence: two neighbouring returns lie on one surface when a plane through both passes
// at least this far (m) from the camera; a larger jump in inverse depth is an occlusion edge.
constexpr double kEdgeDistance = 0.25;
// ... and down to this (m) when the three returns along the step lie on one plane (a wall the
// camera looks along).
constexpr double kGrazingDistance = 0.02;
// Sub-voxel evidence: voxels a return's box may reach beyond its own along each axis.
constexpr int kMaxSpill = 4;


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

  // Inlined into the gathering loop (ReturnGatherer) that calls it once per return, as it was when
  // both lived in one file: across files GCC leaves a function this large out of line.
  [[gnu::always_inline]] SubVoxelEvidence::Box box(int u, int v, double d,
                                                   const Eigen::Vector3f& q) const {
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

// One view's account of each voxel its returns' boxes reach (SubVoxelEvidence::join): the union of
// those boxes clipped to the voxel, partial if any was, and whether any return lay in the voxel.
struct VoxelAccount {
  SubVoxelEvidence::Box box;
  bool own = false;
};
using ViewEvidence = std::unordered_map<octomap::OcTreeKey, VoxelAccount, octomap::OcTreeKey::KeyHash>;

// Grows one view's account (`view`) of every voxel a return's box reaches (its own, and others
// where the surface it stands for crosses a voxel face, up to kMaxSpill voxels along each axis; a
// box reaching further leaves the return's own voxel whole) by that box clipped to the voxel. An
// unbounded box (the voxel counts whole) is kept to the return's own voxel. `hit_boxes[j]` is the
// box of `hit_keys[j]`'s returns.
void recordEvidence(const std::vector<octomap::OcTreeKey>& hit_keys,
                    const std::vector<SubVoxelEvidence::Box>& hit_boxes, const octomap::OcTree& tree,
                    ViewEvidence& view);

// Joins a view's accounts into the map's evidence.
void joinView(const ViewEvidence& view, SubVoxelEvidence& evidence);

}  // namespace aonav::perception::internal
