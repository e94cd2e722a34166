// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/depth_proof.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "aonav/common/errors.hpp"

namespace aonav {

namespace {

constexpr std::int64_t kKeyOffset = 32768;  // OctoMap's tree_max_val at depth 16
constexpr double kNear = 1e-3;              // a cell must lie this far (m) in front of the camera
constexpr int kMaxWindow = 4096;            // pixels a cell's window may span (larger: try its parts)
constexpr size_t kMaxCandidates = 24;       // views tried per voxel, nearest first
constexpr std::uint64_t kAll = ~std::uint64_t{0};
constexpr double kMaxCells = 65536.0;  // sub-cells one surface box may mark (a box along a grazing face)

// Floor division of a sub-cell index by the 8 sub-cells of a voxel.
std::int64_t voxelOf(std::int64_t g) { return g >= 0 ? g / 8 : -((-g + 7) / 8); }

unsigned morton(int lx, int ly, int lz) {
  unsigned index = 0;
  for (int j = 0; j < 3; ++j) {
    index |= static_cast<unsigned>((lx >> j) & 1) << (3 * j);
    index |= static_cast<unsigned>((ly >> j) & 1) << (3 * j + 1);
    index |= static_cast<unsigned>((lz >> j) & 1) << (3 * j + 2);
  }
  return index;
}

// The sub-cells [first, first + count) of a mask (count 512, 64, 8 or 1, aligned).
bool allSet(const DepthProof::Mask& m, unsigned first, unsigned count) {
  if (count >= 64) {
    for (unsigned w = first / 64; w < (first + count) / 64; ++w) {
      if (m[w] != kAll) return false;
    }
    return true;
  }
  const std::uint64_t bits = (count == 64 ? kAll : ((std::uint64_t{1} << count) - 1)) << (first % 64);
  return (m[first / 64] & bits) == bits;
}
bool anySet(const DepthProof::Mask& m, unsigned first, unsigned count) {
  if (count >= 64) {
    for (unsigned w = first / 64; w < (first + count) / 64; ++w) {
      if (m[w] != 0) return true;
    }
    return false;
  }
  const std::uint64_t bits = ((std::uint64_t{1} << count) - 1) << (first % 64);
  return (m[first / 64] & bits) != 0;
}
void setRange(DepthProof::Mask& m, unsigned first, unsigned count) {
  if (count >= 64) {
    for (unsigned w = first / 64; w < (first + count) / 64; ++w) m[w] = kAll;
    return;
  }
  m[first / 64] |= ((std::uint64_t{1} << count) - 1) << (first % 64);
}

}  // namespace

struct DepthProof::View {
  std::vector<float> depth;
  int width = 0;
  int height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;  // where the optical axis meets the image, in pixel indices
  double cy = 0.0;
  double footprint = 0.0;  // a pixel's footprint per metre of depth: 1 / min(fx, fy)
  double max_range = 0.0;  // returns further along their ray than this prove nothing (the map's range)
  Eigen::Matrix3d R_CW;
  Eigen::Vector3d t_CW;
  Eigen::Vector3d p_WC;
  std::uint64_t serial = 0;

  size_t bytes() const { return depth.size() * sizeof(float) + sizeof(View); }

