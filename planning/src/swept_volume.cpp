// SPDX-License-Identifier: Apache-2.0
#include "swept_volume.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>

#include "aonav/common/geometry.hpp"
#include "octree_key_walk.hpp"

namespace aonav::planning::internal {

bool SweptVolume::blocked(const Eigen::Vector3d& a, const Eigen::Vector3d& b, SegmentStatus* status) const {
  const std::vector<SweepPiece> all = pieces(a, b);
  for (const SweepPiece& piece : all) {
    if (pieceCollides(piece)) {
      if (status != nullptr) *status = SegmentStatus::kCollision;
      return true;
    }
  }
  for (const SweepPiece& piece : all) {
    if (unknown_.pieceEntersForbidden(piece)) {
      if (status != nullptr) *status = SegmentStatus::kUnknown;
      return true;
    }
  }
  return false;
}

double SweptVolume::freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  auto blocked_at = [&](double t) { return blocked(a, a + (b - a) * t, nullptr); };
  if (!blocked_at(1.0)) return 1.0;
  if (blocked_at(0.0)) return 0.0;
  // The sweep over [0, t] grows with t, so "blocked" is monotone: bisect for its onset.
  double lo = 0.0;
  double hi = 1.0;
  const double length = (b - a).norm();
  while ((hi - lo) * length > params_.first_hit_tolerance) {
    const double mid = 0.5 * (lo + hi);
    (blocked_at(mid) ? hi : lo) = mid;
  }
  return lo;
}

// The pieces the sweep a -> b is checked in. The foot's heights (stand) are taken at samples at
// most a voxel apart, each looking at the 3 x 3 columns around it, so that the body follows the
// observed floor under every foot column the centre crosses (a step down from a platform puts it on the lower floor at once, with its
// footprint still over the platform's edge); a piece between two samples covers both samples'
// heights. Consecutive pieces are merged while the merged height range grows by at most
// max_piece_rise over the widest of its samples' own ranges: a level floor is one piece, a ramp
// pieces of max_piece_rise, a step a piece of its own.
std::vector<SweepPiece> SweptVolume::pieces(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  const double length = (b - a).head<2>().norm();
  const int n = std::max(1, static_cast<int>(std::ceil(length / res_)));
  std::vector<FootRange> ranges(static_cast<size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) ranges[static_cast<size_t>(k)] = floor_.stand(a + (b - a) * (static_cast<double>(k) / n));
  std::vector<SweepPiece> out;
  auto at = [&](int k) { return Eigen::Vector2d((a + (b - a) * (static_cast<double>(k) / n)).head<2>()); };
  int start = 0;
  double lo = std::min(ranges[0].lo, ranges[1].lo);
  double hi = std::max(ranges[0].hi, ranges[1].hi);
  double widest = std::max(ranges[0].hi - ranges[0].lo, ranges[1].hi - ranges[1].lo);
  auto close = [&](int end) {
    out.push_back({at(start), at(end), lo + params_.robot.checkedBottom(),
                      hi + params_.robot.checkedTop() + kContactMargin});
  };
  for (int k = 1; k < n; ++k) {
    const FootRange& next = ranges[static_cast<size_t>(k) + 1];
    const double merged_lo = std::min(lo, next.lo);
    const double merged_hi = std::max(hi, next.hi);
    const double merged_widest = std::max(widest, next.hi - next.lo);
    if (merged_hi - merged_lo - merged_widest <= params_.max_piece_rise + 1e-12) {
      lo = merged_lo;
      hi = merged_hi;
      widest = merged_widest;
      continue;
    }
    close(k);
    start = k;
    const FootRange& here = ranges[static_cast<size_t>(k)];
    lo = std::min(here.lo, next.lo);
    hi = std::max(here.hi, next.hi);
    widest = std::max(here.hi - here.lo, next.hi - next.lo);
  }
  close(n);
  return out;
}

