// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_validator.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <sstream>
#include <vector>

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"

namespace aonav::planning {

void RobotShape::validate() const {
  requireParam(std::isfinite(radius) && radius >= 0.01 && radius <= 5.0, "robot.radius", radius,
               "must be in [0.01, 5] m");
  requireParam(std::isfinite(height) && height > 0.0 && height <= 5.0, "robot.height", height,
               "must be in (0, 5] m");
  requireParam(std::isfinite(ground_clearance) && ground_clearance >= 0.0 &&
                   ground_clearance < height,
               "robot.ground_clearance", ground_clearance, "must be in [0, robot.height) m");
  requireParam(std::isfinite(padding) && padding >= 0.0 && padding <= 1.0, "robot.padding",
               padding, "must be in [0, 1] m");
}

UnknownSpace parseUnknownSpace(const std::string& name) {
  if (name == "free") return UnknownSpace::kFree;
  if (name == "occupied") return UnknownSpace::kOccupied;
  if (name == "blind_region") return UnknownSpace::kBlindRegion;
  throwInvalid("validator.unknown", name, "expected blind_region, occupied or free");
}

const char* toString(UnknownSpace policy) {
  switch (policy) {
    case UnknownSpace::kFree: return "free";
    case UnknownSpace::kOccupied: return "occupied";
    case UnknownSpace::kBlindRegion: return "blind_region";
  }
  return "invalid";
}

const char* toString(SegmentStatus status) {
  switch (status) {
    case SegmentStatus::kFree: return "free";
    case SegmentStatus::kCollision: return "collision";
    case SegmentStatus::kUnknown: return "unknown";
    case SegmentStatus::kUnsupported: return "unsupported";
  }
  return "invalid";
}

void ValidatorParams::validate() const {
  robot.validate();
  requireParam(std::isfinite(max_floor_deviation) && max_floor_deviation > 0.0 &&
                   max_floor_deviation <= 10.0,
               "validator.max_floor_deviation", max_floor_deviation, "must be in (0, 10] m");
  requireParam(std::isfinite(max_piece_rise) && max_piece_rise >= 1e-3 && max_piece_rise <= 1.0,
               "validator.max_piece_rise", max_piece_rise, "must be in [0.001, 1] m");
  requireParam(std::isfinite(first_hit_tolerance) && first_hit_tolerance > 0.0 &&
                   first_hit_tolerance <= 1.0,
               "validator.first_hit_tolerance", first_hit_tolerance, "must be in (0, 1] m");
  requireParam(std::isfinite(floor_band) && floor_band > 0.0 && floor_band <= 1.0, "validator.floor_band",
               floor_band, "must be in (0, 1] m");
  requireParam(std::isfinite(camera_height) && camera_height > 0.0 && camera_height <= 5.0,
               "validator.camera_height", camera_height, "must be in (0, 5] m");
  requireParam(std::isfinite(camera_vfov_deg) && camera_vfov_deg > 0.0 && camera_vfov_deg < 180.0,
               "validator.camera_vfov_deg", camera_vfov_deg, "must be in (0, 180) deg");
  if (camera_steepest_deg) {
    requireParam(std::isfinite(*camera_steepest_deg) && *camera_steepest_deg > 0.0 && *camera_steepest_deg <= 90.0,
                 "validator.camera_steepest_deg", *camera_steepest_deg, "must be in (0, 90] deg");
  }
  if (viewpoint) {
    requireParam(viewpoint->foot.allFinite(), "validator.viewpoint.foot", viewpoint->foot.transpose(),
                 "must be finite");
    requireParam(!viewpoint->yaw || std::isfinite(*viewpoint->yaw), "validator.viewpoint.yaw",
                 viewpoint->yaw.value_or(0.0), "must be finite");
  }
}

std::string describePolicy(const ValidatorParams& params) {
  std::ostringstream out;
  switch (params.unknown) {
    case UnknownSpace::kFree:
      out << "unknown space is treated as free: a free verdict proves nothing about unobserved space";
      break;
    case UnknownSpace::kOccupied:
      out << "unknown space is an obstacle everywhere";
      break;
    case UnknownSpace::kBlindRegion:
      if (!params.viewpoint) {
        out << "blind_region without a viewpoint: unknown space is an obstacle everywhere (as occupied; give the "
               "cameras' viewpoint for the blind region)";
        break;
      }
      if (!params.camera_steepest_deg) {
        out << "unknown space is an obstacle except in the cameras' blind region (|z - z_cam| > tan("
            << params.camera_vfov_deg / 2.0 << " deg) * d, d the distance along the nearest view's axis or, heading "
            << "unknown, the horizontal distance; camera " << params.camera_height << " m above the foot point";
      } else if (*params.camera_steepest_deg >= 90.0) {
        out << "unknown space is an obstacle except in the cameras' blind region above them (z - z_cam > tan("
            << params.camera_vfov_deg / 2.0 << " deg) * d, d the distance along the nearest view's axis or, heading "
            << "unknown, the horizontal distance; nothing below them: floor cameras see straight down; camera "
            << params.camera_height << " m above the foot point";
      } else {
        out << "unknown space is an obstacle except in the cameras' blind region (above them z - z_cam > tan("
            << params.camera_vfov_deg / 2.0 << " deg) * d, d the distance along the nearest view's axis or, heading "
            << "unknown, the horizontal distance; below them z_cam - z > tan(" << *params.camera_steepest_deg
            << " deg) * r, r the horizontal distance, the steepest any camera sees; camera " << params.camera_height
            << " m above the foot point";
      }
      out << " at (" << params.viewpoint->foot.x() << ", " << params.viewpoint->foot.y() << ", "
          << params.viewpoint->foot.z() << ")";
      if (params.viewpoint->yaw) {
        out << ", four views from yaw " << *params.viewpoint->yaw << " rad";
      } else {
        out << ", heading unknown: the inscribed cone";
      }
      out << ")";
      if (params.blind_scope == BlindScope::kOwnColumn) out << ", only within the robot's own column there";
      break;
  }
  if (params.floor_check) {
    out << "; " << describeSupportRule(params);
  } else {
    out << "; floor support NOT checked (validator.floor_check off): drop-offs are not detected";
  }
  return out.str();
}

UnknownSpace effectiveUnknown(const ValidatorParams& params) {
  if (params.unknown == UnknownSpace::kBlindRegion && !params.viewpoint) return UnknownSpace::kOccupied;
  return params.unknown;
}

std::string describeSupportRule(const ValidatorParams& params) {
  std::ostringstream out;
  if (!params.floor_check) return "floor support not checked (validator.floor_check off): drop-offs are not detected";
  out << "the body stands on the observed floor under each foot point: a foot within its floor voxel (the occupied "
      << "voxel of the foot's column within " << params.floor_band << " m nearest it, up to the column's highest floor "
      << "face) at its own height, a foot further off placed on that floor, at every height it may have; and the "
      << "footprint's centre keeps at least the radius (" << params.robot.radius
      << " m) from any floor gap or unobserved floor edge: every voxel column nearer than the radius plus one voxel "
      << "holds floor within " << params.floor_band << " m of the foot height";
  return out.str();
}

std::optional<size_t> PathVerdict::firstBlocked() const {
  for (const SegmentVerdict& s : segments) {
    if (s.status != SegmentStatus::kFree) return s.index;
  }
  return std::nullopt;
}

namespace {

using Transform = fcl::Transform3d;

std::shared_ptr<fcl::OcTreed> makeFclTree(const std::shared_ptr<const octomap::OcTree>& map) {
  auto tree = std::make_shared<fcl::OcTreed>(map);
  // FCL calls a node free when its log-odds <= 0 and then skips the whole subtree, which would
  // hide occupied children when the occupancy threshold is below 0.5. Make "free" mean exactly
  // "not occupied" so that no node is uncertain and every occupied subtree is visited.
  tree->setOccupancyThres(map->getOccupancyThres());
  tree->setFreeThres(std::max(1e-9, map->getOccupancyThres() - 1e-6));
  return tree;
}

bool collides(const fcl::OcTreed& tree, const fcl::CollisionGeometryd& shape,
              const Transform& X_WS, std::atomic<size_t>& counter) {
  fcl::CollisionRequestd request;
  request.num_max_contacts = 1;
  request.enable_contact = false;
  fcl::CollisionResultd result;
  counter.fetch_add(1, std::memory_order_relaxed);
  fcl::collide(&tree, Transform::Identity(), &shape, X_WS, request, result);
  return result.isCollision();
}

// One piece of a sweep: foot points a and b and the vertical extent [z_lo, z_hi] in W.
struct SweepPiece {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
  double z_lo;
  double z_hi;
};

// A segment rising more than this (m) is unsupported outright: no floor climbs that in one
// straight segment, and the piece count stays bounded.
constexpr double kMaxSegmentRise = 10.0;

// The heights the robot's foot may have at a foot point: from `lo` to `hi` (m, W). See stand().
struct FootRange {
  double lo;
  double hi;
};

enum class Floor { kSupported, kUnknown, kGap };

}  // namespace

struct OctreePathValidator::Shared {
  std::shared_ptr<const octomap::OcTree> map;
  std::shared_ptr<const SubVoxelEvidence> evidence;  // null: every occupied voxel counts whole
  std::shared_ptr<fcl::OcTreed> fcl_tree;
  // A box inside the map's bounding box, grown by kMapMargin, within the addressable volume: a point
  // in it is checkable without the exact bounds.
  Eigen::Vector3d inner_lo;
  Eigen::Vector3d inner_hi;
  // The map's bounding box grown by kMapMargin, within the addressable volume; computed on first need.
  mutable std::once_flag bounds_once;
  mutable Eigen::Vector3d lo;
  mutable Eigen::Vector3d hi;
  mutable std::atomic<size_t> collide_calls{0};