  // The rectangle (pixels) the box's 8 corners project to and their largest depth; false when a
  // corner lies within kNear of the camera's plane or behind it.
  bool project(const Eigen::AlignedBox3d& box, double& umin, double& umax, double& vmin, double& vmax,
               double& zfar) const {
    umin = vmin = std::numeric_limits<double>::infinity();
    umax = vmax = -umin;
    zfar = 0.0;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d p = R_CW * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)) + t_CW;
      if (!(p.z() > kNear)) return false;
      const double u = fx * p.x() / p.z() + cx;
      const double v = fy * p.y() / p.z() + cy;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
      zfar = std::max(zfar, p.z());
    }
    return true;
  }

  // True when this view saw through the whole box (see the class comment).
  // `spacing`: the farthest apart (m) its rays may pass through the box, at its far corner's depth
  // (z / f; see the class comment).
  bool seesThrough(const Eigen::AlignedBox3d& box, double noise, double spacing) const {
    // A quick refusal first: the pixel nearest the centre's image lies in the window, and its
    // return must lie beyond the centre by the margin too.
    const Eigen::Vector3d centre = R_CW * box.center() + t_CW;
    if (!(centre.z() > kNear) || !(centre.z() * footprint <= spacing)) return false;
    const double uc = std::round(fx * centre.x() / centre.z() + cx), vc = std::round(fy * centre.y() / centre.z() + cy);
    if (!(uc >= 0.0 && vc >= 0.0 && uc <= width - 1 && vc <= height - 1)) return false;
    const float dc = depth[static_cast<size_t>(vc) * width + static_cast<size_t>(uc)];
    if (!(dc > (centre.z() + noise) / (1.0 - footprint))) return false;
    double umin, umax, vmin, vmax, zfar;
    if (!project(box, umin, umax, vmin, vmax, zfar)) return false;
    if (!(zfar * footprint <= spacing)) return false;
    // Every ray through the box passes between the centres of pixels of this window.
    const double i0 = std::floor(umin), i1 = std::ceil(umax), j0 = std::floor(vmin), j1 = std::ceil(vmax);
    if (!(i0 >= 0.0 && j0 >= 0.0 && i1 <= width - 1 && j1 <= height - 1)) return false;
    if ((i1 - i0 + 1.0) * (j1 - j0 + 1.0) > kMaxWindow) return false;
    // The nearest return d must exceed zfar + noise + footprint * d, and lie within the map's range.
    const double need = (zfar + noise) / (1.0 - footprint);
    for (int j = static_cast<int>(j0); j <= static_cast<int>(j1); ++j) {
      const float* row = depth.data() + static_cast<size_t>(j) * width;
      const double y = (j - cy) / fy;
      for (int i = static_cast<int>(i0); i <= static_cast<int>(i1); ++i) {
        const float d = row[i];
        if (!(d > need) || std::isinf(d)) return false;  // nearer, no return, or no measurement
        const double x = (i - cx) / fx;
        if (!(d * std::sqrt(x * x + y * y + 1.0) <= max_range)) return false;
      }
    }
    return true;
  }

  // True when the box lies in front of the camera and its projection meets the image.
  bool mayContain(const Eigen::AlignedBox3d& box) const {
    double umin, umax, vmin, vmax, zfar;
    if (!project(box, umin, umax, vmin, vmax, zfar)) return false;
    return umax >= 0.0 && vmax >= 0.0 && umin <= width - 1 && vmin <= height - 1;
  }
};

DepthProof::DepthProof(double resolution, double noise, double max_range, std::size_t max_bytes,
                       double max_spacing)
    : res_(resolution), max_spacing_(max_spacing), noise_(noise), max_range_(max_range), max_bytes_(max_bytes) {
  requireParam(std::isfinite(resolution) && resolution > 0.0, "map.resolution", resolution, "must be > 0 m");
  requireParam(std::isfinite(noise) && noise >= 0.0, "map.evidence_noise", noise, "must be >= 0 m");
  requireParam(std::isfinite(max_range) && max_range > 0.0, "map.max_range", max_range, "must be > 0 m");
  requireParam(max_bytes > 0, "map.depth_proof_mb", max_bytes, "must be > 0");
  requireParam(std::isfinite(max_spacing) && max_spacing > 0.0, "max_spacing", max_spacing, "must be > 0 m");
}

DepthProof::~DepthProof() = default;

void DepthProof::addView(const DepthImage& depth, const CameraModel& camera, const Eigen::Isometry3d& X_WC) {
  const CameraIntrinsics& k = camera.intrinsics();
  AONAV_DEMAND(depth.consistent() && depth.channels == 1 && depth.width == k.width && depth.height == k.height,
               "a depth proof's view has its camera's size");
  auto view = std::make_shared<View>();
  view->depth = depth.data;
  view->width = k.width;
  view->height = k.height;
  view->fx = k.fx;
  view->fy = k.fy;
  // The pixel the optical axis meets, in the camera's own convention.
  const std::optional<Eigen::Vector2d> axis = camera.project(Eigen::Vector3d(0.0, 0.0, 1.0));
  AONAV_DEMAND(axis.has_value(), "the optical axis projects");
  view->cx = axis->x();
  view->cy = axis->y();
  view->footprint = 1.0 / std::min(k.fx, k.fy);
  view->max_range = max_range_;
  if (!(view->footprint < 0.5)) return;  // pixels of half a radian and more prove nothing
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  view->R_CW = X_CW.linear();
  view->t_CW = X_CW.translation();
  view->p_WC = X_WC.translation();
  view->serial = next_serial_++;
  bytes_ += view->bytes();
  views_.push_back(std::move(view));
  while (bytes_ > max_bytes_ && !views_.empty()) {
    bytes_ -= views_.front()->bytes();
    views_.pop_front();
  }
}

void DepthProof::markWhole(const std::array<std::uint16_t, 3>& key) {
  Marks& m = hits_[pack(key)];
  m.mask.fill(kAll);
  m.own = true;
}