// The piece's volume touches an occupied voxel (FCL against the octree) and, with sub-voxel
// evidence, the box of returns of one of the voxels it touches (a voxel without a box counts whole).
bool SweptVolume::pieceCollides(const SweepPiece& piece) const {
  if (!pieceTouchesOccupiedVoxel(piece)) return false;
  return (evidence_ == nullptr && proof_ == nullptr) || pieceTouchesEvidence(piece);
}

// A vertical cylinder swept along a straight horizontal segment is a box plus a cylinder at each end.
// FCL is asked about a shape only when a voxel it reads as occupied lies near that shape: every
// contact it reports is with such a voxel's box, so without one it would find none.
bool SweptVolume::pieceTouchesOccupiedVoxel(const SweepPiece& piece) const {
  const double radius = params_.robot.checkedRadius() + kContactMargin;
  const unsigned near = occupiedVoxelNear(piece, radius);
  if (near == 0) return false;
  const double h = piece.z_hi - piece.z_lo;
  const double zc = 0.5 * (piece.z_lo + piece.z_hi);
  const fcl::Cylinderd cylinder(radius, h);
  Transform X = Transform::Identity();
  X.translation() = Eigen::Vector3d(piece.a.x(), piece.a.y(), zc);
  if ((near & kNearStart) != 0 && collides(fcl_tree_, cylinder, X, calls_)) return true;
  const Eigen::Vector2d d = piece.b - piece.a;
  const double length = d.norm();
  if (length < 1e-9) return false;
  X.translation() = Eigen::Vector3d(piece.b.x(), piece.b.y(), zc);
  if ((near & kNearEnd) != 0 && collides(fcl_tree_, cylinder, X, calls_)) return true;
  if ((near & kNearBox) == 0) return false;
  const fcl::Boxd box(length, 2.0 * radius, h);
  const Eigen::Vector2d mid = 0.5 * (piece.a + piece.b);
  X.linear() = Eigen::AngleAxisd(std::atan2(d.y(), d.x()), Eigen::Vector3d::UnitZ()).matrix();
  X.translation() = Eigen::Vector3d(mid.x(), mid.y(), zc);
  return collides(fcl_tree_, box, X, calls_);
}

// How far (m) beyond the piece's volume a voxel FCL reads as occupied still sends the piece to FCL:
// far more than FCL's narrow-phase tolerances (GJK's 1e-6), so a voxel further off can never be
// one FCL reports a contact with.
constexpr double kFclSkin = 0.01;

