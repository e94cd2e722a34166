// SPDX-License-Identifier: Apache-2.0
// Differential test (issue 10, "verification that stays"): the octree validator against the
// independent mesh oracle over seeded random worlds and paths.
//
// Each world is a room of triangle-mesh solids (floor slab, walls, furniture with thin legs and
// overhanging tops, and by kind a ramp, a step, a hole in the floor or unknown pockets). Its map is
// voxelized here, conservatively, from the same solids: every voxel that touches a solid is
// occupied, every other voxel of the room's volume is observed free, except the unknown pockets
// (no node at all; some hide an obstacle). That is the map perfect sensing would make, so a
// validator verdict of "free" on a path that the oracle finds colliding or unsupported is the
// validator's fault: a miss. Zero misses is the bar; false alarms are counted and bounded loosely.
//
// Tests: the top-down map construction equals leaf-by-leaf insertion; the validator (unknown =
// occupied, and blind_region from a random viewpoint) against the oracle on 1000 worlds, with
// repairs of blocked paths checked against both; repairs over random start/goal height offsets
// (issue 10, defect 1); dense sweeps of foot points across hole edges and at floating heights.
// Each prints a summary line of its counts (and records them as gtest properties).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/mesh_collision_oracle.hpp"
#include "aonav/sim/triangle_mesh.hpp"
#include "support/octree_voxels.hpp"
#include "support/voxel_world.hpp"

namespace aonav::planning {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Box2 = Eigen::AlignedBox2d;
using Box3 = Eigen::AlignedBox3d;

constexpr double kResolution = 0.05;
constexpr double kHalf = 0.5 * kResolution;
/// The observed volume reaches this high above the floor (m).
constexpr double kMapHeight = 2.0;
/// ... and this far below it (the floor slab is 0.1 m thick).
constexpr double kMapDepth = 0.25;

// ---------------------------------------------------------------------------------------------
// Worlds

enum class WorldKind { kFlat, kSloped, kStepped, kHoled, kPockets };
constexpr std::array<WorldKind, 5> kKinds = {WorldKind::kFlat, WorldKind::kSloped,
                                             WorldKind::kStepped, WorldKind::kHoled,
                                             WorldKind::kPockets};

const char* kindName(WorldKind kind) {
  switch (kind) {
    case WorldKind::kFlat:
      return "flat";
    case WorldKind::kSloped:
      return "sloped";
    case WorldKind::kStepped:
      return "stepped";
    case WorldKind::kHoled:
      return "holed";
    case WorldKind::kPockets:
      return "pockets";
  }
  return "?";
}

/// A wedge on the floor rising along x from (x_low, base_z) to (x_high, base_z + rise) over
/// y in [y0, y1]; x_high may be below x_low (a ramp rising towards -x).
struct Ramp {
  double x_low = 0, x_high = 1, y0 = 0, y1 = 1, base_z = 0, rise = 0.1;
  double xMin() const { return std::min(x_low, x_high); }
  double xMax() const { return std::max(x_low, x_high); }
  bool contains(const Vector2d& p) const {
    return p.x() >= xMin() && p.x() <= xMax() && p.y() >= y0 && p.y() <= y1;
  }
  /// The slope's analytic height at x (clamped to the ramp).
  double height(double x) const {
    return base_z + rise * std::clamp((x - x_low) / (x_high - x_low), 0.0, 1.0);
  }
  /// The highest point of the slope over [xa, xb] ∩ the ramp.
  double maxHeightOver(double xa, double xb) const {
    const double lo = std::max(xa, xMin());
    const double hi = std::min(xb, xMax());
    return std::max(height(lo), height(hi));
  }
};

Box2 xy(const Box3& b) { return Box2(b.min().head<2>(), b.max().head<2>()); }
Box2 grown(const Box2& b, double d) {
  return Box2(b.min() - Vector2d::Constant(d), b.max() + Vector2d::Constant(d));
}
bool overlaps(const Box2& a, const Box2& b) { return a.intersects(b); }

struct World {
  WorldKind kind = WorldKind::kFlat;
  unsigned seed = 0;
  double floor_z = 0.0;
  Box2 room;                 ///< inside the walls
  std::vector<Box3> solids;  ///< everything the map shows: floor pieces, walls, furniture, platform
  std::vector<Box3> targets;  ///< furniture and hidden solids, for paths aimed through them
  std::vector<Box3> hidden;   ///< solids inside unknown pockets: in the mesh, never in the map
  std::vector<Box3> pockets;  ///< space left with no node (voxel centres inside)
  std::optional<Ramp> ramp;
  std::optional<Box3> platform;    ///< a step, or the ramp's landing: its top is walkable
  std::optional<Box2> hole;        ///< a stairwell: no floor
  sim::TriangleMesh mesh;          ///< every solid
  sim::TriangleMesh visible_mesh;  ///< without the hidden solids
  std::shared_ptr<octomap::OcTree> map;
  std::unique_ptr<sim::MeshCollisionOracle> oracle;
  std::unique_ptr<sim::MeshCollisionOracle> visible_oracle;  ///< only with hidden solids

  /// The walkable surface's height at p, or nullopt outside the room and over the hole.
  std::optional<double> heightAt(const Vector2d& p) const {
    if (!room.contains(p)) return std::nullopt;
    if (platform && xy(*platform).contains(p)) return platform->max().z();
    if (ramp && ramp->contains(p)) return ramp->height(p.x());
    if (hole && hole->contains(p)) return std::nullopt;
    return floor_z;
  }
  std::optional<Vector3d> foot(const Vector2d& p) const {
    const auto z = heightAt(p);
    if (!z) return std::nullopt;
    return Vector3d(p.x(), p.y(), *z);
  }
};

class Rng {
 public:
  explicit Rng(unsigned seed) : gen_(seed) {}
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(gen_);
  }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(gen_); }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  Vector2d in(const Box2& b) {
    return {uniform(b.min().x(), b.max().x()), uniform(b.min().y(), b.max().y())};
  }

 private:
  std::mt19937 gen_;
};

void addSolidTo(sim::TriangleMesh& mesh, const Box3& box, const std::string& category) {
  sim::SceneObject object;
  object.category = category;
  object.bounds = box;
  mesh.addBox(box.min(), box.max(), mesh.addObject(object), object.rgb);
}

// The ramp as a closed wedge of 8 triangles (as the regression corpus builds it), outward faces.
void addRampTo(sim::TriangleMesh& mesh, const Ramp& r) {
  sim::SceneObject object;
  object.category = "ramp";
  object.bounds =
      Box3(Vector3d(r.xMin(), r.y0, r.base_z), Vector3d(r.xMax(), r.y1, r.base_z + r.rise));
  const auto id = mesh.addObject(object);
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  const auto x0 = static_cast<float>(r.x_low), x1 = static_cast<float>(r.x_high);
  const auto y0 = static_cast<float>(r.y0), y1 = static_cast<float>(r.y1);
  const auto z0 = static_cast<float>(r.base_z), z1 = static_cast<float>(r.base_z + r.rise);
  const Eigen::Vector3f v[6] = {{x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1},
                                {x0, y1, z0}, {x1, y1, z0}, {x1, y1, z1}};
  for (const auto& p : v) {
    mesh.vertices.push_back(p);
    mesh.colors.push_back(object.rgb);
  }
  const std::uint32_t faces[8][3] = {{0, 2, 1}, {3, 4, 5}, {0, 3, 5}, {0, 5, 2},
                                     {1, 2, 5}, {1, 5, 4}, {0, 1, 4}, {0, 4, 3}};
  const bool mirrored = r.x_high < r.x_low;  // a mirror image reverses the winding
  for (const auto& f : faces) {
    if (mirrored) {
      mesh.triangles.push_back({base + f[0], base + f[2], base + f[1]});
    } else {
      mesh.triangles.push_back({base + f[0], base + f[1], base + f[2]});
    }
    mesh.triangle_object.push_back(id);
  }
}

// Conservative voxelization into a dense grid over the room's volume: occupied = the closed voxel
// touches a solid (or the ramp's wedge); unknown = the voxel's centre lies in a pocket (no node
// will exist); the rest observed free.
struct VoxelGrid {
  enum : std::uint8_t { kFreeVoxel, kOccupiedVoxel, kUnknownVoxel };
  octomap::OcTreeKey k0;  ///< key of voxel (0, 0, 0)
  std::array<int, 3> n{};
  std::vector<std::uint8_t> state;
  std::uint8_t& at(int i, int j, int k) {
    return state[(static_cast<size_t>(i) * n[1] + j) * n[2] + k];
  }
  std::uint8_t at(int i, int j, int k) const {
    return state[(static_cast<size_t>(i) * n[1] + j) * n[2] + k];
  }
};