  // The addressable limit (OctoMap addresses 2^16 voxels per axis around the origin) and the margin.
  void grow(const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi, Eigen::Vector3d& out_lo,
            Eigen::Vector3d& out_hi) const {
    const Eigen::Vector3d limit = Eigen::Vector3d::Constant(32767.0 * map->getResolution());
    out_lo = (box_lo.array() - kMapMargin).max(-limit.array());
    out_hi = (box_hi.array() + kMapMargin).min(limit.array());
  }

  // Refuses a point that is not finite or lies outside the map's bounds grown by kMapMargin.
  void requireCheckable(const Eigen::Vector3d& p, const std::string& field) const;
};

namespace {

// The checks of one validator: the shared map with one set of parameters.
class Checker {
 public:
  Checker(const octomap::OcTree& map, const fcl::OcTreed& fcl_tree, std::atomic<size_t>& calls,
          const ValidatorParams& params, const SubVoxelEvidence* evidence)
      : map_(map), fcl_tree_(fcl_tree), calls_(calls), params_(params), evidence_(evidence),
        res_(map.getResolution()) {
    tan_half_vfov_ = std::tan(params.camera_vfov_deg * kPi / 360.0);
    if (params.camera_steepest_deg) {
      below_cone_ = *params.camera_steepest_deg >= 90.0
                        ? std::numeric_limits<double>::infinity()
                        : std::tan(*params.camera_steepest_deg * kPi / 180.0);
    }
    if (params.unknown == UnknownSpace::kBlindRegion && params.viewpoint) {
      camera_ = params.viewpoint->foot + Eigen::Vector3d(0, 0, params.camera_height);
      if (params.viewpoint->yaw) {
        cos_yaw_ = std::cos(*params.viewpoint->yaw);
        sin_yaw_ = std::sin(*params.viewpoint->yaw);
      }
    }
  }

  // True when some part of the voxel with centre c lies outside every view's frustum. The part
  // the views can see of a voxel on the frustum's edge is crossed by the edge rows' rays (a few mm
  // apart within the region's reach of ~1.8 m at 256 px), which would have marked it. With floor
  // cameras (below_cone_), below the cameras only the cone steeper than any camera sees is blind.
  // above_only: only the part above the cameras counts (the level views' upper frustum edges).
  bool voxelIsBlind(const Eigen::Vector3d& c, bool above_only = false) const {
    if (!camera_) return false;
    const double h = 0.5 * res_;
    const double above = c.z() + h - camera_->z();  // how far the voxel reaches above the cameras
    const double below = camera_->z() - (c.z() - h);  // and below them
    // The smallest "forward distance" over the voxel's footprint: its point nearest the camera
    // and its corners (an upper bound of the minimum for the views' pyramid, exact for the cone).
    const Eigen::Vector2d lo(c.x() - h, c.y() - h);
    const Eigen::Vector2d hi(c.x() + h, c.y() + h);
    const Eigen::Vector2d cam = camera_->head<2>();
    const Eigen::Vector2d nearest = cam.cwiseMax(lo).cwiseMin(hi);
    auto reach = [&](const Eigen::Vector2d& q) {
      const Eigen::Vector2d d = q - cam;
      if (!sin_yaw_) return d.norm();
      const double u = *cos_yaw_ * d.x() + *sin_yaw_ * d.y();
      const double v = -*sin_yaw_ * d.x() + *cos_yaw_ * d.y();
      return std::max(std::fabs(u), std::fabs(v));
    };
    double least = reach(nearest);
    for (const double x : {lo.x(), hi.x()}) {
      for (const double y : {lo.y(), hi.y()}) least = std::min(least, reach({x, y}));
    }
    // above_only: the voxel wholly above the cameras (one that straddles them is judged below too).
    if (above_only) return c.z() - h >= camera_->z() - 1e-9 && above > tan_half_vfov_ * least;
    if (above > tan_half_vfov_ * least) return true;
    if (!below_cone_) return below > tan_half_vfov_ * least;
    // The cone is round: the footprint's point nearest the cameras is where it reaches deepest.
    return !std::isinf(*below_cone_) && below > *below_cone_ * (nearest - cam).norm();
  }

