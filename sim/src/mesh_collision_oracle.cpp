// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "aonav/common/errors.hpp"

namespace aonav::sim {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

// Broadphase grid: cells of this side (m), doubled until the grid has at most kMaxCells cells.
// A triangle whose box spans more than kMaxCellsPerTriangle cells (a large floor or ceiling) is
// kept in a short list that every query scans instead.
constexpr double kCellSize = 0.4;
constexpr double kMaxCells = 1 << 20;
constexpr double kMaxCellsPerTriangle = 1024;

// Climbing segments: the most the inflated pose radius exceeds the robot's, and the most one pose
// rises over the previous one (m); poses at most kMaxHorizontalStep apart horizontally (m).
constexpr double kMaxExcess = 0.5e-3;
constexpr double kMaxHorizontalStep = 5e-3;
// Floor support: the longest step between checked foot points (m).
constexpr double kSupportStep = 0.01;
// A clipped polygon whose projected area is below this fraction of its squared size is treated as
// a segment: its edges alone then give the distance, and the inside test (which rounding makes
// unreliable for slivers) is skipped.
constexpr double kDegenerateArea = 1e-9;

struct Triangle {
  std::array<Eigen::Vector3f, 3> v;
  Eigen::AlignedBox3f box;
};

double cross2(const Vec2& u, const Vec2& v) { return u.x() * v.y() - u.y() * v.x(); }

double pointSegmentDistanceSquared(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 d = b - a;
  const double length_squared = d.squaredNorm();
  const double t = length_squared > 0 ? std::clamp((p - a).dot(d) / length_squared, 0.0, 1.0) : 0.0;
  return (a + t * d - p).squaredNorm();
}

bool oppositeSides(double u, double v) { return (u > 0 && v < 0) || (u < 0 && v > 0); }

double segmentSegmentDistanceSquared(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  // A proper crossing is distance 0; otherwise (touching and collinear overlaps included) the
  // closest pair has an end point of one segment.
  if (oppositeSides(cross2(b - a, c - a), cross2(b - a, d - a)) &&
      oppositeSides(cross2(d - c, a - c), cross2(d - c, b - c))) {
    return 0.0;
  }
  return std::min({pointSegmentDistanceSquared(a, c, d), pointSegmentDistanceSquared(b, c, d),
                   pointSegmentDistanceSquared(c, a, b), pointSegmentDistanceSquared(d, a, b)});
}

// A convex polygon in 3D: a triangle clipped by two horizontal planes has at most 5 vertices.
struct Polygon {
  std::array<Vec3, 6> v;
  int n = 0;
};

// Keeps the part of `in` where side * (z - level) >= 0 (Sutherland-Hodgman, one plane).
Polygon clipToHalfSpace(const Polygon& in, double level, double side) {
  Polygon out;
  for (int i = 0; i < in.n; ++i) {
    const Vec3& p = in.v[i];
    const Vec3& q = in.v[(i + 1) % in.n];
    const double dp = side * (p.z() - level);
    const double dq = side * (q.z() - level);
    if (dp >= 0) out.v[out.n++] = p;
    if ((dp >= 0) != (dq >= 0)) {
      Vec3 x = p + (dp / (dp - dq)) * (q - p);
      x.z() = level;
      out.v[out.n++] = x;
    }
  }
  return out;
}

// True when the convex polygon q[0..n) (n >= 3, either orientation) of non-negligible area
// contains p, boundary included.
bool convexPolygonContains(const std::array<Vec2, 6>& q, int n, const Vec2& p) {
  double twice_area = 0.0;
  double size_squared = 0.0;
  for (int i = 1; i < n; ++i) {
    size_squared = std::max(size_squared, (q[i] - q[0]).squaredNorm());
    if (i + 1 < n) twice_area += cross2(q[i] - q[0], q[i + 1] - q[0]);
  }
  if (std::fabs(twice_area) <= kDegenerateArea * size_squared) return false;
  bool left = false, right = false;
  for (int i = 0; i < n; ++i) {
    const double side = cross2(q[(i + 1) % n] - q[i], p - q[i]);
    left = left || side > 0;
    right = right || side < 0;
  }
  return !(left && right);
}

// The exact per-volume test: true when the part of triangle t with z in [z_lo, z_hi] lies within
// `radius` horizontally of the 2D segment a -> b (a point when a == b).
bool touches(const Triangle& t, const Vec2& a, const Vec2& b, double z_lo, double z_hi,
             double radius) {
  if (static_cast<double>(t.box.max().z()) < z_lo || static_cast<double>(t.box.min().z()) > z_hi) {
    return false;
  }
  Polygon polygon;
  polygon.n = 3;
  for (int i = 0; i < 3; ++i) polygon.v[i] = t.v[i].cast<double>();
  if (static_cast<double>(t.box.min().z()) < z_lo) polygon = clipToHalfSpace(polygon, z_lo, 1.0);
  if (static_cast<double>(t.box.max().z()) > z_hi) polygon = clipToHalfSpace(polygon, z_hi, -1.0);
  if (polygon.n == 0) return false;
  std::array<Vec2, 6> q;
  for (int i = 0; i < polygon.n; ++i) q[i] = polygon.v[i].head<2>();
  const double radius_squared = radius * radius;
  if (polygon.n == 1) return pointSegmentDistanceSquared(q[0], a, b) <= radius_squared;
  if (polygon.n >= 3 && convexPolygonContains(q, polygon.n, a)) return true;
  // Outside (or degenerate): the segment reaches the polygon through its boundary.
  for (int i = 0; i < polygon.n; ++i) {
    if (segmentSegmentDistanceSquared(a, b, q[i], q[(i + 1) % polygon.n]) <= radius_squared) {
      return true;
    }
  }
  return false;
}

bool overlapsXy(const Eigen::AlignedBox3f& box, const Eigen::AlignedBox2d& region) {
  return static_cast<double>(box.min().x()) <= region.max().x() &&
         static_cast<double>(box.max().x()) >= region.min().x() &&
         static_cast<double>(box.min().y()) <= region.max().y() &&
         static_cast<double>(box.max().y()) >= region.min().y();
}

Eigen::AlignedBox2d regionAround(const Vec3& a, const Vec3& b, double margin) {
  Eigen::AlignedBox2d region(a.head<2>());
  region.extend(b.head<2>());
  region.min().array() -= margin;
  region.max().array() += margin;
  return region;
}

// Narrows the integer pose range [first, last] to the poses k whose value v0 + k * dv lies in
// [lo, hi], widened by one pose on each side (a prefilter only: the exact test decides).
void narrowPoses(double v0, double dv, double lo, double hi, double& first, double& last) {
  if (dv == 0.0) {
    if (v0 < lo - 1e-9 || v0 > hi + 1e-9) last = first - 1;
    return;
  }
  double k_lo = (lo - v0) / dv;
  double k_hi = (hi - v0) / dv;
  if (dv < 0) std::swap(k_lo, k_hi);
  first = std::max(first, std::floor(k_lo) - 1);
  last = std::min(last, std::ceil(k_hi) + 1);
}

void requireRobot(const OracleRobot& robot) {
  if (!std::isfinite(robot.radius) || robot.radius < 0) {
    throwInvalid("robot.radius", robot.radius, "must be finite and >= 0");
  }
  if (!std::isfinite(robot.bottom)) throwInvalid("robot.bottom", robot.bottom, "must be finite");
  if (!std::isfinite(robot.top) || robot.top < robot.bottom) {
    throwInvalid("robot.top", robot.top, "must be finite and >= robot.bottom");
  }
}

void requireFinite(const Vec3& p, const char* name) {
  if (!p.allFinite()) throwInvalid(name, p.transpose(), "must be finite");
}

}  // namespace