VoxelGrid rasterize(const World& w, const octomap::OcTree& tree) {
  VoxelGrid g;
  const Vector3d lo(w.room.min().x() - 0.1, w.room.min().y() - 0.1, w.floor_z - kMapDepth);
  const Vector3d hi(w.room.max().x() + 0.1, w.room.max().y() + 0.1, w.floor_z + kMapHeight);
  g.k0 = tree.coordToKey(lo.x(), lo.y(), lo.z());
  const octomap::OcTreeKey k1 = tree.coordToKey(hi.x(), hi.y(), hi.z());
  for (int a = 0; a < 3; ++a) g.n[a] = k1[a] - g.k0[a] + 1;
  g.state.assign(static_cast<size_t>(g.n[0]) * g.n[1] * g.n[2], VoxelGrid::kFreeVoxel);
  auto centre = [&](int axis, int i) {
    return tree.keyToCoord(static_cast<octomap::key_type>(g.k0[axis] + i));
  };
  // The voxel indices [first, last] along an axis whose closed voxel meets [a, b]; estimated, then
  // settled by the exact test so that no touching voxel is left out.
  auto range = [&](int axis, double a, double b, int& first, int& last) {
    const double c0 = centre(axis, 0);
    first = std::max(0, static_cast<int>(std::floor((a - kHalf - c0) / kResolution)) - 1);
    last = std::min(g.n[axis] - 1, static_cast<int>(std::ceil((b + kHalf - c0) / kResolution)) + 1);
    while (first <= last && centre(axis, first) + kHalf < a) ++first;
    while (last >= first && centre(axis, last) - kHalf > b) --last;
  };
  for (const Box3& s : w.solids) {
    int f[3], l[3];
    for (int a = 0; a < 3; ++a) range(a, s.min()[a], s.max()[a], f[a], l[a]);
    for (int i = f[0]; i <= l[0]; ++i)
      for (int j = f[1]; j <= l[1]; ++j)
        for (int k = f[2]; k <= l[2]; ++k) g.at(i, j, k) = VoxelGrid::kOccupiedVoxel;
  }
  if (w.ramp) {
    const Ramp& r = *w.ramp;
    int f[3], l[3];
    range(0, r.xMin(), r.xMax(), f[0], l[0]);
    range(1, r.y0, r.y1, f[1], l[1]);
    range(2, r.base_z, r.base_z + r.rise, f[2], l[2]);
    for (int i = f[0]; i <= l[0]; ++i) {
      // The wedge is {floor <= z <= slope(x)}: a voxel meets it iff its bottom is below the
      // slope's highest point over the voxel's x range.
      const double top = r.maxHeightOver(centre(0, i) - kHalf, centre(0, i) + kHalf);
      for (int j = f[1]; j <= l[1]; ++j)
        for (int k = f[2]; k <= l[2]; ++k) {
          if (centre(2, k) - kHalf <= top) g.at(i, j, k) = VoxelGrid::kOccupiedVoxel;
        }
    }
  }
  // What cameras standing on the floor see: never the space under it. In each column, below the
  // highest occupied voxel at the floor's level (a floor piece), nothing is observed.
  for (int i = 0; i < g.n[0]; ++i) {
    for (int j = 0; j < g.n[1]; ++j) {
      for (int k = g.n[2] - 1; k >= 0; --k) {
        if (g.at(i, j, k) != VoxelGrid::kOccupiedVoxel || centre(2, k) - kHalf > w.floor_z) continue;
        for (int below = 0; below < k; ++below) g.at(i, j, below) = VoxelGrid::kUnknownVoxel;
        break;
      }
    }
  }
  for (const Box3& p : w.pockets) {
    int f[3], l[3];
    for (int a = 0; a < 3; ++a) range(a, p.min()[a], p.max()[a], f[a], l[a]);
    for (int i = f[0]; i <= l[0]; ++i)
      for (int j = f[1]; j <= l[1]; ++j)
        for (int k = f[2]; k <= l[2]; ++k) {
          if (p.contains(Vector3d(centre(0, i), centre(1, j), centre(2, k))))
            g.at(i, j, k) = VoxelGrid::kUnknownVoxel;
        }
  }
  return g;
}

// The reference construction: every known voxel inserted as a leaf, then pruned. Slow (a few
// hundred thousand updates per world); the test builds maps with buildTopDown below and checks on
// a few worlds that both give the same voxels.
std::shared_ptr<octomap::OcTree> buildLeafByLeaf(const World& w) {
  auto tree = std::make_shared<octomap::OcTree>(kResolution);
  const VoxelGrid g = rasterize(w, *tree);
  for (int i = 0; i < g.n[0]; ++i)
    for (int j = 0; j < g.n[1]; ++j)
      for (int k = 0; k < g.n[2]; ++k) {
        const std::uint8_t s = g.at(i, j, k);
        if (s == VoxelGrid::kUnknownVoxel) continue;
        const octomap::OcTreeKey key(static_cast<octomap::key_type>(g.k0[0] + i),
                                     static_cast<octomap::key_type>(g.k0[1] + j),
                                     static_cast<octomap::key_type>(g.k0[2] + k));
        tree->updateNode(key, s == VoxelGrid::kOccupiedVoxel, true);
      }
  tree->prune();
  tree->updateInnerOccupancy();  // stale inner nodes read as free and make FCL skip occupied
                                 // subtrees
  return tree;
}

// An OcTree that can be built top down: a cube of the key space that is uniformly free or occupied
// becomes one leaf (what prune() would make of it), a wholly unknown one no node.
class TopDownOcTree : public octomap::OcTree {
 public:
  explicit TopDownOcTree(double voxel_size) : octomap::OcTree(voxel_size) {}

  void build(const VoxelGrid& g) {
    // Prefix sums of occupied and unknown voxels over the grid.
    const std::array<int, 3> m{g.n[0] + 1, g.n[1] + 1, g.n[2] + 1};
    occ_.assign(static_cast<size_t>(m[0]) * m[1] * m[2], 0);
    unk_.assign(occ_.size(), 0);
    m_ = m;
    n_ = g.n;
    for (int a = 0; a < 3; ++a) k0_[a] = g.k0[a];
    for (int i = 1; i < m[0]; ++i)
      for (int j = 1; j < m[1]; ++j)
        for (int k = 1; k < m[2]; ++k) {
          const std::uint8_t s = g.at(i - 1, j - 1, k - 1);
          for (auto* sums : {&occ_, &unk_}) {
            auto S = [&](int x, int y, int z) { return (*sums)[idx(x, y, z)]; };
            const std::int64_t own =
                sums == &occ_ ? (s == VoxelGrid::kOccupiedVoxel) : (s == VoxelGrid::kUnknownVoxel);
            (*sums)[idx(i, j, k)] = own + S(i - 1, j, k) + S(i, j - 1, k) + S(i, j, k - 1) -
                                    S(i - 1, j - 1, k) - S(i - 1, j, k - 1) - S(i, j - 1, k - 1) +
                                    S(i - 1, j - 1, k - 1);
          }
        }
    if (root == nullptr) {
      root = new octomap::OcTreeNode();
      ++tree_size;
      size_changed = true;
    }
    fill(root, 0, {0, 0, 0});
    updateInnerOccupancy();  // inner nodes: the maximum of their children, as FCL needs
  }

 private:
  size_t idx(int i, int j, int k) const { return (static_cast<size_t>(i) * m_[1] + j) * m_[2] + k; }
  std::int64_t sum(const std::vector<std::int64_t>& s, const std::array<int, 3>& lo,
                   const std::array<int, 3>& hi) const {
    // Over grid cells [lo, hi) (prefix-sum indices).
    return s[idx(hi[0], hi[1], hi[2])] - s[idx(lo[0], hi[1], hi[2])] - s[idx(hi[0], lo[1], hi[2])] -
           s[idx(hi[0], hi[1], lo[2])] + s[idx(lo[0], lo[1], hi[2])] + s[idx(lo[0], hi[1], lo[2])] +
           s[idx(hi[0], lo[1], lo[2])] - s[idx(lo[0], lo[1], lo[2])];
  }

  // node covers keys [base, base + 2^(16 - depth)) on each axis.
  void fill(octomap::OcTreeNode* node, unsigned depth, const std::array<std::int64_t, 3>& base) {
    const std::int64_t half = std::int64_t{1} << (tree_depth - 1 - depth);
    for (unsigned c = 0; c < 8; ++c) {
      const std::array<std::int64_t, 3> b{base[0] + ((c & 1) ? half : 0),
                                          base[1] + ((c & 2) ? half : 0),
                                          base[2] + ((c & 4) ? half : 0)};
      std::array<int, 3> lo{}, hi{};
      std::int64_t inside = 1;
      for (int a = 0; a < 3; ++a) {
        lo[a] = static_cast<int>(std::clamp<std::int64_t>(b[a] - k0_[a], 0, n_[a]));
        hi[a] = static_cast<int>(std::clamp<std::int64_t>(b[a] + half - k0_[a], 0, n_[a]));
        inside *= hi[a] - lo[a];
      }
      if (inside == 0) continue;  // wholly outside the observed volume: unknown
      const double total = std::pow(static_cast<double>(half), 3);
      const std::int64_t unknown = sum(unk_, lo, hi);
      const std::int64_t occupied = sum(occ_, lo, hi);
      if (unknown == inside) continue;  // unknown within the grid and beyond it: no node
      octomap::OcTreeNode* child = createNodeChild(node, c);
      if (static_cast<double>(inside) == total && unknown == 0 &&
          (occupied == 0 || occupied == inside)) {
        child->setLogOdds(occupied == 0 ? getProbMissLog()
                                        : getProbHitLog());  // a uniform cube: one leaf
        continue;
      }
      fill(child, depth + 1, b);
    }
  }

  std::vector<std::int64_t> occ_, unk_;
  std::array<int, 3> m_{}, n_{};
  std::array<std::int64_t, 3> k0_{};
};

std::shared_ptr<octomap::OcTree> voxelize(const World& w) {
  auto tree = std::make_shared<TopDownOcTree>(kResolution);
  tree->build(rasterize(w, *tree));
  return tree;
}

// Places a box of footprint `size` in `region`, clear of `avoid`; nullopt after 40 tries.
std::optional<Box2> place(Rng& rng, const Box2& region, const Vector2d& size,
                          const std::vector<Box2>& avoid) {
  for (int attempt = 0; attempt < 40; ++attempt) {
    const Box2 inner(region.min(), region.max() - size);
    if (!(inner.max().array() > inner.min().array()).all()) return std::nullopt;
    const Vector2d lo = rng.in(inner);
    const Box2 b(lo, lo + size);
    if (std::none_of(avoid.begin(), avoid.end(), [&](const Box2& a) { return overlaps(a, b); }))
      return b;
  }
  return std::nullopt;
}

Box3 lift(const Box2& b, double z0, double z1) {
  return Box3(Vector3d(b.min().x(), b.min().y(), z0), Vector3d(b.max().x(), b.max().y(), z1));
}