  // An unobserved voxel that the policy forbids.
  bool forbidsUnknown(const Eigen::Vector3d& c) const {
    switch (params_.unknown) {
      case UnknownSpace::kFree: return false;
      case UnknownSpace::kOccupied: return true;
      case UnknownSpace::kBlindRegion:
        // Planning (kOwnColumn): below the cameras only the robot's own column; above them the
        // region as judged (see BlindScope).
        if (params_.blind_scope == BlindScope::kOwnColumn && !inOwnColumn(c)) return !voxelIsBlind(c, true);
        return !voxelIsBlind(c);
    }
    return true;
  }

  // The voxel's square comes within the robot's radius plus one voxel of the viewpoint's foot point
  // (the footprint and the floor columns its support rule asks about).
  bool inOwnColumn(const Eigen::Vector3d& c) const {
    if (!camera_) return false;
    const double h = 0.5 * res_;
    const double dx = std::max(0.0, std::fabs(c.x() - camera_->x()) - h);
    const double dy = std::max(0.0, std::fabs(c.y() - camera_->y()) - h);
    const double reach = params_.robot.checkedRadius() + res_ + kContactMargin;
    return dx * dx + dy * dy <= reach * reach;
  }

  // The foot's height standing on the observed floor: p.z when it lies within the floor's span
  // (see floorSpan), else the nearest height of the span; nullopt without observed floor.
  std::optional<double> floorTop(const Eigen::Vector3d& p) const {
    const auto span = floorSpan(p);
    if (!span) return std::nullopt;
    return std::clamp(p.z(), span->floor.lo, span->floor.hi);
  }

  // The heights the foot at p may have. The floor under it is looked for in its column and the
  // eight around it (a voxel column on a step's edge holds the step's whole riser, hiding the lower
  // floor the foot may stand on; and samples a voxel apart along a sweep see every column the centre
  // crosses): each column's surface nearest the foot, and the highest surface of the nine within the
  // band (a step's top caught in a column). The floor may lie anywhere
  // in its voxel. When those surfaces lie within a voxel of each other (a level floor, a ramp), a
  // foot whose own z lies within their span is taken at its z: the map cannot tell it from the floor
  // there; a foot further off (a path given above or below the floor) is placed on the floor. Next
  // to a level change, the foot may stand at any height of the span. "Placed on the floor" covers
  // every height from 1 mm above the lowest surface voxel's bottom face (a voxel face exactly at the
  // lowest floor's clearance is not contact) to the highest face. Without observed floor in the
  // foot's column (the blind region under the robot's own pose), the point's own z.
  FootRange stand(const Eigen::Vector3d& p) const {
    const auto span = floorSpan(p);
    if (!span) return {p.z(), p.z()};
    const bool within = p.z() >= span->floor.lo - kContactMargin - 1e-6 && p.z() <= span->floor.hi + 1e-6;
    if (span->level && within) return {p.z(), p.z()};
    return span->floor;
  }

  // The observed floor's span under foot point p (see stand), and whether it is level (its surfaces
  // within a voxel of each other); nullopt without an occupied surface voxel in the foot's column
  // within the band (or with the floor check off).
  struct FloorSpan {
    FootRange floor;
    bool level;
  };
  std::optional<FloorSpan> floorSpan(const Eigen::Vector3d& p) const {
    if (!params_.floor_check) return std::nullopt;
    const double band = params_.floor_band;
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
    if (!map_.coordToKeyChecked(p.x() - res_, p.y() - res_, p.z() - band, lo) ||
        !map_.coordToKeyChecked(p.x() + res_, p.y() + res_, p.z() + band, hi) || hi[2] + 1u > 0xFFFFu) {
      return std::nullopt;
    }
    // The answers of one check are kept: samples a voxel apart ask about the same columns.
    const octomap::OcTreeKey foot = map_.coordToKey(p.x(), p.y(), p.z());
    for (const auto& [k, v] : span_cache_) {
      if (k.x == foot[0] && k.y == foot[1] && k.z == p.z()) return v;
    }
    // The 3 x 3 columns around the foot over the band and one voxel above it, in one walk of the
    // octree (pruned leaves whole): 0 unobserved, 1 free, 2 occupied.
    const unsigned kz_count = hi[2] - lo[2] + 2u;
    octomap::OcTreeKey top = hi;
    top[2] = static_cast<octomap::key_type>(hi[2] + 1u);
    span_cells_.assign(9u * kz_count, 0);
    auto cell = [&](unsigned i, unsigned j, unsigned k) -> std::uint8_t& { return span_cells_[(i * 3u + j) * kz_count + k]; };
    walkKeyBox(lo, top, [&](const octomap::OcTreeNode* leaf, const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) {
      if (leaf == nullptr) return false;
      const std::uint8_t state = map_.isNodeOccupied(leaf) ? 2 : 1;
      for (unsigned kx = a[0]; kx <= b[0]; ++kx) {
        for (unsigned ky = a[1]; ky <= b[1]; ++ky) {
          for (unsigned kz = a[2]; kz <= b[2]; ++kz) {
            const unsigned i = kx - lo[0], j = ky - lo[1], k = kz - lo[2];
            if (i < 3 && j < 3 && k < kz_count) cell(i, j, k) = state;
          }
        }
      }
      return false;
    });
    const unsigned fi = foot[0] - lo[0];
    const unsigned fj = foot[1] - lo[1];
    bool foot_has_floor = false;
    std::optional<double> highest;
    std::optional<double> lowest;
    for (unsigned i = 0; i < 3; ++i) {
      for (unsigned j = 0; j < 3; ++j) {
        std::optional<double> nearest;  // the column's surface nearest the foot
        for (unsigned k = kz_count - 1; k-- > 0;) {  // from the top; k + 1 is the voxel above
          if (cell(i, j, k) != 2 || cell(i, j, k + 1) == 2) continue;
          const double cz = map_.keyToCoord(static_cast<octomap::key_type>(lo[2] + k));
          if (std::fabs(cz - p.z()) + 0.5 * res_ > band + 1e-9) continue;  // wholly within the band
          const double face = cz + 0.5 * res_;
          if (!highest || face > *highest) highest = face;
          if (!nearest || std::fabs(face - p.z()) < std::fabs(*nearest - p.z()) - 1e-9) nearest = face;
        }
        if (!nearest) continue;
        foot_has_floor = foot_has_floor || (i == fi && j == fj);
        lowest = lowest ? std::min(*lowest, *nearest) : *nearest;
      }
    }
    std::optional<FloorSpan> span;
    if (foot_has_floor) span = FloorSpan{{*lowest - res_ + kContactMargin, *highest}, *highest - *lowest <= res_ + 1e-6};
    if (span_cache_.size() >= kSpanCacheSize) span_cache_.erase(span_cache_.begin());
    span_cache_.emplace_back(SpanKey{foot[0], foot[1], p.z()}, span);
    return span;
  }

  // The piece's volume touches an occupied voxel (FCL against the octree) and, with sub-voxel
  // evidence, the box of returns of one of the voxels it touches (a voxel without a box counts whole).
  bool pieceCollides(const SweepPiece& piece) const {
    if (!pieceTouchesOccupiedVoxel(piece)) return false;
    return evidence_ == nullptr || pieceTouchesEvidence(piece);
  }