struct MeshCollisionOracle::Impl {
  std::vector<Triangle> triangles;
  std::vector<std::uint32_t> large;  // triangles not in the grid, scanned by every query
  Vec2 origin = Vec2::Zero();
  double cell = kCellSize;
  int nx = 0;
  int ny = 0;
  // Triangles of cell (x, y): items[start[c] .. start[c + 1]) with c = y * nx + x.
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> items;

  int cellX(double x) const {
    return static_cast<int>(std::clamp(std::floor((x - origin.x()) / cell), 0.0, nx - 1.0));
  }
  int cellY(double y) const {
    return static_cast<int>(std::clamp(std::floor((y - origin.y()) / cell), 0.0, ny - 1.0));
  }

  void build() {
    if (triangles.empty()) return;
    Eigen::AlignedBox2d bounds;
    for (const Triangle& t : triangles) {
      bounds.extend(t.box.min().head<2>().cast<double>());
      bounds.extend(t.box.max().head<2>().cast<double>());
    }
    origin = bounds.min();
    const Vec2 extent = bounds.sizes();
    while ((std::floor(extent.x() / cell) + 1) * (std::floor(extent.y() / cell) + 1) > kMaxCells) {
      cell *= 2;
    }
    nx = static_cast<int>(std::floor(extent.x() / cell)) + 1;
    ny = static_cast<int>(std::floor(extent.y() / cell)) + 1;
    start.assign(static_cast<std::size_t>(nx) * ny + 1, 0);
    // Two passes: count per cell, then fill (compressed rows).
    std::vector<bool> in_grid(triangles.size(), false);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<std::size_t> fill;
      if (pass == 1) {
        for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
        items.resize(start.back());
        fill.assign(start.begin(), start.end() - 1);
      }
      for (std::size_t i = 0; i < triangles.size(); ++i) {
        const Triangle& t = triangles[i];
        const int x0 = cellX(t.box.min().x()), x1 = cellX(t.box.max().x());
        const int y0 = cellY(t.box.min().y()), y1 = cellY(t.box.max().y());
        if (pass == 0) {
          in_grid[i] = (x1 - x0 + 1.0) * (y1 - y0 + 1.0) <= kMaxCellsPerTriangle;
          if (!in_grid[i]) large.push_back(static_cast<std::uint32_t>(i));
        }
        if (!in_grid[i]) continue;
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) {
            const std::size_t c = static_cast<std::size_t>(y) * nx + x;
            if (pass == 0) {
              ++start[c + 1];
            } else {
              items[fill[c]++] = static_cast<std::uint32_t>(i);
            }
          }
        }
      }
    }
  }

  // Calls visit(triangle) for every triangle whose box overlaps `region` in xy, each once, and
  // returns true as soon as a call does.
  template <typename Visit>
  bool anyNear(const Eigen::AlignedBox2d& region, const Visit& visit) const {
    for (const std::uint32_t i : large) {
      if (overlapsXy(triangles[i].box, region) && visit(triangles[i])) return true;
    }
    if (nx == 0 || region.max().x() < origin.x() || region.max().y() < origin.y() ||
        region.min().x() > origin.x() + nx * cell || region.min().y() > origin.y() + ny * cell) {
      return false;
    }
    const int qx0 = cellX(region.min().x()), qx1 = cellX(region.max().x());
    const int qy0 = cellY(region.min().y()), qy1 = cellY(region.max().y());
    for (int y = qy0; y <= qy1; ++y) {
      for (int x = qx0; x <= qx1; ++x) {
        const std::size_t c = static_cast<std::size_t>(y) * nx + x;
        for (std::size_t k = start[c]; k < start[c + 1]; ++k) {
          const Triangle& t = triangles[items[k]];
          if (!overlapsXy(t.box, region)) continue;
          // A triangle listed in several visited cells is handled in the first of them only.
          if (x != std::max(cellX(t.box.min().x()), qx0) ||
              y != std::max(cellY(t.box.min().y()), qy0)) {
            continue;
          }
          if (visit(t)) return true;
        }
      }
    }
    return false;
  }

  bool levelSweepCollides(const Vec3& a, const Vec3& b, const OracleRobot& robot) const {
    const Vec2 a2 = a.head<2>(), b2 = b.head<2>();
    const double z_lo = a.z() + robot.bottom, z_hi = a.z() + robot.top;
    return anyNear(regionAround(a, b, robot.radius),
                   [&](const Triangle& t) { return touches(t, a2, b2, z_lo, z_hi, robot.radius); });
  }

  bool climbingSweepCollides(const Vec3& a, const Vec3& b, const OracleRobot& robot) const {
    const Vec3 d = b - a;
    const double horizontal = d.head<2>().norm();
    const double rise = std::fabs(d.z());
    // Radius r' = sqrt(r² + s²/4) covers the stadium swept between two poses s apart; keep
    // r' - r <= kMaxExcess, i.e. s <= 2 sqrt(2 r kMaxExcess + kMaxExcess²).
    const double max_step = std::min(
        kMaxHorizontalStep, 2 * std::sqrt(2 * robot.radius * kMaxExcess + kMaxExcess * kMaxExcess));
    const double n =
        std::max({1.0, std::ceil(horizontal / max_step), std::ceil(rise / kMaxExcess)});
    const double step = horizontal / n;
    const double radius = std::sqrt(robot.radius * robot.radius + 0.25 * step * step);
    const double grow = rise / n;  // the slab of each pose also covers the half-steps around it
    const double z_lo = std::min(a.z(), b.z()) + robot.bottom - grow;
    const double z_hi = std::max(a.z(), b.z()) + robot.top + grow;
    return anyNear(regionAround(a, b, radius), [&](const Triangle& t) {
      const double t_lo = t.box.min().z(), t_hi = t.box.max().z();
      if (t_hi < z_lo || t_lo > z_hi) return false;
      double first = 0, last = n;
      narrowPoses(a.z(), d.z() / n, t_lo - robot.top - grow, t_hi - robot.bottom + grow, first,
                  last);
      narrowPoses(a.x(), d.x() / n, t.box.min().x() - radius, t.box.max().x() + radius, first,
                  last);
      narrowPoses(a.y(), d.y() / n, t.box.min().y() - radius, t.box.max().y() + radius, first,
                  last);
      for (double k = first; k <= last; ++k) {
        const Vec3 p = a + (k / n) * d;
        const Vec2 p2 = p.head<2>();
        if (touches(t, p2, p2, p.z() + robot.bottom - grow, p.z() + robot.top + grow, radius)) {
          return true;
        }
      }
      return false;
    });
  }

  // The triangle under the footprint at p, or nullptr; `hint` (the previous step's) is tried first.
  const Triangle* support(const Vec3& p, double radius, double band, const Triangle* hint) const {
    const Vec2 p2 = p.head<2>();
    if (hint != nullptr && touches(*hint, p2, p2, p.z() - band, p.z() + band, radius)) return hint;
    const Triangle* found = nullptr;
    anyNear(regionAround(p, p, radius), [&](const Triangle& t) {
      if (!touches(t, p2, p2, p.z() - band, p.z() + band, radius)) return false;
      found = &t;
      return true;
    });
    return found;
  }
};