void DepthProof::markSurface(const std::array<std::uint16_t, 3>& key, const Eigen::Vector3f& lo,
                             const Eigen::Vector3f& hi) {
  if (!lo.allFinite() || !hi.allFinite()) {
    markWhole(key);
    return;
  }
  hits_[pack(key)].own = true;
  const double sub = res_ / kSide;
  std::int64_t g_lo[3], g_hi[3];
  bool beyond = false;
  for (int a = 0; a < 3; ++a) {
    const std::int64_t own = static_cast<std::int64_t>(key[static_cast<size_t>(a)]) - kKeyOffset;
    const std::int64_t first = (own - kMaxReach) * kSide;
    const std::int64_t last = (own + kMaxReach) * kSide + kSide - 1;
    const double l = std::floor(static_cast<double>(lo[a]) / sub);
    const double h = std::floor(static_cast<double>(hi[a]) / sub);
    if (!(l >= static_cast<double>(first)) || !(h <= static_cast<double>(last))) beyond = true;
    g_lo[a] = std::clamp(static_cast<std::int64_t>(std::max(l, static_cast<double>(first))), first, last);
    g_hi[a] = std::clamp(static_cast<std::int64_t>(std::min(h, static_cast<double>(last))), first, last);
    if (g_hi[a] < g_lo[a]) {  // an inverted box: fail closed
      markWhole(key);
      return;
    }
  }
  if (beyond) markWhole(key);
  // A box too large to mark cell by cell (more than kMaxCells sub-cells): every voxel it reaches whole.
  double cells = 1.0;
  for (int a = 0; a < 3; ++a) cells *= static_cast<double>(g_hi[a] - g_lo[a] + 1);
  const bool coarse = cells > kMaxCells;
  // Voxel by voxel over the sub-cells the box meets: the sub-box of a voxel is the intersection of
  // three slabs, one per axis, each a precomputed mask.
  static const std::array<std::array<Mask, 64>, 3> slabs = [] {
    std::array<std::array<Mask, 64>, 3> t{};
    for (int a = 0; a < 3; ++a) {
      for (int l = 0; l < kSide; ++l) {
        for (int h = l; h < kSide; ++h) {
          Mask& m = t[static_cast<size_t>(a)][static_cast<size_t>(l * kSide + h)];
          for (int x = 0; x < kSide; ++x) {
            for (int y = 0; y < kSide; ++y) {
              for (int z = 0; z < kSide; ++z) {
                const int c = a == 0 ? x : (a == 1 ? y : z);
                if (c < l || c > h) continue;
                const unsigned i = morton(x, y, z);
                m[i / 64] |= std::uint64_t{1} << (i % 64);
              }
            }
          }
        }
      }
    }
    return t;
  }();
  for (std::int64_t vx = voxelOf(g_lo[0]); vx <= voxelOf(g_hi[0]); ++vx) {
    for (std::int64_t vy = voxelOf(g_lo[1]); vy <= voxelOf(g_hi[1]); ++vy) {
      for (std::int64_t vz = voxelOf(g_lo[2]); vz <= voxelOf(g_hi[2]); ++vz) {
        const std::int64_t v[3] = {vx, vy, vz};
        const Mask* axis[3];
        bool addressable = true;
        for (int a = 0; a < 3; ++a) {
          const int l = static_cast<int>(std::max(g_lo[a], v[a] * kSide) - v[a] * kSide);
          const int h = static_cast<int>(std::min(g_hi[a], v[a] * kSide + kSide - 1) - v[a] * kSide);
          axis[a] = &slabs[static_cast<size_t>(a)][static_cast<size_t>(l * kSide + h)];
          addressable = addressable && v[a] + kKeyOffset >= 0 && v[a] + kKeyOffset <= 65535;
        }
        if (!addressable) continue;
        if (coarse) {
          hits_[pack({static_cast<std::uint16_t>(vx + kKeyOffset), static_cast<std::uint16_t>(vy + kKeyOffset),
                      static_cast<std::uint16_t>(vz + kKeyOffset)})]
              .mask.fill(kAll);
          continue;
        }
        const std::uint64_t packed = pack({static_cast<std::uint16_t>(vx + kKeyOffset),
                                           static_cast<std::uint16_t>(vy + kKeyOffset),
                                           static_cast<std::uint16_t>(vz + kKeyOffset)});
        if (packed != last_key_ || last_mask_ == nullptr) {
          last_mask_ = &hits_[packed].mask;  // elements keep their address when the map rehashes
          last_key_ = packed;
        }
        for (size_t w = 0; w < 8; ++w) (*last_mask_)[w] |= (*axis[0])[w] & (*axis[1])[w] & (*axis[2])[w];
      }
    }
  }
}