  // Every occupied voxel the piece's bounding box reaches, each taken as its evidence box (or whole
  // without one), against the exact swept volume (the 2D segment grown by the checked radius over
  // [z_lo, z_hi]). Fails closed: a piece outside the addressable volume collides.
  bool pieceTouchesEvidence(const SweepPiece& piece) const {
    // Long pieces in parts of at most 0.5 m, so that the voxels visited stay near the segment.
    const double length = (piece.b - piece.a).norm();
    const int parts = std::max(1, static_cast<int>(std::ceil(length / 0.5)));
    for (int i = 0; i < parts; ++i) {
      const Eigen::Vector2d p = piece.a + (piece.b - piece.a) * (static_cast<double>(i) / parts);
      const Eigen::Vector2d q = piece.a + (piece.b - piece.a) * (static_cast<double>(i + 1) / parts);
      if (partTouchesEvidence({p, q, piece.z_lo, piece.z_hi})) return true;
    }
    return false;
  }

  bool partTouchesEvidence(const SweepPiece& piece) const {
    const double radius = params_.robot.checkedRadius() + kContactMargin;
    const Eigen::Vector2d lo2 = piece.a.cwiseMin(piece.b).array() - radius;
    const Eigen::Vector2d hi2 = piece.a.cwiseMax(piece.b).array() + radius;
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
    if (!map_.coordToKeyChecked(lo2.x(), lo2.y(), piece.z_lo, lo) ||
        !map_.coordToKeyChecked(hi2.x(), hi2.y(), piece.z_hi, hi)) {
      return true;
    }
    const double half = 0.5 * res_;
    return walkKeyBox(lo, hi, [&](const octomap::OcTreeNode* leaf, const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) {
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
            const SubVoxelEvidence::Box* e = evidence_->find(static_cast<std::uint16_t>(kx), static_cast<std::uint16_t>(ky),
                                                             static_cast<std::uint16_t>(kz));
            if (e != nullptr && (!e->partial || !forbidsUnknown({cx, cy, cz}))) {
              lo_c = e->lo.cast<double>();
              hi_c = e->hi.cast<double>();
            }
            // The swept volume (the 2D segment grown by the radius, over [z_lo, z_hi]) meets the box.
            if (hi_c.z() >= piece.z_lo && lo_c.z() <= piece.z_hi &&
                segmentRectangleDistance(piece.a, piece.b, lo_c.head<2>(), hi_c.head<2>()) <= radius) {
              return true;
            }
          }
        }
      }
      return false;
    });
  }

  bool pieceTouchesOccupiedVoxel(const SweepPiece& piece) const {
    const double radius = params_.robot.checkedRadius() + kContactMargin;
    const double h = piece.z_hi - piece.z_lo;
    const double zc = 0.5 * (piece.z_lo + piece.z_hi);
    const fcl::Cylinderd cylinder(radius, h);
    Transform X = Transform::Identity();
    X.translation() = Eigen::Vector3d(piece.a.x(), piece.a.y(), zc);
    if (collides(fcl_tree_, cylinder, X, calls_)) return true;
    const Eigen::Vector2d d = piece.b - piece.a;
    const double length = d.norm();
    if (length < 1e-9) return false;
    X.translation() = Eigen::Vector3d(piece.b.x(), piece.b.y(), zc);
    if (collides(fcl_tree_, cylinder, X, calls_)) return true;
    const fcl::Boxd box(length, 2.0 * radius, h);
    const Eigen::Vector2d mid = 0.5 * (piece.a + piece.b);
    X.linear() = Eigen::AngleAxisd(std::atan2(d.y(), d.x()), Eigen::Vector3d::UnitZ()).matrix();
    X.translation() = Eigen::Vector3d(mid.x(), mid.y(), zc);
    return collides(fcl_tree_, box, X, calls_);
  }

  // True when a voxel the piece's volume overlaps is unobserved and the policy forbids it. Long
  // pieces are walked in short parts so that the voxels visited stay near the segment.
  bool pieceEntersForbiddenUnknown(const SweepPiece& piece) const {
    if (params_.unknown == UnknownSpace::kFree) return false;
    const double length = (piece.b - piece.a).norm();
    const int parts = std::max(1, static_cast<int>(std::ceil(length / 0.5)));
    for (int i = 0; i < parts; ++i) {
      const Eigen::Vector2d p = piece.a + (piece.b - piece.a) * (static_cast<double>(i) / parts);
      const Eigen::Vector2d q = piece.a + (piece.b - piece.a) * (static_cast<double>(i + 1) / parts);
      if (partEntersForbiddenUnknown(p, q, piece.z_lo, piece.z_hi)) return true;
    }
    return false;
  }

  // The pieces the sweep a -> b is checked in. The foot's heights (stand) are taken at samples at
  // most a voxel apart, each looking at the 3 x 3 columns around it, so that the body follows the
  // observed floor under every foot column the centre crosses (a step down from a platform puts it on the lower floor at once, with its
  // footprint still over the platform's edge); a piece between two samples covers both samples'
  // heights. Consecutive pieces are merged while the merged height range grows by at most
  // max_piece_rise over the widest of its samples' own ranges: a level floor is one piece, a ramp
  // pieces of max_piece_rise, a step a piece of its own.
  std::vector<SweepPiece> sweepPieces(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
    const double length = (b - a).head<2>().norm();
    const int n = std::max(1, static_cast<int>(std::ceil(length / res_)));
    std::vector<FootRange> ranges(static_cast<size_t>(n) + 1);
    for (int k = 0; k <= n; ++k) ranges[static_cast<size_t>(k)] = stand(a + (b - a) * (static_cast<double>(k) / n));
    std::vector<SweepPiece> pieces;
    auto at = [&](int k) { return Eigen::Vector2d((a + (b - a) * (static_cast<double>(k) / n)).head<2>()); };
    int start = 0;
    double lo = std::min(ranges[0].lo, ranges[1].lo);
    double hi = std::max(ranges[0].hi, ranges[1].hi);
    double widest = std::max(ranges[0].hi - ranges[0].lo, ranges[1].hi - ranges[1].lo);
    auto close = [&](int end) {
      pieces.push_back({at(start), at(end), lo + params_.robot.checkedBottom(),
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
    return pieces;
  }

  bool volumeBlocked(const Eigen::Vector3d& a, const Eigen::Vector3d& b, SegmentStatus* status) const {
    const std::vector<SweepPiece> pieces = sweepPieces(a, b);
    for (const SweepPiece& piece : pieces) {
      if (pieceCollides(piece)) {
        if (status != nullptr) *status = SegmentStatus::kCollision;
        return true;
      }
    }
    for (const SweepPiece& piece : pieces) {
      if (pieceEntersForbiddenUnknown(piece)) {
        if (status != nullptr) *status = SegmentStatus::kUnknown;
        return true;
      }
    }
    return false;
  }

  // Largest t such that the volume swept over a -> a + t (b - a) is not blocked.
  double volumeFreeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
    auto blocked = [&](double t) { return volumeBlocked(a, a + (b - a) * t, nullptr); };
    if (!blocked(1.0)) return 1.0;
    if (blocked(0.0)) return 0.0;
    // The sweep over [0, t] grows with t, so "blocked" is monotone: bisect for its onset.
    double lo = 0.0;
    double hi = 1.0;
    const double length = (b - a).norm();
    while ((hi - lo) * length > params_.first_hit_tolerance) {
      const double mid = 0.5 * (lo + hi);
      (blocked(mid) ? hi : lo) = mid;
    }
    return lo;
  }

  // The floor under the robot's footprint at foot point p, Habitat's rule: the centre keeps at least
  // robot.radius from any floor gap or forbidden unobserved floor. Every voxel column whose square
  // comes nearer than radius + one voxel to p (a floor voxel may hold the floor's edge anywhere
  // inside it, so one voxel more) must hold floor: an occupied voxel wholly within the band that does
  // not hang over observed free space (overObservedFreeSpace), or an unobserved one there the
  // policy allows. A column with neither is a gap, unless an unobserved
  // voxel touching the band that the policy forbids is in it (then kUnknown). Any gap makes the
  // answer kGap, else any forbidden column kUnknown, else kSupported; the order the voxels are
  // looked at does not matter. The octree is walked once over the key box, pruned leaves whole.
  Floor floorAt(const Eigen::Vector3d& p) const {
    if (!params_.floor_check) return Floor::kSupported;
    const double reach = params_.robot.radius + res_;
    const double band = params_.floor_band;
    const double half = 0.5 * res_;
    FloorBox& box = floor_box_;
    if (!map_.coordToKeyChecked(p.x() - reach, p.y() - reach, p.z() - band - half, box.lo) ||
        !map_.coordToKeyChecked(p.x() + reach, p.y() + reach, p.z() + band + half, box.hi)) {
      return params_.unknown == UnknownSpace::kFree ? Floor::kSupported : Floor::kUnknown;
    }
    const unsigned nx = box.hi[0] - box.lo[0] + 1u;
    const unsigned ny = box.hi[1] - box.lo[1] + 1u;
    const unsigned nz = box.hi[2] - box.lo[2] + 1u;
    // Columns: 0 not asked about, 1 asked and no floor seen yet, 2 holds floor. Strictly nearer than
    // the reach: a column whose square lies exactly a reach away is not asked about.
    box.column.assign(static_cast<size_t>(nx) * ny, 0);
    box.forbidden.assign(static_cast<size_t>(nx) * ny, 0);
    box.cx.resize(nx);
    box.cy.resize(ny);
    for (unsigned i = 0; i < nx; ++i) box.cx[i] = map_.keyToCoord(static_cast<octomap::key_type>(box.lo[0] + i));
    for (unsigned j = 0; j < ny; ++j) box.cy[j] = map_.keyToCoord(static_cast<octomap::key_type>(box.lo[1] + j));
    for (unsigned i = 0; i < nx; ++i) {
      const double near_x = std::max(0.0, std::fabs(box.cx[i] - p.x()) - half);
      for (unsigned j = 0; j < ny; ++j) {
        const double near_y = std::max(0.0, std::fabs(box.cy[j] - p.y()) - half);
        if (near_x * near_x + near_y * near_y < reach * reach - 1e-12) box.column[i * ny + j] = 1;
      }
    }
    // Heights: 0 wholly outside the band, 1 overlapping it, 2 wholly inside it. Voxel centres are
    // OctoMap's float coordinates (keyToCoord of a key).
    box.z_band.assign(nz, 0);
    box.cz.resize(nz);
    for (unsigned k = 0; k < nz; ++k) {
      const float cz = static_cast<float>(map_.keyToCoord(static_cast<octomap::key_type>(box.lo[2] + k)));
      const double dz = std::fabs(cz - p.z());
      box.cz[k] = cz;
      if (dz - half > band) continue;
      box.z_band[k] = dz + half <= band + 1e-9 ? 2 : 1;
    }
    walkKeyBox(box.lo, box.hi, [&](const octomap::OcTreeNode* leaf, const octomap::OcTreeKey& lo,
                                   const octomap::OcTreeKey& hi) {
      if (leaf != nullptr && !map_.isNodeOccupied(leaf)) return false;  // observed free: no floor
      for (unsigned kx = lo[0]; kx <= hi[0]; ++kx) {
        const unsigned i = kx - box.lo[0];
        for (unsigned ky = lo[1]; ky <= hi[1]; ++ky) {
          const unsigned j = ky - box.lo[1];
          std::uint8_t& column = box.column[i * ny + j];
          if (column != 1) continue;  // not asked about, or floor already found
          for (unsigned kz = lo[2]; kz <= hi[2] && column == 1; ++kz) {
            const unsigned k = kz - box.lo[2];
            const int height = box.z_band[k];
            if (height == 0) continue;
            if (leaf != nullptr) {
              // Occupied floor wholly inside the band, unless it hangs over observed free space: a
              // sliver of a wall's face at a pit's rim, seen by rays that went on below it.
              if (height == 2 && !overObservedFreeSpace(kx, ky, kz)) column = 2;
              continue;
            }
            if (forbidsUnknown(floorVoxelCentre(i, j, k))) {
              box.forbidden[i * ny + j] = 1;
            } else if (height == 2) {
              // Unobserved floor the policy lets the robot assume (under blind_region: in the blind
              // region, also below a mouth seen through: a step down and a stairwell look alike there).
              column = 2;
            }
          }
        }
      }
      return false;
    });
    bool unknown = false;
    for (size_t c = 0; c < box.column.size(); ++c) {
      if (box.column[c] != 1) continue;
      if (box.forbidden[c] == 0) return Floor::kGap;
      unknown = true;
    }
    return unknown ? Floor::kUnknown : Floor::kSupported;
  }

  // The occupied voxels stacked from key (kx, ky, kz) down end over two observed free voxels: a
  // wall's face hanging over space rays went through (a pit's rim seen from above), not a floor,
  // which no ray passes under. One free voxel is not enough: a floor whose top lies on a voxel face
  // can leave a ray's rounding free right under its hits. A stack deeper than the band counts.
  bool overObservedFreeSpace(unsigned kx, unsigned ky, unsigned kz) const {
    const unsigned deepest = static_cast<unsigned>(std::ceil(params_.floor_band / res_)) + 1u;
    auto at = [&](unsigned z) {
      return map_.search(octomap::OcTreeKey(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky),
                                            static_cast<octomap::key_type>(z)));
    };
    for (unsigned z = kz, steps = 0; z >= 2 && steps <= deepest; --z, ++steps) {
      const octomap::OcTreeNode* below = at(z - 1);
      if (below == nullptr) return false;  // unobserved under it: a floor seen from above
      if (map_.isNodeOccupied(below)) continue;
      const octomap::OcTreeNode* further = at(z - 2);
      return further != nullptr && !map_.isNodeOccupied(further);
    }
    return false;
  }

  // Walks the floor from a to b at most every robot.radius / 2: the first t at which it fails
  // (within first_hit_tolerance) and how, or nullopt when supported all along.
  std::optional<std::pair<double, Floor>> floorFailure(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
    const double length = (b - a).head<2>().norm();
    const double spacing = 0.5 * params_.robot.radius;
    const int steps = std::max(1, static_cast<int>(std::ceil(length / spacing)));
    auto at = [&](double t) { return Eigen::Vector3d(a + (b - a) * t); };
    double previous = 0.0;
    for (int k = 0; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      const Floor f = floorAt(at(t));
      if (f == Floor::kSupported) {
        previous = t;
        continue;
      }
      if (k == 0 || length < 1e-9) return std::make_pair(0.0, f);
      double lo = previous;
      double hi = t;
      Floor failure = f;
      while ((hi - lo) * length > params_.first_hit_tolerance) {
        const double mid = 0.5 * (lo + hi);
        const Floor m = floorAt(at(mid));
        if (m == Floor::kSupported) {
          lo = mid;
        } else {
          hi = mid;
          failure = m;
        }
      }
      return std::make_pair(hi, failure);
    }
    return std::nullopt;
  }

  const ValidatorParams& params() const { return params_; }

 private:
  // Scratch of floorAt, reused across the samples of one call.
  struct FloorBox {
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
    std::vector<std::uint8_t> column;
    std::vector<std::uint8_t> forbidden;
    std::vector<std::uint8_t> z_band;
    std::vector<double> cx;
    std::vector<double> cy;
    std::vector<float> cz;
  };

  // The centre of floor voxel (i, j, k) of floor_box_ as OctoMap's float coordinates give it.
  Eigen::Vector3d floorVoxelCentre(unsigned i, unsigned j, unsigned k) const {
    return {static_cast<float>(floor_box_.cx[i]), static_cast<float>(floor_box_.cy[j]), floor_box_.cz[k]};
  }

  // Calls visit(leaf, lo, hi) for every part of the key box [box_lo, box_hi] that one tree node
  // decides: an observed leaf (possibly pruned, covering many voxels), or nullptr for a cube the tree
  // has no node for (unobserved). [lo, hi] is that part's key box. Stops, returning true, as soon as
  // visit does.
  template <typename Visit>
  bool walkKeyBox(const octomap::OcTreeKey& box_lo, const octomap::OcTreeKey& box_hi, Visit&& visit) const {
    const octomap::OcTreeNode* root = map_.getRoot();
    if (root == nullptr) return visit(nullptr, box_lo, box_hi);
    if (!map_.nodeHasChildren(root)) return visit(root, box_lo, box_hi);
    return walkNode(root, 0, 0, 0, 0, box_lo, box_hi, visit);
  }

  // Node at `depth` whose key box starts at (x0, y0, z0).
  template <typename Visit>
  bool walkNode(const octomap::OcTreeNode* node, unsigned depth, unsigned x0, unsigned y0, unsigned z0,
                const octomap::OcTreeKey& box_lo, const octomap::OcTreeKey& box_hi, Visit& visit) const {
    const unsigned tree_depth = map_.getTreeDepth();
    const unsigned child_span = 1u << (tree_depth - depth - 1);
    for (unsigned c = 0; c < 8; ++c) {
      const unsigned origin[3] = {x0 + ((c & 1u) ? child_span : 0u), y0 + ((c & 2u) ? child_span : 0u),
                                  z0 + ((c & 4u) ? child_span : 0u)};
      octomap::OcTreeKey lo;
      octomap::OcTreeKey hi;
      bool overlaps = true;
      for (int axis = 0; axis < 3 && overlaps; ++axis) {
        const unsigned l = std::max<unsigned>(origin[axis], box_lo[axis]);
        const unsigned h = std::min<unsigned>(origin[axis] + child_span - 1u, box_hi[axis]);
        overlaps = l <= h;
        lo[axis] = static_cast<octomap::key_type>(l);
        hi[axis] = static_cast<octomap::key_type>(h);
      }
      if (!overlaps) continue;
      if (!map_.nodeChildExists(node, c)) {
        if (visit(nullptr, lo, hi)) return true;
        continue;
      }
      const octomap::OcTreeNode* child = map_.getNodeChild(node, c);
      if (depth + 1 >= tree_depth || !map_.nodeHasChildren(child)) {
        if (visit(child, lo, hi)) return true;
        continue;
      }
      if (walkNode(child, depth + 1, origin[0], origin[1], origin[2], box_lo, box_hi, visit)) return true;
    }
    return false;
  }

  // The voxel keys of one query and the sweep they must touch.
  struct UnknownQuery {
    Eigen::Vector2d a;
    Eigen::Vector2d b;
    double radius;
    octomap::OcTreeKey lo;
    octomap::OcTreeKey hi;
  };

  // True when a voxel of the part's sweep (the 2D segment a -> b grown by the checked radius, z in
  // [z_lo, z_hi]) is unobserved and forbidden. The octree is walked from the root, so observed
  // space pruned into large leaves is passed over whole; only cubes the tree has no node for are
  // looked at voxel by voxel.
  bool partEntersForbiddenUnknown(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double z_lo,
                                  double z_hi) const {
    UnknownQuery q{a, b, params_.robot.checkedRadius() + kContactMargin, {}, {}};
    const Eigen::Vector2d lo = a.cwiseMin(b).array() - q.radius;
    const Eigen::Vector2d hi = a.cwiseMax(b).array() + q.radius;
    if (!map_.coordToKeyChecked(lo.x(), lo.y(), z_lo, q.lo) || !map_.coordToKeyChecked(hi.x(), hi.y(), z_hi, q.hi)) {
      return true;  // outside the addressable volume: never observed
    }
    const octomap::OcTreeNode* root = map_.getRoot();
    if (root == nullptr) return unknownCubeForbidden(q, q.lo, q.hi);
    const unsigned depth = map_.getTreeDepth();
    const auto half = static_cast<octomap::key_type>(1u << (depth - 1));
    return descend(root, octomap::OcTreeKey(half, half, half), 0, q);
  }

  bool descend(const octomap::OcTreeNode* node, const octomap::OcTreeKey& key, unsigned depth,
               const UnknownQuery& q) const {
    const unsigned tree_depth = map_.getTreeDepth();
    const auto offset = static_cast<octomap::key_type>((1u << (tree_depth - 1)) >> (depth + 1));
    const unsigned child_depth = depth + 1;
    // A node at depth d < tree_depth spans keys [key - 2^(tree_depth-1-d), key + 2^(tree_depth-1-d) - 1].
    const unsigned child_half = child_depth < tree_depth ? (1u << (tree_depth - 1 - child_depth)) : 0u;
    for (unsigned i = 0; i < 8; ++i) {
      octomap::OcTreeKey ck;
      octomap::computeChildKey(i, offset, key, ck);
      octomap::OcTreeKey lo;
      octomap::OcTreeKey hi;
      bool overlaps = true;
      for (int axis = 0; axis < 3; ++axis) {
        const unsigned c_lo = child_half > 0 ? ck[axis] - child_half : ck[axis];
        const unsigned c_hi = child_half > 0 ? ck[axis] + child_half - 1 : ck[axis];
        const unsigned l = std::max<unsigned>(c_lo, q.lo[axis]);
        const unsigned h = std::min<unsigned>(c_hi, q.hi[axis]);
        if (l > h) {
          overlaps = false;
          break;
        }
        lo[axis] = static_cast<octomap::key_type>(l);
        hi[axis] = static_cast<octomap::key_type>(h);
      }
      if (!overlaps || !rectTouchesSweep(lo, hi, q)) continue;
      if (!map_.nodeChildExists(node, i)) {
        if (unknownCubeForbidden(q, lo, hi)) return true;
        continue;
      }
      const octomap::OcTreeNode* child = map_.getNodeChild(node, i);
      if (child_depth >= tree_depth || !map_.nodeHasChildren(child)) continue;  // a leaf: observed
      if (descend(child, ck, child_depth, q)) return true;
    }
    return false;
  }

  // Does the sweep's 2D footprint touch the voxel columns [lo, hi] (x and y keys)?
  bool rectTouchesSweep(const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi, const UnknownQuery& q) const {
    const double half = 0.5 * res_;
    const Eigen::Vector2d r_lo(map_.keyToCoord(lo[0]) - half, map_.keyToCoord(lo[1]) - half);
    const Eigen::Vector2d r_hi(map_.keyToCoord(hi[0]) + half, map_.keyToCoord(hi[1]) + half);
    return segmentRectangleDistance(q.a, q.b, r_lo, r_hi) <= q.radius;
  }

  // Some voxel in the unobserved key box [lo, hi] touches the sweep and is forbidden by the policy.
  bool unknownCubeForbidden(const UnknownQuery& q, const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi) const {
    for (unsigned kx = lo[0]; kx <= hi[0]; ++kx) {
      for (unsigned ky = lo[1]; ky <= hi[1]; ++ky) {
        const octomap::OcTreeKey column(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky), lo[2]);
        if (!rectTouchesSweep(column, column, q)) continue;
        const double cx = map_.keyToCoord(column[0]);
        const double cy = map_.keyToCoord(column[1]);
        for (unsigned kz = lo[2]; kz <= hi[2]; ++kz) {
          if (forbidsUnknown({cx, cy, map_.keyToCoord(static_cast<octomap::key_type>(kz))})) return true;
        }
      }
    }
    return false;
  }

  struct SpanKey {
    octomap::key_type x;
    octomap::key_type y;
    double z;
  };
  static constexpr size_t kSpanCacheSize = 48;
  mutable std::vector<std::pair<SpanKey, std::optional<FloorSpan>>> span_cache_;
  mutable std::vector<std::uint8_t> span_cells_;

  const octomap::OcTree& map_;
  const fcl::OcTreed& fcl_tree_;
  std::atomic<size_t>& calls_;
  const ValidatorParams& params_;
  const SubVoxelEvidence* evidence_;  // null: every occupied voxel counts whole
  double res_;
  double tan_half_vfov_ = 1.0;
  std::optional<double> below_cone_;  // tan of the steepest depression any camera sees (+inf: 90 deg)
  std::optional<Eigen::Vector3d> camera_;
  std::optional<double> cos_yaw_;
  std::optional<double> sin_yaw_;
  mutable FloorBox floor_box_;
};