// Which of the piece's three shapes (kNearStart, kNearEnd, kNearBox) have a voxel marked as
// FCL-occupied within kFclSkin of their boxes over [z_lo, z_hi]: the end cylinders' squares (side
// 2 `radius`) and the middle box's rectangle (the segment a -> b by 2 `radius`), each tested against
// a voxel's square on its own axes (the key box is the union's test, on the world axes). Every
// shape's test holds when the map cannot be addressed there (FCL decides).
unsigned SweptVolume::occupiedVoxelNear(const SweepPiece& piece, double radius) const {
  constexpr unsigned kAll = kNearStart | kNearEnd | kNearBox;
  const Eigen::Vector2d d = piece.b - piece.a;
  const double length = d.norm();
  const Eigen::Vector2d u = length < 1e-9 ? Eigen::Vector2d(1.0, 0.0) : Eigen::Vector2d(d / length);
  const Eigen::Vector2d mid = 0.5 * (piece.a + piece.b);
  const double half_length = 0.5 * length + radius + kFclSkin;
  const double half_width = radius + kFclSkin;
  const double ex = std::fabs(u.x()) * half_length + std::fabs(u.y()) * half_width;
  const double ey = std::fabs(u.y()) * half_length + std::fabs(u.x()) * half_width;
  octomap::OcTreeKey lo;
  octomap::OcTreeKey hi;
  if (!map_.coordToKeyChecked(mid.x() - ex, mid.y() - ey, piece.z_lo - kFclSkin, lo) ||
      !map_.coordToKeyChecked(mid.x() + ex, mid.y() + ey, piece.z_hi + kFclSkin, hi)) {
    return kAll;
  }
  voxels_.cover(lo, hi);
  const double half = 0.5 * res_;
  const double reach = half * (std::fabs(u.x()) + std::fabs(u.y()));  // a voxel square's half-projection
  const double box_half_length = 0.5 * length + kFclSkin;
  const double end_reach = radius + kFclSkin + half;  // an end cylinder's square grown by the skin and a voxel
  unsigned found = 0;
  // Brick by brick (whether one exists does not depend on the order): a brick with no marked voxel
  // is passed over whole, the others voxel by voxel within the box.
  constexpr unsigned b = VoxelStates::kBrickBits;
  constexpr unsigned brick_mask = VoxelStates::kBrickMask;
  for (unsigned bz = lo[2] >> b; bz <= (hi[2] >> b); ++bz) {
    for (unsigned by = lo[1] >> b; by <= (hi[1] >> b); ++by) {
      for (unsigned bx = lo[0] >> b; bx <= (hi[0] >> b); ++bx) {
        if (!voxels_.anyMarked(bx, by, bz)) continue;
        const unsigned x0 = std::max<unsigned>(lo[0], bx << b), x1 = std::min<unsigned>(hi[0], (bx << b) | brick_mask);
        const unsigned y0 = std::max<unsigned>(lo[1], by << b), y1 = std::min<unsigned>(hi[1], (by << b) | brick_mask);
        const unsigned z0 = std::max<unsigned>(lo[2], bz << b), z1 = std::min<unsigned>(hi[2], (bz << b) | brick_mask);
        for (unsigned kx = x0; kx <= x1; ++kx) {
          const double cx = map_.keyToCoord(static_cast<octomap::key_type>(kx));
          const double dx = cx - mid.x();
          for (unsigned ky = y0; ky <= y1; ++ky) {
            const double cy = map_.keyToCoord(static_cast<octomap::key_type>(ky));
            const double dy = cy - mid.y();
            const double along = std::fabs(u.x() * dx + u.y() * dy);
            const double across = std::fabs(-u.y() * dx + u.x() * dy);
            if (along > half_length + reach || across > half_width + reach) continue;
            unsigned shapes = 0;
            if (std::fabs(cx - piece.a.x()) <= end_reach && std::fabs(cy - piece.a.y()) <= end_reach) shapes |= kNearStart;
            if (std::fabs(cx - piece.b.x()) <= end_reach && std::fabs(cy - piece.b.y()) <= end_reach) shapes |= kNearEnd;
            if (along <= box_half_length + reach) shapes |= kNearBox;
            if ((shapes & ~found) == 0) continue;  // nothing new to learn from this column
            for (unsigned kz = z0; kz <= z1; ++kz) {
              if ((voxels_.at(kx, ky, kz) & kVoxelMarked) != 0) {
                found |= shapes;
                if (found == kAll) return found;
                break;
              }
            }
          }
        }
      }
    }
  }
  return found;
}

// Every occupied voxel the piece's bounding box reaches, each taken as its evidence box (or whole
// without one), against the exact swept volume (the 2D segment grown by the checked radius over
// [z_lo, z_hi]); with the depth proof, a voxel whose part in the volume is proven free does not
// count. Fails closed: a piece outside the addressable volume collides.
bool SweptVolume::pieceTouchesEvidence(const SweepPiece& piece) const {
  return anyPartOf(piece, [this](const SweepPiece& part) { return partTouchesEvidence(part); });
}