World makeWorld(WorldKind kind, unsigned seed) {
  Rng rng(seed);
  World w;
  w.kind = kind;
  w.seed = seed;
  // Room and grid alignment are random: nothing sits on voxel boundaries by construction.
  const Vector2d origin(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
  w.room = Box2(origin, origin + Vector2d(rng.uniform(2.6, 4.0), rng.uniform(2.6, 4.0)));
  w.floor_z = rng.uniform(-0.15, 0.15);
  const double fz = w.floor_z;
  const double top = fz + kMapHeight;
  const Box2 outer = grown(w.room, 0.1);
  std::vector<Box2> features;  // footprints furniture keeps clear of

  // Floor slab (around the hole, if any) and walls.
  if (kind == WorldKind::kHoled) {
    const Vector2d size(rng.uniform(0.5, 1.2), rng.uniform(0.5, 1.2));
    const auto hole = place(rng, grown(w.room, -0.3), size, {});
    if (hole) {
      w.hole = *hole;
      features.push_back(grown(*hole, 0.15));
    }
  }
  if (w.hole) {
    const Box2& h = *w.hole;
    w.solids.push_back(
        lift(Box2(outer.min(), Vector2d(h.min().x(), outer.max().y())), fz - 0.1, fz));
    w.solids.push_back(
        lift(Box2(Vector2d(h.max().x(), outer.min().y()), outer.max()), fz - 0.1, fz));
    w.solids.push_back(
        lift(Box2(Vector2d(h.min().x(), outer.min().y()), Vector2d(h.max().x(), h.min().y())),
             fz - 0.1, fz));
    w.solids.push_back(
        lift(Box2(Vector2d(h.min().x(), h.max().y()), Vector2d(h.max().x(), outer.max().y())),
             fz - 0.1, fz));
  } else {
    w.solids.push_back(lift(outer, fz - 0.1, fz));
  }
  w.solids.push_back(lift(Box2(outer.min(), Vector2d(w.room.min().x(), outer.max().y())), fz, top));
  w.solids.push_back(lift(Box2(Vector2d(w.room.max().x(), outer.min().y()), outer.max()), fz, top));
  w.solids.push_back(lift(Box2(Vector2d(w.room.min().x(), outer.min().y()),
                               Vector2d(w.room.max().x(), w.room.min().y())),
                          fz, top));
  w.solids.push_back(lift(Box2(Vector2d(w.room.min().x(), w.room.max().y()),
                               Vector2d(w.room.max().x(), outer.max().y())),
                          fz, top));

  if (kind == WorldKind::kStepped) {
    const Vector2d size(rng.uniform(0.8, 1.6), rng.uniform(0.8, 1.6));
    // Against a wall or free-standing in the room.
    const Box2 region = rng.chance(0.5) ? w.room : grown(w.room, -0.4);
    if (const auto b = place(rng, region, size, {})) {
      w.platform = lift(*b, fz, fz + rng.uniform(0.04, 0.15));
      w.solids.push_back(*w.platform);
      features.push_back(grown(*b, 0.15));
    }
  }
  if (kind == WorldKind::kSloped) {
    const double slope = rng.uniform(2.0, 10.0) * kPi / 180.0;
    const double length = rng.uniform(0.6, std::min(1.6, 0.19 / std::tan(slope)));
    const double width = rng.uniform(0.7, 1.4);
    const double landing = rng.uniform(0.4, 1.0);
    const Box2 region = grown(w.room, -0.05);
    if (const auto b = place(rng, region, Vector2d(length + landing, width), {})) {
      Ramp r;
      r.y0 = b->min().y();
      r.y1 = b->max().y();
      r.base_z = fz;
      r.rise = length * std::tan(slope);
      double landing_lo = 0, landing_hi = 0;
      if (rng.chance(0.5)) {  // rising towards +x
        r.x_low = b->min().x();
        r.x_high = r.x_low + length;
        landing_lo = r.x_high;
        landing_hi = b->max().x();
      } else {
        r.x_low = b->max().x();
        r.x_high = r.x_low - length;
        landing_lo = b->min().x();
        landing_hi = r.x_high;
      }
      w.ramp = r;
      w.platform = Box3(Vector3d(landing_lo, r.y0, fz), Vector3d(landing_hi, r.y1, fz + r.rise));
      w.solids.push_back(*w.platform);
      features.push_back(grown(*b, 0.15));
    }
  }

  // Furniture.
  std::vector<Box2> taken = features;
  const int furniture = rng.integer(3, 6);
  for (int f = 0; f < furniture; ++f) {
    const int type = rng.integer(0, 5);
    std::vector<Box3> parts;
    if (type == 0) {  // cabinet, sofa, wardrobe
      const Vector2d size(rng.uniform(0.3, 1.0), rng.uniform(0.3, 0.8));
      const auto b = place(rng, w.room, size, taken);
      if (!b) continue;
      parts.push_back(lift(*b, fz, std::min(top, fz + rng.uniform(0.4, 2.0))));
    } else if (type ==
               1) {  // table: thin legs under a top (a high one leaves only the legs in the way)
      const Vector2d size(rng.uniform(0.6, 1.4), rng.uniform(0.5, 0.9));
      const auto b = place(rng, w.room, size, taken);
      if (!b) continue;
      const double height = rng.chance(0.4) ? rng.uniform(1.55, 1.9) : rng.uniform(0.6, 0.8);
      const double thick = rng.uniform(0.03, 0.05);
      const double leg = rng.uniform(0.02, 0.05);
      const double inset = rng.uniform(0.0, 0.1);
      parts.push_back(lift(*b, fz + height - thick, fz + height));
      for (const double x : {b->min().x() + inset, b->max().x() - inset - leg}) {
        for (const double y : {b->min().y() + inset, b->max().y() - inset - leg}) {
          parts.push_back(
              lift(Box2(Vector2d(x, y), Vector2d(x + leg, y + leg)), fz, fz + height - thick));
        }
      }
    } else if (type == 2) {  // a pole, a coat stand: thin and alone
      const double leg = rng.uniform(0.02, 0.05);
      const auto b = place(rng, w.room, Vector2d(leg, leg), taken);
      if (!b) continue;
      parts.push_back(lift(*b, fz, fz + rng.uniform(0.3, 1.9)));
    } else if (type == 3) {  // counter: a top overhanging its base
      const Vector2d size(rng.uniform(0.6, 1.4), rng.uniform(0.5, 0.9));
      const auto b = place(rng, w.room, size, taken);
      if (!b) continue;
      const double height = rng.uniform(0.8, 1.0);
      Box2 base = *b;
      for (int a = 0; a < 2; ++a) {
        if (rng.chance(0.6)) base.min()[a] += rng.uniform(0.1, 0.3);
        if (rng.chance(0.6)) base.max()[a] -= rng.uniform(0.1, 0.3);
        if (base.max()[a] - base.min()[a] < 0.1) base.max()[a] = base.min()[a] + 0.1;
      }
      parts.push_back(lift(*b, fz + height - 0.04, fz + height));
      parts.push_back(lift(base, fz, fz + height - 0.04));
    } else if (type == 4) {  // a shelf on a wall, its bottom in the robot's reach
      const double length = rng.uniform(0.5, 1.5);
      const double depth = rng.uniform(0.2, 0.4);
      const int wall = rng.integer(0, 3);
      const Vector2d size = wall < 2 ? Vector2d(depth, length) : Vector2d(length, depth);
      Box2 region = w.room;
      if (wall == 0) region.max().x() = region.min().x() + depth;
      if (wall == 1) region.min().x() = region.max().x() - depth;
      if (wall == 2) region.max().y() = region.min().y() + depth;
      if (wall == 3) region.min().y() = region.max().y() - depth;
      const auto b = place(rng, region, size, taken);
      if (!b) continue;
      const double bottom = rng.uniform(0.3, 1.45);
      parts.push_back(lift(*b, fz + bottom, std::min(top, fz + bottom + rng.uniform(0.02, 0.3))));
    } else {  // a mat or a sill the robot steps over
      const Vector2d size(rng.uniform(0.3, 1.0), rng.uniform(0.05, 1.0));
      const auto b = place(rng, w.room, size, taken);
      if (!b) continue;
      parts.push_back(lift(*b, fz, fz + rng.uniform(0.01, 0.09)));
    }
    Box3 all = parts.front();
    for (const Box3& p : parts) {
      w.solids.push_back(p);
      all.extend(p);
    }
    taken.push_back(grown(xy(all), 0.05));
    if (type != 5) w.targets.push_back(all);
  }

  // Unknown pockets, clear of every solid but the floor, and of the hole, so that what they hide is
  // exactly the hidden solids (and observed floor never goes missing over the hole).
  const int pockets =
      kind == WorldKind::kPockets ? rng.integer(2, 4) : (rng.chance(0.3) ? rng.integer(1, 2) : 0);
  std::vector<Box2> avoid = taken;
  if (w.hole) avoid.push_back(grown(*w.hole, 0.3));
  for (int p = 0; p < pockets; ++p) {
    const Vector2d size(rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0));
    const auto b = place(rng, grown(w.room, -0.1), size, avoid);
    if (!b) continue;
    Box3 pocket;
    const bool with_floor = rng.chance(0.6);
    if (with_floor) {
      pocket = lift(*b, fz - 0.2, fz + rng.uniform(0.4, kMapHeight));
    } else {
      const double z0 = fz + rng.uniform(0.2, 1.0);
      pocket = lift(*b, z0, z0 + rng.uniform(0.3, 0.9));
    }
    w.pockets.push_back(pocket);
    avoid.push_back(grown(*b, 0.05));
    if (rng.chance(0.6)) {         // the hidden case: an obstacle whose voxels are unknown too
      const double margin = 0.05;  // every voxel touching it has its centre in the pocket
      const Box2 inner = grown(*b, -margin);
      const Vector2d s(rng.uniform(0.03, inner.sizes().x()), rng.uniform(0.03, inner.sizes().y()));
      const Vector2d lo = rng.in(Box2(inner.min(), inner.max() - s));
      const double z0 = with_floor ? fz : pocket.min().z() + margin;
      const double z1 = std::min(pocket.max().z() - margin, z0 + rng.uniform(0.15, 1.2));
      if (z1 <= z0 + 0.02) continue;
      const Box3 hidden = lift(Box2(lo, lo + s), z0, z1);
      w.hidden.push_back(hidden);
      w.targets.push_back(hidden);
    }
  }

  for (const Box3& s : w.solids) addSolidTo(w.mesh, s, "solid");
  if (w.ramp) addRampTo(w.mesh, *w.ramp);
  w.visible_mesh = w.mesh;
  for (const Box3& s : w.hidden) addSolidTo(w.mesh, s, "hidden");
  w.oracle = std::make_unique<sim::MeshCollisionOracle>(w.mesh);
  if (!w.hidden.empty())
    w.visible_oracle = std::make_unique<sim::MeshCollisionOracle>(w.visible_mesh);
  w.map = voxelize(w);
  return w;
}