// A box inside the bounding box of the map's leaves, found in six descents of a few dozen nodes: for
// each face the walk keeps to the children on that face's side, down to a leaf. The exact bounding
// box (OcTree::getMetricMin/Max on a const tree visit every leaf, milliseconds on a room's map, and a
// validator is built per decision) is needed only for a point outside this box grown by kMapMargin.
void innerLeafBox(const octomap::OcTree& map, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  lo.setZero();
  hi.setZero();
  const octomap::OcTreeNode* root = map.getRoot();
  if (root == nullptr) return;
  const unsigned tree_depth = map.getTreeDepth();
  const long centre = 1L << (tree_depth - 1);  // OctoMap's tree_max_val: the key of coordinate 0
  for (unsigned axis = 0; axis < 3; ++axis) {
    for (const bool upper : {false, true}) {
      const octomap::OcTreeNode* node = root;
      long origin[3] = {0, 0, 0};
      unsigned depth = 0;
      while (depth < tree_depth && map.nodeHasChildren(node)) {
        const long half = 1L << (tree_depth - depth - 1);
        const unsigned bit = 1u << axis;
        int next = -1;
        for (unsigned c = 0; c < 8 && next < 0; ++c) {
          if (((c & bit) != 0) == upper && map.nodeChildExists(node, c)) next = static_cast<int>(c);
        }
        for (unsigned c = 0; c < 8 && next < 0; ++c) {
          if (map.nodeChildExists(node, c)) next = static_cast<int>(c);
        }
        const auto c = static_cast<unsigned>(next);  // an inner node has a child
        for (unsigned a = 0; a < 3; ++a) origin[a] += (c & (1u << a)) ? half : 0;
        node = map.getNodeChild(node, c);
        ++depth;
      }
      const long face = upper ? origin[axis] + (1L << (tree_depth - depth)) : origin[axis];
      (upper ? hi : lo)[axis] = static_cast<double>(face - centre) * map.getResolution();
    }
  }
}