void DepthProof::clear() {
  views_.clear();
  bytes_ = 0;
  hits_.clear();
  last_mask_ = nullptr;
  const std::lock_guard<std::mutex> lock(cache_mutex_);
  cache_.clear();
}

Eigen::AlignedBox3d DepthProof::cellBox(const std::array<std::uint16_t, 3>& key, int level, unsigned index) const {
  int p[3] = {0, 0, 0};
  for (int j = 0; j < level; ++j) {
    const unsigned octant = (index >> (3 * j)) & 7u;
    for (int a = 0; a < 3; ++a) p[a] |= static_cast<int>((octant >> a) & 1u) << j;
  }
  const double edge = res_ / static_cast<double>(1 << level);
  Eigen::Vector3d lo;
  for (int a = 0; a < 3; ++a) {
    lo[a] = static_cast<double>(static_cast<std::int64_t>(key[static_cast<size_t>(a)]) - kKeyOffset) * res_ + p[a] * edge;
  }
  return Eigen::AlignedBox3d(lo, lo + Eigen::Vector3d::Constant(edge));
}

void DepthProof::prove(const std::array<std::uint16_t, 3>& key, const Mask& hits, std::uint64_t from_serial,
                       Mask& mask) const {
  const Eigen::AlignedBox3d voxel = cellBox(key, 0, 0);
  std::vector<std::pair<double, const View*>> candidates;
  for (const auto& view : views_) {
    if (view->serial < from_serial || !view->mayContain(voxel)) continue;
    candidates.emplace_back((view->p_WC - voxel.center()).squaredNorm(), view.get());
  }
  if (candidates.empty()) return;
  std::sort(candidates.begin(), candidates.end(),
            [](const auto& a, const auto& b) { return a.first < b.first || (a.first == b.first && a.second->serial > b.second->serial); });
  if (candidates.size() > kMaxCandidates) candidates.resize(kMaxCandidates);
  // A cell at `level` (its Morton index over level * 3 bits) holds sub-cells [index << s, (index + 1) << s).
  auto visit = [&](auto&& self, int level, unsigned index) -> void {
    const unsigned shift = 3u * static_cast<unsigned>(3 - level);
    const unsigned first = index << shift;
    const unsigned count = 1u << shift;
    if (allSet(mask, first, count)) return;
    if (!anySet(hits, first, count)) {
      const Eigen::AlignedBox3d box = cellBox(key, level, index);
      for (const auto& c : candidates) {
        if (c.second->seesThrough(box, noise_, max_spacing_)) {
          setRange(mask, first, count);
          return;
        }
      }
    }
    if (level == 3) return;
    for (unsigned child = 0; child < 8; ++child) self(self, level + 1, index * 8 + child);
  };
  visit(visit, 0, 0);
}

DepthProof::Mask DepthProof::proven(const std::array<std::uint16_t, 3>& key) const {
  const std::uint64_t packed = pack(key);
  const auto hit = hits_.find(packed);
  if (hit == hits_.end() || !hit->second.own) return Mask{};
  const Mask& hits = hit->second.mask;
  Entry e;
  {
    const std::lock_guard<std::mutex> lock(cache_mutex_);
    const auto it = cache_.find(packed);
    if (it != cache_.end()) e = it->second;
  }
  for (size_t w = 0; w < e.mask.size(); ++w) e.mask[w] &= ~hits[w];
  if (e.serial < next_serial_) {
    // Outside the lock: threads proving other voxels do not wait (two proving this one agree).
    prove(key, hits, e.serial, e.mask);
    e.serial = next_serial_;
    const std::lock_guard<std::mutex> lock(cache_mutex_);
    cache_[packed] = e;
  }
  return e.mask;
}

DepthProof::Mask DepthProof::provable(const std::array<std::uint16_t, 3>& key) const {
  const auto it = hits_.find(pack(key));
  if (it == hits_.end() || !it->second.own) return Mask{};
  Mask free;
  for (size_t w = 0; w < free.size(); ++w) free[w] = ~it->second.mask[w];
  return free;
}

std::size_t DepthProof::views() const { return views_.size(); }
std::size_t DepthProof::viewBytes() const { return bytes_; }
std::size_t DepthProof::markedVoxels() const { return hits_.size(); }

DepthProof::Mask DepthProof::marked(const std::array<std::uint16_t, 3>& key) const {
  const auto it = hits_.find(pack(key));
  return it == hits_.end() ? Mask{} : it->second.mask;
}

}  // namespace aonav
