// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace aonav {

namespace {
double pointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                            const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

double pointRectangleDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& lo,
                              const Eigen::Vector2d& hi) {
  const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
  const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
  return std::hypot(dx, dy);
}

// Liang-Barsky clip: does the segment pass through the rectangle?
bool segmentIntersectsRectangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  double t0 = 0.0;
  double t1 = 1.0;
  const Eigen::Vector2d d = b - a;
  for (int axis = 0; axis < 2; ++axis) {
    if (d[axis] == 0.0) {
      if (a[axis] < lo[axis] || a[axis] > hi[axis]) return false;
      continue;
    }
    double ta = (lo[axis] - a[axis]) / d[axis];
    double tb = (hi[axis] - a[axis]) / d[axis];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}
}  // namespace

double segmentRectangleDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  if (segmentIntersectsRectangle(a, b, lo, hi)) return 0.0;
  double best = std::min(pointRectangleDistance(a, lo, hi), pointRectangleDistance(b, lo, hi));
  const Eigen::Vector2d corners[4] = {lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}};
  for (const Eigen::Vector2d& c : corners) best = std::min(best, pointSegmentDistance(c, a, b));
  return best;
}

bool sweptCylinderHitsBox(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double radius,
                          double z_lo, double z_hi, const Eigen::AlignedBox3d& box) {
  if (box.max().z() < z_lo || box.min().z() > z_hi) return false;
  return segmentRectangleDistance(a, b, box.min().head<2>(), box.max().head<2>()) <= radius;
}

double rayBoxDistance(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      const Eigen::AlignedBox3d& box) {
  double t0 = 0.0;
  double t1 = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    if (direction[axis] == 0.0) {
      if (origin[axis] < box.min()[axis] || origin[axis] > box.max()[axis]) {
        return std::numeric_limits<double>::infinity();
      }
      continue;
    }
    const double inv = 1.0 / direction[axis];
    double ta = (box.min()[axis] - origin[axis]) * inv;
    double tb = (box.max()[axis] - origin[axis]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0;
}

bool isFiniteRigidTransform(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d R = X.linear();
  return R.allFinite() && X.translation().allFinite() && (R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6);
}

}  // namespace aonav