SegmentStatus toStatus(Floor f) { return f == Floor::kUnknown ? SegmentStatus::kUnknown : SegmentStatus::kUnsupported; }

}  // namespace

OctreePathValidator::OctreePathValidator(std::shared_ptr<const octomap::OcTree> map,
                                         const ValidatorParams& params,
                                         std::shared_ptr<const SubVoxelEvidence> evidence)
    : params_(params) {
  params_.validate();
  if (!map) throw InvalidArgument("map: null map given to OctreePathValidator");
  auto shared = std::make_shared<Shared>();
  shared->fcl_tree = makeFclTree(map);
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  if (map->size() > 0) innerLeafBox(*map, lo, hi);
  shared->map = map;
  // Shrunk by a nanometre: OctoMap's own faces (centre minus half size) may round differently.
  shared->grow(lo.array() + 1e-9, hi.array() - 1e-9, shared->inner_lo, shared->inner_hi);
  shared->map = std::move(map);
  shared->evidence = std::move(evidence);
  shared_ = std::move(shared);
}

OctreePathValidator::OctreePathValidator(SharedTag, std::shared_ptr<const Shared> shared,
                                         const ValidatorParams& params)
    : params_(params), shared_(std::move(shared)) {
  params_.validate();
}

OctreePathValidator::~OctreePathValidator() = default;