bool SweptVolume::partTouchesEvidence(const SweepPiece& part) const {
  const double radius = params_.robot.checkedRadius() + kContactMargin;
  const Eigen::Vector2d lo2 = part.a.cwiseMin(part.b).array() - radius;
  const Eigen::Vector2d hi2 = part.a.cwiseMax(part.b).array() + radius;
  octomap::OcTreeKey lo;
  octomap::OcTreeKey hi;
  if (!map_.coordToKeyChecked(lo2.x(), lo2.y(), part.z_lo, lo) || !map_.coordToKeyChecked(hi2.x(), hi2.y(), part.z_hi, hi)) {
    return true;
  }
  const double half = 0.5 * res_;
  return walkKeyBox(map_, lo, hi, [&](const octomap::OcTreeNode* leaf, const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) {
    if (leaf == nullptr || !map_.isNodeOccupied(leaf)) return false;
    for (unsigned kx = a[0]; kx <= b[0]; ++kx) {
      const double cx = map_.keyToCoord(static_cast<octomap::key_type>(kx));
      for (unsigned ky = a[1]; ky <= b[1]; ++ky) {
        const double cy = map_.keyToCoord(static_cast<octomap::key_type>(ky));
        for (unsigned kz = a[2]; kz <= b[2]; ++kz) {
          const double cz = map_.keyToCoord(static_cast<octomap::key_type>(kz));
          Eigen::Vector3d lo_c(cx - half, cy - half, cz - half), hi_c(cx + half, cy + half, cz + half);
          // A partial box (the surface may go on out of view) stands for its voxel only where the
          // policy allows unobserved space; elsewhere the voxel counts whole.
          const SubVoxelEvidence::Box* e =
              evidence_ == nullptr ? nullptr
                                   : evidence_->find(static_cast<std::uint16_t>(kx), static_cast<std::uint16_t>(ky),
                                                     static_cast<std::uint16_t>(kz));
          if (e != nullptr && (!e->partial || !unknown_.forbidsUnknown({cx, cy, cz}))) {
            lo_c = e->lo.cast<double>();
            hi_c = e->hi.cast<double>();
          }
          // The swept volume (the 2D segment grown by the radius, over [z_lo, z_hi]) meets the box.
          if (hi_c.z() >= part.z_lo && lo_c.z() <= part.z_hi &&
              segmentRectangleDistance(part.a, part.b, lo_c.head<2>(), hi_c.head<2>()) <= radius &&
              (proof_ == nullptr || !proofClears({static_cast<std::uint16_t>(kx), static_cast<std::uint16_t>(ky),
                                                   static_cast<std::uint16_t>(kz)},
                                                  part, radius))) {
            return true;
          }
        }
      }
    }
    return false;
  });
}

// The depth proof clears the voxel for this part: every sub-cell of it the swept volume meets (the
// 2D segment grown by `radius`, over [z_lo, z_hi]; touching counts) is proven free. Octants and
// their eighths are tested first, so a sub-cell is looked at only inside a cell the volume meets.
bool SweptVolume::proofClears(const std::array<std::uint16_t, 3>& key, const SweepPiece& part, double radius) const {
  const DepthProof::Mask proven = params_.provable_bound ? proof_->provable(key) : proof_->proven(key);
  auto meets = [&](int level, unsigned index) {
    const Eigen::AlignedBox3d c = proof_->cellBox(key, level, index);
    return c.max().z() >= part.z_lo && c.min().z() <= part.z_hi &&
           segmentRectangleDistance(part.a, part.b, c.min().head<2>(), c.max().head<2>()) <= radius;
  };
  for (unsigned octant = 0; octant < 8; ++octant) {
    const std::uint64_t word = proven[octant];
    if (word == ~std::uint64_t{0} || !meets(1, octant)) continue;
    for (unsigned eighth = 0; eighth < 8; ++eighth) {
      const unsigned byte = static_cast<unsigned>((word >> (8 * eighth)) & 0xffu);
      if (byte == 0xffu || !meets(2, octant * 8 + eighth)) continue;
      for (unsigned cell = 0; cell < 8; ++cell) {
        if ((byte >> cell) & 1u) continue;
        if (meets(3, (octant * 8 + eighth) * 8 + cell)) return false;
      }
    }
  }
  return true;
}

}  // namespace aonav::planning::internal