std::string describeWorld(const World& w) {
  std::ostringstream out;
  out << std::setprecision(17) << kindName(w.kind) << " world, seed " << w.seed << ": room ["
      << w.room.min().transpose() << "] .. [" << w.room.max().transpose() << "], floor z "
      << w.floor_z;
  if (w.hole)
    out << ", hole [" << w.hole->min().transpose() << "] .. [" << w.hole->max().transpose() << "]";
  if (w.platform)
    out << ", platform [" << w.platform->min().transpose() << "] .. ["
        << w.platform->max().transpose() << "]";
  if (w.ramp) {
    out << ", ramp x " << w.ramp->x_low << " -> " << w.ramp->x_high << " y [" << w.ramp->y0 << ", "
        << w.ramp->y1 << "] rise " << w.ramp->rise;
  }
  out << ", " << w.solids.size() << " solids, " << w.pockets.size() << " pockets, "
      << w.hidden.size() << " hidden";
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// Paths

enum class PathKind { kRandom, kAimed, kHole, kStep, kGraze };

const char* pathKindName(PathKind kind) {
  switch (kind) {
    case PathKind::kRandom:
      return "random";
    case PathKind::kAimed:
      return "aimed through an obstacle";
    case PathKind::kHole:
      return "across a hole";
    case PathKind::kStep:
      return "up/down a step or ramp";
    case PathKind::kGraze:
      return "grazing an edge";
  }
  return "?";
}

// A polyline of `points` foot points with total length in [0.2, 3] m, from a random foot point.
std::optional<Path3> randomPath(Rng& rng, const World& w) {
  const int points = rng.integer(2, 4);
  const double total = rng.uniform(0.2, 3.0);
  std::vector<double> weights;
  double sum = 0;
  for (int i = 1; i < points; ++i) sum += weights.emplace_back(rng.uniform(0.3, 1.0));
  const auto start = w.foot(rng.in(w.room));
  if (!start) return std::nullopt;
  Path3 path{*start};
  double heading = rng.uniform(-kPi, kPi);
  for (const double weight : weights) {
    bool placed = false;
    for (int attempt = 0; attempt < 20 && !placed; ++attempt) {
      const double h = heading + rng.uniform(-0.5 * kPi, 0.5 * kPi);
      const Vector2d p =
          path.back().head<2>() + total * weight / sum * Vector2d(std::cos(h), std::sin(h));
      if (const auto f = w.foot(p)) {
        path.push_back(*f);
        heading = h;
        placed = true;
      }
    }
    if (!placed) return std::nullopt;
  }
  return path;
}

// A straight line through `centre` (with a perpendicular offset), ends on the floor on both sides,
// sometimes with a waypoint near the centre.
std::optional<Path3> pathThrough(Rng& rng, const World& w, const Vector2d& centre, double reach) {
  const double h = rng.uniform(-kPi, kPi);
  const Vector2d u(std::cos(h), std::sin(h));
  const Vector2d n(-u.y(), u.x());
  const Vector2d c = centre + rng.uniform(-0.2, 0.2) * n;
  const double d0 = rng.uniform(0.1, reach), d1 = rng.uniform(0.1, reach);
  const auto a = w.foot(c - d0 * u);
  const auto b = w.foot(c + d1 * u);
  if (!a || !b) return std::nullopt;
  Path3 path{*a};
  if (rng.chance(0.3)) {
    if (const auto m = w.foot(c + rng.uniform(-0.2, 0.2) * n)) path.push_back(*m);
  }
  path.push_back(*b);
  return path;
}

// A straight path along one side of `box` (footprint), `offset` outside it (negative: inside), from
// before one corner to beyond the other: grazing an obstacle, a hole's or a step's edge.
std::optional<Path3> pathAlong(Rng& rng, const World& w, const Box2& box, double offset) {
  const int side = rng.integer(0, 3);
  const int axis = side < 2 ? 1 : 0;  // the coordinate fixed along the path
  const int along = 1 - axis;
  const double fixed = side % 2 == 0 ? box.min()[axis] - offset : box.max()[axis] + offset;
  Vector2d a, b;
  a[axis] = b[axis] = fixed;
  a[along] = box.min()[along] - rng.uniform(-0.3, 0.6);
  b[along] = box.max()[along] + rng.uniform(-0.3, 0.6);
  if (rng.chance(0.5)) std::swap(a, b);
  // A slight angle: the edge is crossed or approached somewhere along it.
  b[axis] += rng.uniform(-0.08, 0.08);
  const auto fa = w.foot(a);
  const auto fb = w.foot(b);
  if (!fa || !fb || (*fb - *fa).norm() > 3.0 || (*fb - *fa).norm() < 0.2) return std::nullopt;
  return Path3{*fa, *fb};
}

std::pair<Path3, PathKind> makePath(Rng& rng, const World& w) {
  for (;;) {
    const double pick = rng.uniform(0.0, 1.0);
    std::optional<Path3> path;
    PathKind kind = PathKind::kRandom;
    if (pick < 0.2) {
      kind = PathKind::kGraze;
      const double r = 0.1;
      std::vector<std::pair<Box2, double>> edges;  // footprint, offset of the path from it
      for (const Box3& t : w.targets) edges.emplace_back(xy(t), r + rng.uniform(-0.03, 0.05));
      if (w.hole) edges.emplace_back(*w.hole, rng.uniform(-0.2, 0.2));
      if (w.platform) edges.emplace_back(xy(*w.platform), rng.uniform(-0.2, 0.2));
      if (w.ramp)
        edges.emplace_back(
            Box2(Vector2d(w.ramp->xMin(), w.ramp->y0), Vector2d(w.ramp->xMax(), w.ramp->y1)),
            rng.uniform(-0.2, 0.2));
      if (edges.empty()) continue;
      const auto& [box, offset] =
          edges[static_cast<size_t>(rng.integer(0, static_cast<int>(edges.size()) - 1))];
      path = pathAlong(rng, w, box, offset);
    } else if (pick < 0.4 && !w.targets.empty()) {
      kind = PathKind::kAimed;
      const Box3& t =
          w.targets[static_cast<size_t>(rng.integer(0, static_cast<int>(w.targets.size()) - 1))];
      path = pathThrough(rng, w, rng.in(xy(t)), 1.4);
    } else if (pick < 0.6 && w.hole) {
      kind = PathKind::kHole;
      path = pathThrough(rng, w, rng.in(grown(*w.hole, 0.15)), 1.5);
    } else if (pick < 0.6 && w.platform) {
      kind = PathKind::kStep;
      Box2 area = xy(*w.platform);
      if (w.ramp)
        area.extend(
            Box2(Vector2d(w.ramp->xMin(), w.ramp->y0), Vector2d(w.ramp->xMax(), w.ramp->y1)));
      // Across an edge of the step, or along the ramp and off its landing.
      path = pathThrough(rng, w, rng.in(grown(area, 0.2)), 1.2);
      if (path && std::fabs(path->front().z() - path->back().z()) < 1e-9 && rng.chance(0.7))
        path.reset();
    } else {
      path = randomPath(rng, w);
    }
    if (path) return {*path, kind};
  }
}

// ---------------------------------------------------------------------------------------------
// Judging

struct Truth {
  bool collides = false;
  std::optional<Vector3d> unsupported;
  bool bad() const { return collides || unsupported.has_value(); }
};

sim::OracleRobot oracleRobot(const RobotShape& robot) {
  return sim::OracleRobot{robot.checkedRadius(), robot.checkedBottom(), robot.checkedTop()};
}

Truth judge(const sim::MeshCollisionOracle& oracle, const Path3& path,
            const ValidatorParams& params) {
  Truth t;
  t.collides = oracle.pathCollides(path, oracleRobot(params.robot));
  t.unsupported = oracle.pathFirstUnsupported(path, params.robot.radius, params.floor_band);
  return t;
}

/// A miss class found by this test in the validator before 6634fb3, named apart so that a
/// regression says what it is (it fails the test like any other miss). The floor check then
/// accepted any occupied voxel that overlapped the footprint disc with its centre within floor_band
/// of the foot height; but the surface that made the voxel occupied may lie anywhere in it, up to a
/// voxel's diagonal outside the disc and half a voxel outside the band. So a foot point whose disc
/// just missed a hole's (or a step's) edge, or that floated up to half a voxel more than floor_band
/// above the floor, was called supported where the oracle finds no floor. A miss is of this class
/// when the oracle finds the footprint supported once its radius is grown by a voxel's diagonal and
/// its band by half a voxel, i.e. the whole disagreement fits inside one voxel. Since 6634fb3 only
/// voxels wholly inside the disc and the band count, and the class is empty.
bool floorQuantizationMiss(const sim::MeshCollisionOracle& oracle, const Path3& path,
                           const ValidatorParams& params) {
  return !oracle.pathFirstUnsupported(path, params.robot.radius + std::sqrt(2.0) * kResolution,
                                      params.floor_band + kHalf);
}

/// A false alarm the voxel map explains: a collision alarm where the robot grown by a voxel's
/// diagonal (and by max_piece_rise up and down, and three voxels down: the floor's place in its
/// voxel and the floor voxels around the foot) would touch a solid, because voxels touching a solid
/// are occupied; a support alarm where the footprint grown to the columns the validator asks about
/// (radius + a voxel + a voxel's diagonal), with the band narrowed by a voxel, finds no floor (or a
/// point beyond max_floor_deviation); or any verdict on unknown space (the policy, not geometry).
bool alarmExplained(const sim::MeshCollisionOracle& oracle, const Path3& path,
                    const ValidatorParams& params, SegmentStatus status) {
  const double diagonal = std::sqrt(3.0) * kResolution;
  switch (status) {
    case SegmentStatus::kCollision: {
      // Vertically also the piece height of climbing segments (each piece's volume spans its whole
      // height range) and the floor's place in its voxel (the body is checked from the bottom of
      // the floor voxels around the foot, which may lie a voxel lower than the foot's own).
      const double vertical = 3.0 * kResolution + params.max_piece_rise;
      const sim::OracleRobot grown_robot{params.robot.checkedRadius() + diagonal,
                                         std::max(0.0, params.robot.checkedBottom() - vertical),
                                         params.robot.checkedTop() + vertical};
      return oracle.pathCollides(path, grown_robot);
    }
    case SegmentStatus::kUnsupported: {
      const double floor_z = path.front().z();
      const bool off_floor = std::any_of(path.begin(), path.end(), [&](const Vector3d& p) {
        return std::fabs(p.z() - floor_z) > params.max_floor_deviation;
      });
      // The validator asks every voxel column nearer than radius + one voxel to hold floor, and such a
      // column's square reaches a voxel's diagonal further; a floor voxel wholly within the band may
      // hold a surface a voxel short of it.
      const double reach = params.robot.radius + kResolution + std::sqrt(2.0) * kResolution;
      return off_floor ||
             oracle.pathFirstUnsupported(path, reach, std::max(0.0, params.floor_band - kResolution)).has_value();
    }
    case SegmentStatus::kUnknown:
      return true;
    case SegmentStatus::kFree:
      return false;
  }
  return false;
}

std::string describePath(const Path3& path) {
  std::ostringstream out;
  out << std::setprecision(17) << "{\"points\": [";
  for (size_t i = 0; i < path.size(); ++i) {
    out << (i ? ", " : "") << "[" << path[i].x() << ", " << path[i].y() << ", " << path[i].z()
        << "]";
  }
  out << "]}";
  return out.str();
}

std::string describeVerdict(const PathVerdict& v) {
  std::ostringstream out;
  out << (v.collision_free ? "collision_free" : "blocked") << " [";
  for (const SegmentVerdict& s : v.segments) {
    out << (s.index ? ", " : "") << toString(s.status);
    if (s.first_hit) out << " at (" << s.first_hit->transpose() << ")";
  }
  out << "]";
  return out.str();
}

std::string describeTruth(const Truth& t) {
  std::ostringstream out;
  out << std::setprecision(17) << "oracle: " << (t.collides ? "collides" : "no contact");
  if (t.unsupported)
    out << ", unsupported at (" << t.unsupported->transpose() << ")";
  else
    out << ", supported";
  return out.str();
}

struct Tally {
  int worlds = 0;
  int paths = 0;
  int truly_bad = 0;
  int truly_free = 0;
  int hits = 0;         ///< blocked and truly bad
  int agreed_free = 0;  ///< free and truly free
  int misses = 0;       ///< free but truly bad: the validator's fault (fails the test)
  int known_floor_misses =
      0;  ///< misses of the floor-quantization class (fail too; floorQuantizationMiss)
  int policy_hidden_blind =
      0;  ///< blind-region policy: free through a hidden obstacle in the blind region
  std::map<std::string, int> false_alarms;  ///< blocked but truly free, by first blocked status
  std::map<std::string, int> paths_by_kind;
  int unexplained_alarms =
      0;                ///< false alarms of collision or support not explained by quantization
  int hidden_only = 0;  ///< truly bad only through hidden solids (the visible world is free)
  int falseAlarms() const {
    int n = 0;
    for (const auto& [k, v] : false_alarms) n += v;
    return n;
  }
};

/// Where the time goes (s), for scaling the counts.
struct Timing {
  double worlds = 0, validator = 0, oracle = 0, repairs = 0;
};
Timing g_timing;

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct RepairTally {
  int attempted = 0;
  int repaired = 0;
  int unchanged = 0;
  int failed = 0;
  int revalidation_rejects =
      0;                     ///< output reported usable that the validator rejects (fails the test)
  int verdict_not_free = 0;  ///< result.verdict not collision_free for a usable status (fails)
  int oracle_rejects = 0;  ///< output reported usable that truly collides or is unsupported (fails)
  int known_floor = 0;     ///< ... of the floor-quantization class (fail too)
  int policy_hidden_blind = 0;  ///< ... through a hidden obstacle the blind-region policy allows
};

std::string summarize(const std::string& name, const Tally& t) {
  std::ostringstream out;
  out << name << ": " << t.paths << " paths, " << t.truly_bad << " truly colliding/unsupported, "
      << t.hits << " caught, " << t.misses << " misses, " << t.known_floor_misses
      << " floor-quantization misses, " << t.hidden_only << " bad only through hidden solids ("
      << t.policy_hidden_blind << " of them let through in the blind region, by policy), "
      << t.falseAlarms() << " false alarms of " << t.truly_free << " truly free (";
  bool first = true;
  for (const auto& [k, v] : t.false_alarms) {
    out << (first ? "" : ", ") << k << " " << v;
    first = false;
  }
  out << "; " << t.unexplained_alarms << " not explained by the voxel size)";
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// The differential test

struct Judge {
  std::string name;
  std::unique_ptr<PathValidator> validator;
  Tally tally;
  RepairTally repairs;
  int repairs_this_world = 0;
  int repair_budget = 1;  ///< blocked paths per world handed to the repairer
};

// Classifies one "free" verdict against the truth; returns true when it is an unexplained miss.
enum class MissClass { kNone, kReal, kKnownFloor, kPolicyHiddenBlind };

MissClass classify(const World& w, const Path3& path, const PathValidator& validator,
                   const Truth& truth) {
  if (!truth.bad()) return MissClass::kNone;
  const ValidatorParams& params = validator.params();
  // The contact and the support halves of the truth are excused separately; a verdict is a real
  // miss unless every half that fails is excused.
  bool contact_excused = !truth.collides;
  if (truth.collides && params.unknown == UnknownSpace::kBlindRegion && w.visible_oracle) {
    // By policy unknown space in the blind region is assumed free: a hidden obstacle there is
    // allowed. Excused only when the visible world alone is contact-free (what the map shows is
    // respected) and the path does touch unknown space (the occupied policy refuses it as such).
    if (!w.visible_oracle->pathCollides(path, oracleRobot(params.robot))) {
      const auto strict = validator.withUnknown(UnknownSpace::kOccupied)->validate(path);
      contact_excused =
          std::any_of(strict.segments.begin(), strict.segments.end(),
                      [](const SegmentVerdict& s) { return s.status == SegmentStatus::kUnknown; });
    }
  }
  // Pockets keep 0.3 m from the hole, so missing floor is never the blind region's to excuse.
  const bool support_known = truth.unsupported && floorQuantizationMiss(*w.oracle, path, params);
  if (!contact_excused || (truth.unsupported && !support_known)) return MissClass::kReal;
  return support_known ? MissClass::kKnownFloor : MissClass::kPolicyHiddenBlind;
}

void checkRepair(const World& w, Judge& j, const Path3& path, const PathVerdict& verdict) {
  RepairTally& r = j.repairs;
  ++r.attempted;
  const OmplPathRepairer repairer(*j.validator, RepairParams{});
  const auto t0 = std::chrono::steady_clock::now();
  const RepairResult result = repairer.repair(path, verdict);
  g_timing.repairs += secondsSince(t0);
  if (result.status == RepairStatus::kFailed) {
    ++r.failed;
    return;
  }
  (result.status == RepairStatus::kRepaired ? r.repaired : r.unchanged)++;
  const PathVerdict again = j.validator->validate(result.points);
  if (!again.collision_free) {
    ++r.revalidation_rejects;
    ADD_FAILURE() << j.name << ": repair reported " << toString(result.status)
                  << " but the validator rejects it: " << describeWorld(w) << "\n  input "
                  << describePath(path) << "\n  output " << describePath(result.points)
                  << "\n  validator " << describeVerdict(again);
  }
  if (!result.verdict.collision_free) {
    ++r.verdict_not_free;
    ADD_FAILURE() << j.name << ": repair reported " << toString(result.status)
                  << " with a blocked verdict";
  }
  const Truth truth = judge(*w.oracle, result.points, j.validator->params());
  switch (classify(w, result.points, *j.validator, truth)) {
    case MissClass::kNone:
      break;
    case MissClass::kKnownFloor:
      ++r.known_floor;
      break;
    case MissClass::kPolicyHiddenBlind:
      ++r.policy_hidden_blind;
      break;
    case MissClass::kReal:
      ++r.oracle_rejects;
      ADD_FAILURE() << j.name << ": repair output reported " << toString(result.status)
                    << " truly collides or is unsupported: " << describeWorld(w) << "\n  input "
                    << describePath(path) << "\n  output " << describePath(result.points)
                    << "\n  validator " << describeVerdict(again) << "\n  " << describeTruth(truth);
      break;
  }
}

void judgePath(const World& w, Judge& j, const Path3& path, PathKind kind,
               std::vector<std::string>& known_log) {
  auto t0 = std::chrono::steady_clock::now();
  const PathVerdict verdict = j.validator->validate(path);
  g_timing.validator += secondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  const Truth truth = judge(*w.oracle, path, j.validator->params());
  g_timing.oracle += secondsSince(t0);
  Tally& t = j.tally;
  ++t.paths;
  ++t.paths_by_kind[pathKindName(kind)];
  (truth.bad() ? t.truly_bad : t.truly_free)++;
  if (truth.bad() && w.visible_oracle &&
      !judge(*w.visible_oracle, path, j.validator->params()).bad())
    ++t.hidden_only;
  if (!verdict.collision_free) {
    if (truth.bad()) {
      ++t.hits;
    } else {
      const SegmentStatus status = verdict.segments[*verdict.firstBlocked()].status;
      ++t.false_alarms[toString(status)];
      if (!alarmExplained(*w.oracle, path, j.validator->params(), status)) {
        ++t.unexplained_alarms;
        if (t.unexplained_alarms <= 5) {
          std::cout << "[differential] unexplained false alarm (" << j.name
                    << "): " << describeWorld(w) << "\n    path " << describePath(path)
                    << "\n    validator " << describeVerdict(verdict) << "\n";
        }
      }
    }
    if (j.repairs_this_world < j.repair_budget) {
      ++j.repairs_this_world;
      checkRepair(w, j, path, verdict);
    }
    return;
  }
  switch (classify(w, path, *j.validator, truth)) {
    case MissClass::kNone:
      ++t.agreed_free;
      break;
    case MissClass::kPolicyHiddenBlind:
      ++t.policy_hidden_blind;
      break;
    case MissClass::kKnownFloor:
      ++t.known_floor_misses;
      known_log.push_back(j.name + " " + describeWorld(w) + "\n    path " + describePath(path) +
                          "\n    validator " + describeVerdict(verdict) + "\n    " +
                          describeTruth(truth));
      break;
    case MissClass::kReal:
      ++t.misses;
      ADD_FAILURE() << j.name << " MISS: " << describeWorld(w) << "\n  path " << describePath(path)
                    << "\n  validator " << describeVerdict(verdict) << "\n  "
                    << describeTruth(truth);
      break;
  }
}

// The maps below are built top down; on a few worlds of each kind they must hold exactly the voxels
// that inserting every known voxel and pruning gives, with consistent inner nodes.
TEST(DifferentialWorlds, TopDownMapEqualsLeafByLeafInsertion) {
  for (const WorldKind kind : kKinds) {
    const World w = makeWorld(kind, 90u + static_cast<unsigned>(kind));
    const auto reference = buildLeafByLeaf(w);
    EXPECT_EQ(w.map->size(), reference->size()) << describeWorld(w);
    EXPECT_EQ(w.map->getNumLeafNodes(), reference->getNumLeafNodes()) << describeWorld(w);
    const auto a = aonav::testing::knownVoxels(*w.map);
    const auto b = aonav::testing::knownVoxels(*reference);
    EXPECT_EQ(a, b) << describeWorld(w);
    EXPECT_TRUE(aonav::testing::innerOccupancyConsistent(*w.map)) << describeWorld(w);
    size_t occupied = 0;
    for (const auto& [key, occ] : a) occupied += occ ? 1 : 0;
    EXPECT_GT(occupied, 1000u);
    EXPECT_GT(a.size() - occupied, 50000u);
  }
}

TEST(DifferentialValidatorVsOracle, NoMissesOverRandomWorlds) {
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kWorldsPerKind = 200;
  constexpr int kPathsPerWorld = 10;
  std::map<WorldKind, std::array<Tally, 2>> by_kind;
  Judge occupied{"unknown=occupied", nullptr, {}, {}, 0, 1};
  Judge blind{"unknown=blind_region", nullptr, {}, {}, 0, 1};
  std::vector<std::string> known_log;
  int worlds = 0;
  for (int i = 0; i < kWorldsPerKind; ++i) {
    for (const WorldKind kind : kKinds) {
      const unsigned seed = 1000u + 17u * static_cast<unsigned>(i) + static_cast<unsigned>(kind);
      const auto tw = std::chrono::steady_clock::now();
      const World w = makeWorld(kind, seed);
      g_timing.worlds += secondsSince(tw);
      ++worlds;
      Rng rng(seed * 7919u + 1u);
      ValidatorParams params;
      params.unknown = UnknownSpace::kOccupied;
      occupied.validator = std::make_unique<OctreePathValidator>(w.map, params);
      params.unknown = UnknownSpace::kBlindRegion;
      // The robot's viewpoint for the blind region: near a pocket in most worlds that have one, so
      // that pockets (and what they hide) fall in the blind region; else anywhere.
      Viewpoint vp;
      const bool near_pocket = !w.pockets.empty() && rng.chance(0.7);
      for (;;) {
        Vector2d q = rng.in(w.room);
        if (near_pocket) {
          const Box3& pocket = w.pockets[static_cast<size_t>(
              rng.integer(0, static_cast<int>(w.pockets.size()) - 1))];
          const double angle = rng.uniform(-kPi, kPi);
          q = xy(pocket).center() +
              rng.uniform(0.3, 1.2) * Vector2d(std::cos(angle), std::sin(angle));
        }
        if (const auto f = w.foot(q)) {
          vp.foot = *f;
          break;
        }
      }
      if (rng.chance(0.5)) vp.yaw = rng.uniform(-kPi, kPi);
      params.viewpoint = vp;
      blind.validator = std::make_unique<OctreePathValidator>(w.map, params);
      // One repair per world, the policies taking turns.
      occupied.repairs_this_world = 0;
      blind.repairs_this_world = 0;
      occupied.repair_budget = worlds % 2;
      blind.repair_budget = 1 - worlds % 2;
      const Tally before_occ = occupied.tally, before_blind = blind.tally;
      for (int p = 0; p < kPathsPerWorld; ++p) {
        const auto [path, path_kind] = makePath(rng, w);
        judgePath(w, occupied, path, path_kind, known_log);
        judgePath(w, blind, path, path_kind, known_log);
      }
      auto add = [](Tally& into, const Tally& now, const Tally& before) {
        into.paths += now.paths - before.paths;
        into.truly_bad += now.truly_bad - before.truly_bad;
        into.hits += now.hits - before.hits;
        into.misses += now.misses - before.misses;
        into.known_floor_misses += now.known_floor_misses - before.known_floor_misses;
        into.policy_hidden_blind += now.policy_hidden_blind - before.policy_hidden_blind;
        into.truly_free += now.truly_free - before.truly_free;
        into.agreed_free += now.agreed_free - before.agreed_free;
        into.unexplained_alarms += now.unexplained_alarms - before.unexplained_alarms;
        into.hidden_only += now.hidden_only - before.hidden_only;
        for (const auto& [k, v] : now.false_alarms) {
          const auto it = before.false_alarms.find(k);
          into.false_alarms[k] += v - (it == before.false_alarms.end() ? 0 : it->second);
        }
      };
      add(by_kind[kind][0], occupied.tally, before_occ);
      add(by_kind[kind][1], blind.tally, before_blind);
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[differential] " << worlds << " worlds (" << kWorldsPerKind << " per kind), "
            << kPathsPerWorld << " paths each, judged under two unknown policies, " << seconds
            << " s\n";
  for (const auto& [kind, tallies] : by_kind) {
    std::cout << "[differential]   " << kindName(kind) << ": " << summarize("occupied", tallies[0])
              << "\n";
    std::cout << "[differential]   " << kindName(kind) << ": " << summarize("blind", tallies[1])
              << "\n";
  }
  std::cout << "[differential] time: worlds " << g_timing.worlds << " s, validator "
            << g_timing.validator << " s, oracle " << g_timing.oracle << " s, repairs "
            << g_timing.repairs << " s\n[differential] paths by kind:";
  for (const auto& [k, v] : occupied.tally.paths_by_kind) std::cout << " " << k << " " << v << ";";
  std::cout << "\n";
  for (const Judge* j : {&occupied, &blind}) {
    std::cout << "[differential] " << summarize(j->name, j->tally) << "\n";
    const RepairTally& r = j->repairs;
    std::cout << "[differential] " << j->name << " repairs: " << r.attempted << " attempted, "
              << r.repaired << " repaired, " << r.unchanged << " unchanged, " << r.failed
              << " failed; " << r.revalidation_rejects << " rejected on re-validation, "
              << r.oracle_rejects << " truly bad, " << r.known_floor << " floor-quantization, "
              << r.policy_hidden_blind << " hidden-in-blind-region (policy)\n";
  }
  for (const std::string& k : known_log)
    std::cout << "[differential] floor-quantization miss: " << k << "\n";
  ::testing::Test::RecordProperty("worlds", worlds);
  ::testing::Test::RecordProperty("paths", occupied.tally.paths + blind.tally.paths);
  ::testing::Test::RecordProperty("misses", occupied.tally.misses + blind.tally.misses);
  ::testing::Test::RecordProperty(
      "known_floor_misses", occupied.tally.known_floor_misses + blind.tally.known_floor_misses);
  ::testing::Test::RecordProperty("false_alarms",
                                  occupied.tally.falseAlarms() + blind.tally.falseAlarms());
  ::testing::Test::RecordProperty("repairs_checked",
                                  occupied.repairs.attempted + blind.repairs.attempted);

  for (const Judge* j : {&occupied, &blind}) {
    const Tally& t = j->tally;
    EXPECT_EQ(t.misses, 0) << j->name;
    EXPECT_EQ(t.known_floor_misses, 0) << j->name << ": floor-quantization misses are back";
    EXPECT_EQ(j->repairs.known_floor, 0) << j->name << ": floor-quantization misses are back";
    EXPECT_EQ(j->repairs.revalidation_rejects, 0) << j->name;
    EXPECT_EQ(j->repairs.verdict_not_free, 0) << j->name;
    EXPECT_EQ(j->repairs.oracle_rejects, 0) << j->name;
    // False alarms, loosely: those of geometry stay under half of the truly free paths, and all but
    // a handful are within a voxel of a solid (or of a floor edge).
    const int geometric =
        t.falseAlarms() - (t.false_alarms.count("unknown") ? t.false_alarms.at("unknown") : 0);
    EXPECT_LT(geometric, t.truly_free / 2) << j->name;
    EXPECT_LE(t.unexplained_alarms, t.truly_free / 100) << j->name;
    // The sample must exercise both sides.
    EXPECT_GT(t.truly_bad, t.paths / 5) << j->name;
    EXPECT_GT(t.agreed_free, t.paths / 10) << j->name;
    EXPECT_GT(j->repairs.repaired, j->repairs.attempted / 10) << j->name;
  }
}

// ---------------------------------------------------------------------------------------------
// Property: repairs over random height differences (issue 10, defect 1)

// A flat room with one box between start and goal, whose foot heights are offset from the floor by
// independent uniform values in [-0.2, 0.2] m: feet float above it or sink below it.
TEST(DifferentialRepairProperty, NoUsableRepairIsRejectedOverRandomHeightDifferences) {
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kWorlds = 40;
  constexpr int kCasesPerWorld = 10;
  RepairTally tally;
  int cases = 0;
  int truly_bad_inputs = 0;
  std::map<std::string, int> by_policy;
  std::vector<std::string> known_log;
  for (int i = 0; i < kWorlds; ++i) {
    const unsigned seed = 50000u + 31u * static_cast<unsigned>(i);
    Rng rng(seed);
    World w;
    w.kind = WorldKind::kFlat;
    w.seed = seed;
    const Vector2d origin(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    w.room = Box2(origin, origin + Vector2d(rng.uniform(3.0, 4.0), rng.uniform(3.0, 4.0)));
    w.floor_z = rng.uniform(-0.15, 0.15);
    const double fz = w.floor_z;
    const Box2 outer = grown(w.room, 0.1);
    w.solids.push_back(lift(outer, fz - 0.1, fz));
    w.solids.push_back(
        lift(Box2(outer.min(), Vector2d(w.room.min().x(), outer.max().y())), fz, fz + kMapHeight));
    w.solids.push_back(
        lift(Box2(Vector2d(w.room.max().x(), outer.min().y()), outer.max()), fz, fz + kMapHeight));
    w.solids.push_back(lift(Box2(Vector2d(w.room.min().x(), outer.min().y()),
                                 Vector2d(w.room.max().x(), w.room.min().y())),
                            fz, fz + kMapHeight));
    w.solids.push_back(lift(Box2(Vector2d(w.room.min().x(), w.room.max().y()),
                                 Vector2d(w.room.max().x(), outer.max().y())),
                            fz, fz + kMapHeight));
    const Vector2d size(rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0));
    const Vector2d centre =
        w.room.center() + Vector2d(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3));
    const Box3 box =
        lift(Box2(centre - 0.5 * size, centre + 0.5 * size), fz, fz + rng.uniform(0.5, kMapHeight));
    w.solids.push_back(box);
    for (const Box3& s : w.solids) addSolidTo(w.mesh, s, "solid");
    w.oracle = std::make_unique<sim::MeshCollisionOracle>(w.mesh);
    w.map = voxelize(w);
    for (int c = 0; c < kCasesPerWorld; ++c) {
      ValidatorParams params;
      const int policy = c % 3;
      params.unknown = policy == 0 ? UnknownSpace::kOccupied : UnknownSpace::kBlindRegion;
      // Path: start and goal on opposite sides of the box, sometimes a waypoint through it.
      Path3 path;
      for (;;) {
        const double h = rng.uniform(-kPi, kPi);
        const Vector2d u(std::cos(h), std::sin(h));
        const double clear = 0.5 * size.norm() + 0.12;
        const Vector2d a = centre - rng.uniform(clear, clear + 1.0) * u;
        const Vector2d b = centre + rng.uniform(clear, clear + 1.0) * u;
        if (!grown(w.room, -0.05).contains(a) || !grown(w.room, -0.05).contains(b)) continue;
        path = {Vector3d(a.x(), a.y(), fz + rng.uniform(-0.2, 0.2))};
        if (rng.chance(0.3)) {
          const Vector2d m = centre + rng.uniform(-0.3, 0.3) * Vector2d(-u.y(), u.x());
          path.emplace_back(m.x(), m.y(), fz + rng.uniform(-0.2, 0.2));
        }
        path.emplace_back(b.x(), b.y(), fz + rng.uniform(-0.2, 0.2));
        break;
      }
      if (policy == 2) params.viewpoint = Viewpoint{path.front(), rng.uniform(-kPi, kPi)};
      by_policy[policy == 0
                    ? "occupied"
                    : (policy == 1 ? "blind_region (first point)" : "blind_region (viewpoint)")]++;
      const OctreePathValidator validator(w.map, params);
      const PathVerdict verdict = validator.validate(path);
      if (judge(*w.oracle, path, params).bad()) ++truly_bad_inputs;
      ++cases;
      ++tally.attempted;
      const RepairResult result = OmplPathRepairer(validator, RepairParams{}).repair(path, verdict);
      if (result.status == RepairStatus::kFailed) {
        ++tally.failed;
        continue;
      }
      (result.status == RepairStatus::kRepaired ? tally.repaired : tally.unchanged)++;
      const PathVerdict again = validator.validate(result.points);
      if (!again.collision_free) {
        ++tally.revalidation_rejects;
        ADD_FAILURE() << "repair reported " << toString(result.status)
                      << " but the validator rejects it: " << describeWorld(w) << "\n  input "
                      << describePath(path) << "\n  output " << describePath(result.points)
                      << "\n  validator " << describeVerdict(again);
      }
      if (!result.verdict.collision_free) {
        ++tally.verdict_not_free;
        ADD_FAILURE() << "repair reported " << toString(result.status)
                      << " with its own verdict blocked: " << describePath(result.points) << " "
                      << describeVerdict(result.verdict);
      }
      // And the truth about the output (no hidden solids here: every unknown voxel is outside the
      // room).
      const Truth truth = judge(*w.oracle, result.points, params);
      if (truth.bad()) {
        if (classify(w, result.points, validator, truth) == MissClass::kKnownFloor) {
          ++tally.known_floor;
          known_log.push_back(describeWorld(w) + "\n    input " + describePath(path) +
                              "\n    output " + describePath(result.points) + "\n    validator " +
                              describeVerdict(again) + "\n    " + describeTruth(truth));
        } else {
          ++tally.oracle_rejects;
          ADD_FAILURE() << "repair output reported " << toString(result.status)
                        << " truly collides or is unsupported: " << describeWorld(w) << "\n  input "
                        << describePath(path) << "\n  output " << describePath(result.points)
                        << "\n  validator " << describeVerdict(again) << "\n  "
                        << describeTruth(truth);
        }
      }
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[height-property] " << cases << " cases in " << kWorlds << " flat worlds (";
  bool first = true;
  for (const auto& [k, v] : by_policy) {
    std::cout << (first ? "" : ", ") << k << " " << v;
    first = false;
  }
  std::cout << "), " << truly_bad_inputs << " inputs truly bad; " << tally.repaired << " repaired, "
            << tally.unchanged << " unchanged, " << tally.failed << " failed; "
            << tally.revalidation_rejects << " rejected on re-validation, "
            << tally.verdict_not_free << " with a blocked own verdict, " << tally.oracle_rejects
            << " truly bad, " << tally.known_floor << " floor-quantization; " << seconds << " s\n";
  for (const std::string& k : known_log)
    std::cout << "[height-property] floor-quantization miss: " << k << "\n";
  ::testing::Test::RecordProperty("cases", cases);
  ::testing::Test::RecordProperty("usable", tally.repaired + tally.unchanged);
  ::testing::Test::RecordProperty("rejected_usable",
                                  tally.revalidation_rejects + tally.verdict_not_free);
  EXPECT_EQ(tally.revalidation_rejects, 0);
  EXPECT_EQ(tally.verdict_not_free, 0);
  EXPECT_EQ(tally.oracle_rejects, 0);
  EXPECT_EQ(tally.known_floor, 0) << "floor-quantization misses are back";
  EXPECT_GT(tally.repaired, cases / 10) << "the sample must contain real repairs";
}

// ---------------------------------------------------------------------------------------------
// Floor support at its edges: dense sweeps where quantization matters most

// Foot points stepping across every side and corner of a hole (2 mm apart), short paths along its
// sides, and feet floating above or sunk below the floor (2 mm apart in height), each judged alone.
TEST(DifferentialFloorEdges, SupportAcrossHoleEdgesAndAtFloatingHeights) {
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kWorlds = 12;
  Tally tally;
  std::vector<std::string> known_log;
  int worlds = 0;
  for (int i = 0; i < kWorlds; ++i) {
    const World w = makeWorld(WorldKind::kHoled, 70000u + 13u * static_cast<unsigned>(i));
    if (!w.hole) continue;
    ++worlds;
    Rng rng(w.seed);
    ValidatorParams params;
    params.unknown = UnknownSpace::kOccupied;
    const OctreePathValidator validator(w.map, params);
    auto check = [&](const Path3& path) {
      const PathVerdict verdict = validator.validate(path);
      const Truth truth = judge(*w.oracle, path, params);
      ++tally.paths;
      (truth.bad() ? tally.truly_bad : tally.truly_free)++;
      if (!verdict.collision_free) {
        if (truth.bad()) {
          ++tally.hits;
        } else {
          const SegmentStatus status = verdict.segments[*verdict.firstBlocked()].status;
          ++tally.false_alarms[toString(status)];
          if (!alarmExplained(*w.oracle, path, params, status)) ++tally.unexplained_alarms;
        }
        return;
      }
      switch (classify(w, path, validator, truth)) {
        case MissClass::kNone:
          ++tally.agreed_free;
          break;
        case MissClass::kPolicyHiddenBlind:
          ++tally.policy_hidden_blind;
          break;
        case MissClass::kKnownFloor:
          ++tally.known_floor_misses;
          if (known_log.size() < 6) {
            known_log.push_back(describeWorld(w) + "\n    path " + describePath(path) +
                                "\n    validator " + describeVerdict(verdict) + "\n    " +
                                describeTruth(truth));
          }
          break;
        case MissClass::kReal:
          ++tally.misses;
          ADD_FAILURE() << "MISS: " << describeWorld(w) << "\n  path " << describePath(path)
                        << "\n  validator " << describeVerdict(verdict) << "\n  "
                        << describeTruth(truth);
          break;
      }
    };
    const Box2& h = *w.hole;
    // Across each side, at a random place along it, from 5 cm outside to 25 cm inside the hole.
    for (int side = 0; side < 4; ++side) {
      const int axis = side < 2 ? 0 : 1;
      const double sign = side % 2 == 0 ? 1.0 : -1.0;  // into the hole
      const double edge = side % 2 == 0 ? h.min()[axis] : h.max()[axis];
      Vector2d q;
      q[1 - axis] = rng.uniform(h.min()[1 - axis] + 0.2, h.max()[1 - axis] - 0.2);
      for (double d = -0.05; d <= 0.25; d += 0.002) {
        q[axis] = edge + sign * d;
        check(Path3{Vector3d(q.x(), q.y(), w.floor_z)});
      }
      // Along the side at a random offset, 0.5 m.
      const double offset = rng.uniform(-0.05, 0.2);
      Vector2d a, b;
      a[axis] = b[axis] = edge + sign * offset;
      a[1 - axis] = rng.uniform(h.min()[1 - axis], h.center()[1 - axis]);
      b[1 - axis] = a[1 - axis] + 0.5;
      check(Path3{Vector3d(a.x(), a.y(), w.floor_z), Vector3d(b.x(), b.y(), w.floor_z)});
    }
    // Into each corner diagonally.
    for (int corner = 0; corner < 4; ++corner) {
      const Vector2d c((corner & 1) ? h.max().x() : h.min().x(),
                       (corner & 2) ? h.max().y() : h.min().y());
      const Vector2d inward =
          Vector2d((corner & 1) ? -1.0 : 1.0, (corner & 2) ? -1.0 : 1.0).normalized();
      for (double d = -0.05; d <= 0.25; d += 0.002) {
        const Vector2d q = c + d * inward;
        check(Path3{Vector3d(q.x(), q.y(), w.floor_z)});
      }
    }
    // Floating and sunk feet on open floor (clear of furniture and the hole).
    std::vector<Box2> avoid{grown(*w.hole, 0.3)};
    for (const Box3& s : w.solids) {
      if (s.max().z() > w.floor_z + 1e-9 && s.min().z() >= w.floor_z - 1e-9)
        avoid.push_back(grown(xy(s), 0.25));
    }
    for (const Box3& p : w.pockets) avoid.push_back(grown(xy(p), 0.25));
    const auto spot = place(rng, grown(w.room, -0.25), Vector2d(0.01, 0.01), avoid);
    if (!spot) continue;
    for (double dz = -0.2; dz <= 0.2; dz += 0.002) {
      check(Path3{Vector3d(spot->min().x(), spot->min().y(), w.floor_z + dz)});
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[floor-edges] " << worlds
            << " holed worlds: " << summarize("unknown=occupied", tally) << "; " << seconds
            << " s\n";
  for (const std::string& k : known_log)
    std::cout << "[floor-edges] floor-quantization miss: " << k << "\n";
  ::testing::Test::RecordProperty("floor_edge_checks", tally.paths);
  ::testing::Test::RecordProperty("floor_edge_misses", tally.misses);
  ::testing::Test::RecordProperty("floor_edge_known_misses", tally.known_floor_misses);
  EXPECT_EQ(tally.misses, 0);
  EXPECT_EQ(tally.known_floor_misses, 0) << "floor-quantization misses are back";
  EXPECT_EQ(tally.unexplained_alarms, 0);
  EXPECT_GT(tally.truly_bad, tally.paths / 4);
  // Most points here are truly unsupported since the footprint's centre must keep a radius from the
  // edge (Habitat's rule, issue 22); of the truly free ones most must pass.
  EXPECT_GT(tally.agreed_free, tally.truly_free / 2);
}

// The exact sweep against the reference most stacks use, FCL cylinders sampled along the segment
// (issue 13): on random straight segments through the worlds (half of them aimed through furniture,
// whose thin legs fall between samples), every segment a sampled check at 2, 5 or 10 cm finds
// colliding, the exact check finds colliding too (collision only, and under the shipped policy it is
// not free either); what only the exact check finds lies between the samples and is a true contact
// with an occupied voxel of the map (brute force over every occupied leaf).
TEST(DifferentialSweptVsSampledFcl, TheExactSweepFlagsEverySampledCollisionAndTheOnesBetween) {
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kWorldsPerKind = 8;
  constexpr int kSegmentsPerWorld = 40;
  const std::array<double, 3> spacings = {0.02, 0.05, 0.10};
  std::array<int, 3> sampled_hits{}, sampled_missed_by_exact{}, exact_only{}, exact_only_false{};
  int segments = 0, exact_hits = 0, shipped_missed = 0;
  for (int i = 0; i < kWorldsPerKind; ++i) {
    for (const WorldKind kind : kKinds) {
      const World w = makeWorld(kind, 90000u + 31u * static_cast<unsigned>(i) + static_cast<unsigned>(kind));
      Rng rng(w.seed);
      ValidatorParams collision_only;
      collision_only.unknown = UnknownSpace::kFree;
      collision_only.floor_check = false;
      const OctreePathValidator exact(w.map, collision_only);
      const OctreePathValidator shipped(w.map, ValidatorParams{});
      const RobotShape& robot = collision_only.robot;
      std::vector<std::unique_ptr<SampledCylinderChecker>> sampled;
      for (const double spacing : spacings) sampled.push_back(std::make_unique<SampledCylinderChecker>(w.map, robot, spacing));
      const auto boxes = aonav::testing::occupiedBoxes(*w.map);
      for (int k = 0; k < kSegmentsPerWorld; ++k) {
        const auto start = w.foot(rng.in(w.room));
        if (!start) continue;
        Vector2d end;
        if (k % 2 == 0 && !w.targets.empty()) {
          // Through a piece of furniture, past its centre by up to its own size.
          const Box3& t = w.targets[static_cast<size_t>(rng.integer(0, static_cast<int>(w.targets.size()) - 1))];
          const Vector2d c = xy(t).center();
          end = start->head<2>() + 2.0 * (c - start->head<2>()) +
                Vector2d(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3));
        } else {
          const double h = rng.uniform(-kPi, kPi);
          end = start->head<2>() + rng.uniform(0.2, 3.0) * Vector2d(std::cos(h), std::sin(h));
        }
        const Vector3d a = *start;
        const Vector3d b(end.x(), end.y(), a.z());  // level: the sampled cylinders stand at one height
        ++segments;
        const bool exact_hit = !exact.isSegmentFree(a, b);
        exact_hits += exact_hit;
        EXPECT_EQ(exact.checkSegment(a, b).status, exact_hit ? SegmentStatus::kCollision : SegmentStatus::kFree);
        for (size_t s = 0; s < spacings.size(); ++s) {
          const bool hit = sampled[s]->segmentCollides(a, b);
          sampled_hits[s] += hit;
          if (hit && !exact_hit) {
            ++sampled_missed_by_exact[s];
            ADD_FAILURE() << "FCL samples every " << spacings[s] << " m collide on " << a.transpose() << " -> "
                          << b.transpose() << " (world " << w.seed << ") but the exact sweep is free";
          }
          if (exact_hit && !hit) {
            ++exact_only[s];
            const double clearance = aonav::testing::oracleClearance(
                boxes, a, b, robot.checkedRadius(), a.z() + robot.checkedBottom(),
                a.z() + robot.checkedTop() + kContactMargin);
            if (clearance > kContactMargin + 1e-9) {
              ++exact_only_false[s];
              ADD_FAILURE() << "the exact sweep alone collides on " << a.transpose() << " -> " << b.transpose()
                            << " (world " << w.seed << "), but no occupied voxel is within its volume (clearance "
                            << clearance << " m)";
            }
          }
          if (hit && shipped.isSegmentFree(a, b)) {
            ++shipped_missed;
            ADD_FAILURE() << "the shipped policy passes " << a.transpose() << " -> " << b.transpose()
                          << ", which FCL samples find colliding";
          }
        }
      }
    }
  }
  std::cout << "[swept-vs-sampled] " << segments << " segments, exact collisions " << exact_hits;
  for (size_t s = 0; s < spacings.size(); ++s) {
    std::cout << "; every " << spacings[s] * 100 << " cm: " << sampled_hits[s] << " found, "
              << exact_only[s] << " only by the exact sweep (" << exact_only_false[s] << " not true), "
              << sampled_missed_by_exact[s] << " missed by it";
  }
  std::cout << "; " << secondsSince(t0) << " s\n";
  EXPECT_EQ(shipped_missed, 0);
  // The case matters: the worlds produce collisions, and sparse samples step over some of them.
  EXPECT_GT(sampled_hits[0], segments / 10);
  EXPECT_GT(exact_only[2], 0);
}

}  // namespace
}  // namespace aonav::planning