std::unique_ptr<PathValidator> OctreePathValidator::withParams(const ValidatorParams& params) const {
  return std::unique_ptr<PathValidator>(new OctreePathValidator(SharedTag{}, shared_, params));
}

size_t OctreePathValidator::collideCalls() const { return shared_->collide_calls.load(); }

namespace {

void requireBounded(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                    const std::string& field) {
  if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) {
    std::ostringstream why;
    why << "outside the map's bounds grown by " << kMapMargin << " m ([" << lo.transpose() << "] to ["
        << hi.transpose() << "]): the map proves nothing there";
    throwInvalid(field, p.transpose(), why.str());
  }
}

}  // namespace

void OctreePathValidator::Shared::requireCheckable(const Eigen::Vector3d& p, const std::string& field) const {
  if (!p.allFinite()) throwInvalid(field, p.transpose(), "not finite: no verdict is possible");
  if ((p.array() >= inner_lo.array()).all() && (p.array() <= inner_hi.array()).all()) return;
  std::call_once(bounds_once, [this] {
    double x0 = 0, y0 = 0, z0 = 0, x1 = 0, y1 = 0, z1 = 0;
    if (map->size() > 0) {
      map->getMetricMin(x0, y0, z0);
      map->getMetricMax(x1, y1, z1);
    }
    grow({x0, y0, z0}, {x1, y1, z1}, lo, hi);
  });
  requireBounded(p, lo, hi, field);
}