MeshCollisionOracle::MeshCollisionOracle(const TriangleMesh& mesh)
    : impl_(std::make_unique<Impl>()) {
  mesh.validate("scene mesh");
  impl_->triangles.reserve(mesh.triangles.size());
  for (const auto& indices : mesh.triangles) {
    Triangle t;
    bool finite = true;
    for (int i = 0; i < 3; ++i) {
      t.v[i] = mesh.vertices[indices[i]];
      finite = finite && t.v[i].allFinite();
      t.box.extend(t.v[i]);
    }
    if (finite) impl_->triangles.push_back(t);
  }
  impl_->build();
}

MeshCollisionOracle::~MeshCollisionOracle() = default;

bool MeshCollisionOracle::collidesAt(const Eigen::Vector3d& p, const OracleRobot& robot) const {
  requireRobot(robot);
  requireFinite(p, "foot point");
  return impl_->levelSweepCollides(p, p, robot);
}

bool MeshCollisionOracle::sweepCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                        const OracleRobot& robot) const {
  requireRobot(robot);
  requireFinite(a, "segment start");
  requireFinite(b, "segment end");
  if (a.z() == b.z()) return impl_->levelSweepCollides(a, b, robot);
  return impl_->climbingSweepCollides(a, b, robot);
}

bool MeshCollisionOracle::pathCollides(const Path3& path, const OracleRobot& robot) const {
  if (path.size() == 1) return collidesAt(path[0], robot);
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (sweepCollides(path[i], path[i + 1], robot)) return true;
  }
  return false;
}

