// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>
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

// Dense poses: the most the inflated pose radius exceeds the robot's, and the most the floor (or,
// where there is none, the foot height) changes between two poses (m); poses at most
// kMaxHorizontalStep apart horizontally (m). An interval whose floor changes more (a steep floor)
// is split in up to kMaxFloorSplits equal parts.
constexpr double kMaxExcess = 0.5e-3;
constexpr double kMaxHorizontalStep = 5e-3;
constexpr int kMaxFloorSplits = 16;
// Sweeps are judged in pieces of at most this length (m), each with its own broadphase region.
constexpr double kChunkLength = 0.5;
// Floor support: the longest step between checked foot points (m), and the most the footprint's
// sample rings are apart and the samples on a ring are apart (m).
constexpr double kSupportStep = 0.01;
constexpr double kSupportSpacing = 0.01;
// A clipped polygon whose projected area is below this fraction of its squared size is treated as
// a segment: its edges alone then give the distance, and the inside test (which rounding makes
// unreliable for slivers) is skipped.
constexpr double kDegenerateArea = 1e-9;
// A triangle whose area seen from above is below this fraction of its squared size (a vertical
// wall, or a sliver under a micrometre wide per metre of length) holds no floor.
constexpr double kEdgeOnArea = 1e-6;

struct Triangle {
  std::array<Eigen::Vector3f, 3> v;
  Eigen::AlignedBox3f box;
  // Twice the signed area of the triangle seen from above; 0 when it is seen edge-on (a vertical
  // or degenerate triangle), which then holds no floor.
  double twice_area = 0.0;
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

// Twice the signed area of (u, v, p), computed in one fixed orientation of the edge {u, v}: the two
// triangles that share an edge get exactly opposite values at every p, so no vertical line falls
// through the crack between them (the watertight test of ray tracers).
double edgeFunction(const Vec2& u, const Vec2& v, const Vec2& p) {
  if (u.x() < v.x() || (u.x() == v.x() && u.y() < v.y())) return cross2(v - u, p - u);
  return -cross2(u - v, p - v);
}

// The edge functions of p against t's three edges, [i] for the edge opposite vertex i: the
// barycentric coordinates of p times t.twice_area.
std::array<double, 3> edgeFunctions(const Triangle& t, const Vec2& p) {
  const Vec2 q0 = t.v[0].head<2>().cast<double>();
  const Vec2 q1 = t.v[1].head<2>().cast<double>();
  const Vec2 q2 = t.v[2].head<2>().cast<double>();
  return {edgeFunction(q1, q2, p), edgeFunction(q2, q0, p), edgeFunction(q0, q1, p)};
}

// The height of t's plane over the point whose edge functions are e (exact for a level triangle).
double planeHeight(const Triangle& t, const std::array<double, 3>& e) {
  const double z0 = t.v[0].z();
  return z0 + (e[1] * (t.v[1].z() - z0) + e[2] * (t.v[2].z() - z0)) / t.twice_area;
}

// Where the vertical line through p meets t (its boundary included): the height, or nullopt.
std::optional<double> heightOver(const Triangle& t, const Vec2& p) {
  if (t.twice_area == 0.0) return std::nullopt;
  const std::array<double, 3> e = edgeFunctions(t, p);
  const double side = t.twice_area > 0 ? 1.0 : -1.0;
  if (side * e[0] < 0 || side * e[1] < 0 || side * e[2] < 0) return std::nullopt;
  return std::clamp(planeHeight(t, e), static_cast<double>(t.box.min().z()),
                    static_cast<double>(t.box.max().z()));
}

// Narrows [s0, s1] to the s where lo <= v0 + s (v1 - v0) <= hi; false when that leaves nothing.
bool clipLinear(double v0, double v1, double lo, double hi, double& s0, double& s1) {
  const double dv = v1 - v0;
  if (dv == 0.0) return v0 >= lo && v0 <= hi && s0 <= s1;
  double s_lo = (lo - v0) / dv, s_hi = (hi - v0) / dv;
  if (dv < 0) std::swap(s_lo, s_hi);
  s0 = std::max(s0, s_lo);
  s1 = std::min(s1, s_hi);
  return s0 <= s1;
}

// A stretch of floor under a straight foot line a -> b (s in [0, 1]): for s in [s0, s1] the
// vertical line through the foot meets one triangle, within the band of the foot height, at the
// height z0 + s (z1 - z0).
struct FloorPiece {
  double s0, s1, z0, z1;
  double at(double s) const { return z0 + s * (z1 - z0); }
};

// The floor under a -> b as the poses that judge the sweep: pose k at parameter s[k], and the
// lowest and highest floor the body can stand on anywhere between poses k - 1 and k + 1.
struct FloorProfile {
  std::vector<double> s, low, high;
  double max_step = 0.0;  // the longest horizontal distance between two poses (m)
  bool level = false;     // the floor is one constant height all along: low and high are equal
};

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

void requireRobot(const OracleRobot& robot) {
  if (!std::isfinite(robot.radius) || robot.radius < 0) {
    throwInvalid("robot.radius", robot.radius, "must be finite and >= 0");
  }
  if (!std::isfinite(robot.bottom)) throwInvalid("robot.bottom", robot.bottom, "must be finite");
  if (!std::isfinite(robot.top) || robot.top < robot.bottom) {
    throwInvalid("robot.top", robot.top, "must be finite and >= robot.bottom");
  }
  if (!std::isfinite(robot.floor_band) || robot.floor_band < 0) {
    throwInvalid("robot.floor_band", robot.floor_band, "must be finite and >= 0");
  }
}

void requireFinite(const Vec3& p, const char* name) {
  if (!p.allFinite()) throwInvalid(name, p.transpose(), "must be finite");
}

// The footprint's sample offsets (centre first): rings every <= kSupportSpacing up to `radius`,
// samples <= kSupportSpacing apart along each ring.
std::vector<Vec2> footprintSamples(double radius) {
  std::vector<Vec2> samples{Vec2::Zero()};
  const int rings = static_cast<int>(std::ceil(radius / kSupportSpacing));
  for (int j = 1; j <= rings; ++j) {
    const double rho = radius * j / rings;
    const int count = std::max(3, static_cast<int>(std::ceil(2 * kPi * rho / kSupportSpacing)));
    for (int i = 0; i < count; ++i) {
      const double angle = 2 * kPi * i / count;
      samples.emplace_back(rho * std::cos(angle), rho * std::sin(angle));
    }
  }
  return samples;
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

  // The highest point where the vertical line through p meets the mesh with z in [z_lo, z_hi].
  std::optional<double> floorAt(const Vec2& p, double z_lo, double z_hi) const {
    std::optional<double> best;
    anyNear(Eigen::AlignedBox2d(p, p), [&](const Triangle& t) {
      if (static_cast<double>(t.box.max().z()) < z_lo ||
          static_cast<double>(t.box.min().z()) > z_hi) {
        return false;
      }
      const std::optional<double> z = heightOver(t, p);
      if (z && *z >= z_lo && *z <= z_hi && (!best || *z > *best)) best = z;
      return false;
    });
    return best;
  }

  // The floor pieces under the foot line a -> b: every triangle the line runs over, where it lies
  // within `band` of the foot height (which goes linearly from a.z to b.z).
  std::vector<FloorPiece> floorPieces(const Vec3& a, const Vec3& b, double band) const {
    std::vector<FloorPiece> pieces;
    const Vec2 a2 = a.head<2>(), b2 = b.head<2>();
    const double z_lo = std::min(a.z(), b.z()) - band, z_hi = std::max(a.z(), b.z()) + band;
    anyNear(regionAround(a, b, 0.0), [&](const Triangle& t) {
      if (t.twice_area == 0.0 || static_cast<double>(t.box.max().z()) < z_lo ||
          static_cast<double>(t.box.min().z()) > z_hi) {
        return false;
      }
      // Edge functions are affine along the line: inside while each keeps t's orientation.
      const std::array<double, 3> ea = edgeFunctions(t, a2), eb = edgeFunctions(t, b2);
      const double side = t.twice_area > 0 ? 1.0 : -1.0;
      const double inf = std::numeric_limits<double>::infinity();
      FloorPiece piece{0.0, 1.0, planeHeight(t, ea), planeHeight(t, eb)};
      for (int i = 0; i < 3; ++i) {
        if (!clipLinear(side * ea[i], side * eb[i], 0.0, inf, piece.s0, piece.s1)) return false;
      }
      // Within the band of the foot height: |z(s) - foot(s)| <= band.
      if (!clipLinear(piece.z0 - a.z(), piece.z1 - b.z(), -band, band, piece.s0, piece.s1)) {
        return false;
      }
      pieces.push_back(piece);
      return false;
    });
    return pieces;
  }

  // The poses that judge the sweep a -> b: at most `max_step` apart horizontally, at every place
  // where a floor piece starts or ends, and closer where the floor (or, without floor, the foot
  // height) changes by more than kMaxExcess between two poses. Between two such places the floor
  // is the highest of the pieces over the whole interval (a convex function of s: its maximum is
  // at an end; its minimum is at least the highest of the pieces' minima), or the foot height.
  FloorProfile floorProfile(const Vec3& a, const Vec3& b, double band, double max_step) const {
    const std::vector<FloorPiece> pieces = floorPieces(a, b, band);
    const double horizontal = (b - a).head<2>().norm();
    const double n = std::max(
        {1.0, std::ceil(horizontal / max_step), std::ceil(std::fabs(b.z() - a.z()) / kMaxExcess)});
    std::vector<double> events;
    for (double k = 0; k <= n; ++k) events.push_back(k / n);
    for (const FloorPiece& f : pieces) {
      if (f.s0 > 0.0) events.push_back(f.s0);
      if (f.s1 < 1.0) events.push_back(f.s1);
    }
    std::sort(events.begin(), events.end());
    events.erase(std::unique(events.begin(), events.end()), events.end());

    // The floor range over [s0, s1] given the pieces over all of it (none: the foot height).
    std::vector<const FloorPiece*> active;
    const auto range = [&](double s0, double s1) -> std::pair<double, double> {
      if (active.empty()) {
        const double z0 = a.z() + s0 * (b.z() - a.z()), z1 = a.z() + s1 * (b.z() - a.z());
        return {std::min(z0, z1), std::max(z0, z1)};
      }
      double low = -std::numeric_limits<double>::infinity(), high = low;
      for (const FloorPiece* f : active) {
        low = std::max(low, std::min(f->at(s0), f->at(s1)));
        high = std::max({high, f->at(s0), f->at(s1)});
      }
      return {low, high};
    };
    // Interval i lies between poses i and i + 1.
    FloorProfile profile;
    std::vector<double> interval_low, interval_high;
    for (size_t e = 0; e + 1 < events.size(); ++e) {
      const double s0 = events[e], s1 = events[e + 1];
      active.clear();
      for (const FloorPiece& f : pieces) {
        if (f.s0 <= s0 && f.s1 >= s1) active.push_back(&f);
      }
      const auto [low, high] = range(s0, s1);
      const int parts = high - low <= kMaxExcess
                            ? 1
                            : static_cast<int>(std::min<double>(
                                  kMaxFloorSplits, std::ceil((high - low) / kMaxExcess)));
      for (int j = 0; j < parts; ++j) {
        const double u0 = s0 + (s1 - s0) * j / parts;
        const double u1 = j + 1 == parts ? s1 : s0 + (s1 - s0) * (j + 1) / parts;
        const auto [part_low, part_high] =
            parts == 1 ? std::pair<double, double>(low, high) : range(u0, u1);
        profile.s.push_back(u0);
        interval_low.push_back(part_low);
        interval_high.push_back(part_high);
        profile.max_step = std::max(profile.max_step, (u1 - u0) * horizontal);
      }
    }
    profile.s.push_back(1.0);
    // Each pose covers the intervals on both sides and the floor exactly at it (a piece may meet
    // the line in a single point).
    const size_t poses = profile.s.size();
    profile.low.resize(poses);
    profile.high.resize(poses);
    profile.level = true;
    for (size_t k = 0; k < poses; ++k) {
      const double s = profile.s[k];
      double at = -std::numeric_limits<double>::infinity();
      for (const FloorPiece& f : pieces) {
        if (f.s0 <= s && f.s1 >= s) at = std::max(at, f.at(s));
      }
      if (!std::isfinite(at)) at = a.z() + s * (b.z() - a.z());
      double low = at, high = at;
      if (k > 0) {  // the interval before the pose
        low = std::min(low, interval_low[k - 1]);
        high = std::max(high, interval_high[k - 1]);
      }
      if (k + 1 < poses) {  // the interval after it
        low = std::min(low, interval_low[k]);
        high = std::max(high, interval_high[k]);
      }
      profile.low[k] = low;
      profile.high[k] = high;
      profile.level = profile.level && low == high && low == profile.low[0];
    }
    return profile;
  }

  // The exact swept volume of the body standing at height z all along the 2D segment a -> b.
  bool levelSweepCollides(const Vec2& a, const Vec2& b, double z, const OracleRobot& robot) const {
    const double z_lo = z + robot.bottom, z_hi = z + robot.top;
    Eigen::AlignedBox2d region(a);
    region.extend(b);
    region.min().array() -= robot.radius;
    region.max().array() += robot.radius;
    return anyNear(region,
                   [&](const Triangle& t) { return touches(t, a, b, z_lo, z_hi, robot.radius); });
  }

  // One straight piece a -> b of a sweep (see the header): exact when the floor is level along
  // it, dense poses otherwise.
  bool pieceCollides(const Vec3& a, const Vec3& b, const OracleRobot& robot) const {
    // Radius r' = sqrt(r² + s²/4) covers the stadium swept between two poses s apart; keep
    // r' - r <= kMaxExcess, i.e. s <= 2 sqrt(2 r kMaxExcess + kMaxExcess²).
    const double max_step = std::min(
        kMaxHorizontalStep, 2 * std::sqrt(2 * robot.radius * kMaxExcess + kMaxExcess * kMaxExcess));
    const FloorProfile profile = floorProfile(a, b, robot.floor_band, max_step);
    const Vec2 a2 = a.head<2>(), b2 = b.head<2>();
    if (profile.level) return levelSweepCollides(a2, b2, profile.low[0], robot);
    const double radius =
        std::sqrt(robot.radius * robot.radius + 0.25 * profile.max_step * profile.max_step);
    const double z_lo = *std::min_element(profile.low.begin(), profile.low.end()) + robot.bottom;
    const double z_hi = *std::max_element(profile.high.begin(), profile.high.end()) + robot.top;
    const std::vector<double>& s = profile.s;
    const Vec2 d = b2 - a2;
    return anyNear(regionAround(a, b, radius), [&](const Triangle& t) {
      if (static_cast<double>(t.box.max().z()) < z_lo ||
          static_cast<double>(t.box.min().z()) > z_hi) {
        return false;
      }
      // The poses whose disc can reach t's box (a prefilter only: the exact test decides).
      double s0 = 0.0, s1 = 1.0;
      const double margin = radius + 1e-9;
      if (!clipLinear(a2.x(), b2.x(), t.box.min().x() - margin, t.box.max().x() + margin, s0, s1) ||
          !clipLinear(a2.y(), b2.y(), t.box.min().y() - margin, t.box.max().y() + margin, s0, s1)) {
        return false;
      }
      const size_t first =
          std::max<std::ptrdiff_t>(0, std::lower_bound(s.begin(), s.end(), s0) - s.begin() - 1);
      const size_t last =
          std::min<size_t>(s.size() - 1, std::upper_bound(s.begin(), s.end(), s1) - s.begin());
      for (size_t k = first; k <= last; ++k) {
        const Vec2 p = a2 + s[k] * d;
        if (touches(t, p, p, profile.low[k] + robot.bottom, profile.high[k] + robot.top, radius)) {
          return true;
        }
      }
      return false;
    });
  }

  bool sweepCollides(const Vec3& a, const Vec3& b, const OracleRobot& robot) const {
    const double pieces = std::max(1.0, std::ceil((b - a).head<2>().norm() / kChunkLength));
    Vec3 from = a;
    for (double k = 1; k <= pieces; ++k) {
      const Vec3 to = k == pieces ? b : Vec3(a + (k / pieces) * (b - a));
      if (pieceCollides(from, to, robot)) return true;
      from = to;
    }
    return false;
  }

  // True when triangle t meets the vertical line through p with z in [z_lo, z_hi].
  static bool surfaceAt(const Triangle& t, const Vec2& p, double z_lo, double z_hi) {
    if (static_cast<double>(t.box.max().z()) < z_lo ||
        static_cast<double>(t.box.min().z()) > z_hi) {
      return false;
    }
    const std::optional<double> z = heightOver(t, p);
    return z && *z >= z_lo && *z <= z_hi;
  }

  // True when the disc (centre c, radius r) lies inside triangle t seen from above, 1 um inside
  // each edge.
  static bool discInside(const Triangle& t, const Vec2& c, double r) {
    if (t.twice_area == 0.0) return false;
    const double orientation = t.twice_area > 0 ? 1.0 : -1.0;
    for (int i = 0; i < 3; ++i) {
      const Vec2 a = t.v[i].head<2>().cast<double>();
      const Vec2 b = t.v[(i + 1) % 3].head<2>().cast<double>();
      const Vec2 d = b - a;
      const double length = d.norm();
      if (length == 0.0) return false;
      // Signed distance of c to the edge line, positive inside.
      if (orientation * cross2(d, c - a) / length < r + 1e-6) return false;
    }
    return true;
  }

  // The support rule at foot point p (see the header). `near` is scratch space; `hint` (the
  // triangle under the previous sample) is tried first and updated.
  bool supported(const Vec3& p, const std::vector<Vec2>& samples, double radius, double band,
                 std::vector<const Triangle*>& near, const Triangle*& hint) const {
    const Vec2 p2 = p.head<2>();
    const std::optional<double> floor = floorAt(p2, p.z() - band, p.z() + band);
    if (!floor) return false;
    const double z_lo = *floor - band, z_hi = *floor + band;
    near.clear();
    anyNear(regionAround(p, p, radius), [&](const Triangle& t) {
      if (t.twice_area != 0.0 && static_cast<double>(t.box.max().z()) >= z_lo &&
          static_cast<double>(t.box.min().z()) <= z_hi) {
        near.push_back(&t);
      }
      return false;
    });
    // The same answer at once when one triangle wholly within the band holds the whole disc (a floor
    // of large triangles): every sample lies inside it.
    for (const Triangle* t : near) {
      if (static_cast<double>(t->box.min().z()) >= z_lo && static_cast<double>(t->box.max().z()) <= z_hi &&
          discInside(*t, p2, radius)) {
        return true;
      }
    }
    for (const Vec2& offset : samples) {
      const Vec2 q = p2 + offset;
      if (hint != nullptr && surfaceAt(*hint, q, z_lo, z_hi)) continue;
      const auto found = std::find_if(near.begin(), near.end(), [&](const Triangle* t) {
        return t != hint && surfaceAt(*t, q, z_lo, z_hi);
      });
      if (found == near.end()) return false;
      hint = *found;
    }
    return true;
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
    if (!finite) continue;
    const Eigen::Vector2d q0 = t.v[0].head<2>().cast<double>();
    const Eigen::Vector2d q1 = t.v[1].head<2>().cast<double>();
    const Eigen::Vector2d q2 = t.v[2].head<2>().cast<double>();
    const double twice_area = cross2(q1 - q0, q2 - q0);
    const double size_squared =
        std::max({(q1 - q0).squaredNorm(), (q2 - q0).squaredNorm(), (q2 - q1).squaredNorm()});
    if (std::fabs(twice_area) > kEdgeOnArea * size_squared) t.twice_area = twice_area;
    impl_->triangles.push_back(t);
  }
  impl_->build();
}

MeshCollisionOracle::~MeshCollisionOracle() = default;

bool MeshCollisionOracle::collidesAt(const Eigen::Vector3d& p, const OracleRobot& robot) const {
  requireRobot(robot);
  requireFinite(p, "foot point");
  const Vec2 p2 = p.head<2>();
  const double floor =
      impl_->floorAt(p2, p.z() - robot.floor_band, p.z() + robot.floor_band).value_or(p.z());
  return impl_->levelSweepCollides(p2, p2, floor, robot);
}

std::optional<double> MeshCollisionOracle::floorHeight(const Eigen::Vector3d& p, double band) const {
  if (!std::isfinite(band) || band < 0) throwInvalid("band", band, "must be finite and >= 0");
  requireFinite(p, "foot point");
  return impl_->floorAt(p.head<2>(), p.z() - band, p.z() + band);
}

bool MeshCollisionOracle::sweepCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                        const OracleRobot& robot) const {
  requireRobot(robot);
  requireFinite(a, "segment start");
  requireFinite(b, "segment end");
  return impl_->sweepCollides(a, b, robot);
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
  const std::vector<Vec2> samples = footprintSamples(radius);
  const double n = std::max(1.0, std::ceil((b - a).norm() / kSupportStep));
  std::vector<const Triangle*> near;
  const Triangle* hint = nullptr;
  for (double k = 0; k <= n; ++k) {
    const Vec3 p = a + (k / n) * (b - a);
    if (!impl_->supported(p, samples, radius, band, near, hint)) return p;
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