bool OctreePathValidator::voxelIsBlind(const Eigen::Vector3d& c) const {
  const Checker checker(*shared_->map, *shared_->fcl_tree, shared_->collide_calls, params_, shared_->evidence.get());
  return checker.voxelIsBlind(c);
}

bool OctreePathValidator::isPointFree(const Eigen::Vector3d& p) const {
  shared_->requireCheckable(p, "point");
  const Checker checker(*shared_->map, *shared_->fcl_tree, shared_->collide_calls, params_, shared_->evidence.get());
  if (checker.volumeBlocked(p, p, nullptr)) return false;
  return checker.floorAt(p) == Floor::kSupported;
}

std::optional<double> OctreePathValidator::floorHeight(const Eigen::Vector3d& p) const {
  shared_->requireCheckable(p, "point");
  const Checker checker(*shared_->map, *shared_->fcl_tree, shared_->collide_calls, params_, shared_->evidence.get());
  return checker.floorTop(p);
}

SegmentVerdict OctreePathValidator::checkSegment(const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b) const {
  shared_->requireCheckable(a, "segment start");
  shared_->requireCheckable(b, "segment end");
  SegmentVerdict verdict;
  if (std::fabs(b.z() - a.z()) > kMaxSegmentRise) {
    verdict.status = SegmentStatus::kUnsupported;
    verdict.first_hit = a;
    return verdict;
  }
  const Checker checker(*shared_->map, *shared_->fcl_tree, shared_->collide_calls, params_, shared_->evidence.get());
  SegmentStatus volume = SegmentStatus::kFree;
  const bool blocked = checker.volumeBlocked(a, b, &volume);
  const auto floor = checker.floorFailure(a, b);
  if (!blocked && !floor) {
    verdict.status = SegmentStatus::kFree;
    return verdict;
  }
  const double t_volume = blocked ? checker.volumeFreeFraction(a, b) : 2.0;
  if (blocked && (!floor || t_volume <= floor->first)) {
    verdict.status = volume;
    verdict.first_hit = a + (b - a) * t_volume;
  } else {
    verdict.status = toStatus(floor->second);
    verdict.first_hit = a + (b - a) * floor->first;
  }
  return verdict;
}

bool OctreePathValidator::isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  shared_->requireCheckable(a, "segment start");
  shared_->requireCheckable(b, "segment end");
  if (std::fabs(b.z() - a.z()) > kMaxSegmentRise) return false;
  const Checker checker(*shared_->map, *shared_->fcl_tree, shared_->collide_calls, params_, shared_->evidence.get());
  return !checker.volumeBlocked(a, b, nullptr) && !checker.floorFailure(a, b);
}

double OctreePathValidator::freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  shared_->requireCheckable(a, "segment start");
  shared_->requireCheckable(b, "segment end");
  if (std::fabs(b.z() - a.z()) > kMaxSegmentRise) return 0.0;
  const Checker checker(*shared_->map, *shared_->fcl_tree, shared_->collide_calls, params_, shared_->evidence.get());
  double t = checker.volumeFreeFraction(a, b);
  if (const auto floor = checker.floorFailure(a, b)) {
    // The floor's first failure is located within the tolerance past its last supported point
    // (bisected over the horizontal length).
    const double length = (b - a).head<2>().norm();
    const double back = length > 0.0 ? params_.first_hit_tolerance / length : 0.0;
    t = std::min(t, std::max(0.0, floor->first - back));
  }
  return t;
}

PathVerdict OctreePathValidator::validate(const Path3& path) const {
  if (path.empty()) throw InvalidArgument("path: no points");
  for (size_t i = 0; i < path.size(); ++i) {
    shared_->requireCheckable(path[i], "path.points[" + std::to_string(i) + "]");
  }
  const auto start = std::chrono::steady_clock::now();
  PathVerdict verdict;
  const double floor_z = path[0].z();
  auto supported = [&](const Eigen::Vector3d& p) {
    return std::fabs(p.z() - floor_z) <= params_.max_floor_deviation;
  };
  const size_t segments = path.size() == 1 ? 1 : path.size() - 1;
  bool all_free = true;
  for (size_t i = 0; i < segments; ++i) {
    const Eigen::Vector3d& a = path[i];
    const Eigen::Vector3d& b = path.size() == 1 ? path[0] : path[i + 1];
    SegmentVerdict s;
    if (!supported(a) || !supported(b)) {
      s.status = SegmentStatus::kUnsupported;
      s.first_hit = supported(a) ? b : a;
    } else {
      s = checkSegment(a, b);
    }
    s.index = i;
    all_free = all_free && s.status == SegmentStatus::kFree;
    verdict.segments.push_back(s);
  }
  verdict.collision_free = all_free;
  verdict.check_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return verdict;
}

struct SampledCylinderChecker::Impl {
  std::shared_ptr<const octomap::OcTree> map;
  std::shared_ptr<fcl::OcTreed> fcl_tree;
  RobotShape robot;
  double spacing;
  mutable std::atomic<size_t> calls{0};
};

SampledCylinderChecker::SampledCylinderChecker(std::shared_ptr<const octomap::OcTree> map,
                                               const RobotShape& robot, double spacing)
    : impl_(std::make_unique<Impl>()) {
  robot.validate();
  requireParam(std::isfinite(spacing) && spacing > 0.0, "spacing", spacing, "must be > 0 m");
  if (!map) throw InvalidArgument("map: null map given to SampledCylinderChecker");
  impl_->fcl_tree = makeFclTree(map);
  impl_->map = std::move(map);
  impl_->robot = robot;
  impl_->spacing = spacing;
}

SampledCylinderChecker::~SampledCylinderChecker() = default;

bool SampledCylinderChecker::segmentCollides(const Eigen::Vector3d& a,
                                             const Eigen::Vector3d& b) const {
  if (!a.allFinite() || !b.allFinite()) throwInvalid("segment", (b - a).transpose(), "not finite");
  const double h = impl_->robot.checkedTop() - impl_->robot.checkedBottom();
  const fcl::Cylinderd cylinder(impl_->robot.checkedRadius(), h);
  const int samples = std::max(1, static_cast<int>(std::ceil((b - a).norm() / impl_->spacing)));
  for (int i = 0; i <= samples; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / samples);
    Transform X = Transform::Identity();
    X.translation() = p + Eigen::Vector3d(0, 0, impl_->robot.checkedBottom() + 0.5 * h);
    if (collides(*impl_->fcl_tree, cylinder, X, impl_->calls)) return true;
  }
  return false;
}

}  // namespace aonav::planning