std::optional<Eigen::Vector3d> MeshCollisionOracle::firstUnsupported(const Eigen::Vector3d& a,
                                                                     const Eigen::Vector3d& b,
                                                                     double radius,
                                                                     double band) const {
  if (!std::isfinite(radius) || radius < 0) {
    throwInvalid("radius", radius, "must be finite and >= 0");
  }
  if (!std::isfinite(band) || band < 0) throwInvalid("band", band, "must be finite and >= 0");
  requireFinite(a, "segment start");
  requireFinite(b, "segment end");
  const double n = std::max(1.0, std::ceil((b - a).norm() / kSupportStep));
  const Triangle* supporter = nullptr;
  for (double k = 0; k <= n; ++k) {
    const Vec3 p = a + (k / n) * (b - a);
    supporter = impl_->support(p, radius, band, supporter);
    if (supporter == nullptr) return p;
  }
  return std::nullopt;
}

std::optional<Eigen::Vector3d> MeshCollisionOracle::pathFirstUnsupported(const Path3& path,
                                                                         double radius,
                                                                         double band) const {
  if (path.size() == 1) return firstUnsupported(path[0], path[0], radius, band);
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (auto p = firstUnsupported(path[i], path[i + 1], radius, band)) return p;
  }
  return std::nullopt;
}

}  // namespace aonav::sim
