// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_validator.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"

namespace aonav::planning {

void RobotShape::validate() const {
  requireParam(std::isfinite(radius) && radius > 0.0 && radius <= 5.0, "robot.radius", radius,
               "must be in (0, 5] m");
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
  throwInvalid("unknown", name, "expected free or occupied");
}

const char* toString(UnknownSpace policy) {
  return policy == UnknownSpace::kFree ? "free" : "occupied";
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
  requireParam(std::isfinite(max_piece_rise) && max_piece_rise > 0.0 && max_piece_rise <= 1.0,
               "validator.max_piece_rise", max_piece_rise, "must be in (0, 1] m");
  requireParam(std::isfinite(first_hit_tolerance) && first_hit_tolerance > 0.0 &&
                   first_hit_tolerance <= 1.0,
               "validator.first_hit_tolerance", first_hit_tolerance, "must be in (0, 1] m");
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

std::vector<SweepPiece> splitSweep(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const ValidatorParams& params) {
  const double rise = std::fabs(b.z() - a.z());
  const int pieces = std::max(1, static_cast<int>(std::ceil(rise / params.max_piece_rise - 1e-9)));
  std::vector<SweepPiece> out;
  out.reserve(static_cast<size_t>(pieces));
  for (int i = 0; i < pieces; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / pieces);
    const Eigen::Vector3d q = a + (b - a) * (static_cast<double>(i + 1) / pieces);
    out.push_back({p.head<2>(), q.head<2>(), std::min(p.z(), q.z()) + params.robot.checkedBottom(),
                   std::max(p.z(), q.z()) + params.robot.checkedTop()});
  }
  return out;
}

}  // namespace

struct OctreePathValidator::Impl {
  std::shared_ptr<const octomap::OcTree> map;
  std::shared_ptr<fcl::OcTreed> fcl_tree;
  mutable std::atomic<size_t> collide_calls{0};

  bool pieceCollides(const SweepPiece& piece, double radius) const {
    const double h = piece.z_hi - piece.z_lo;
    const double zc = 0.5 * (piece.z_lo + piece.z_hi);
    const fcl::Cylinderd cylinder(radius, h);
    Transform X = Transform::Identity();
    X.translation() = Eigen::Vector3d(piece.a.x(), piece.a.y(), zc);
    if (collides(*fcl_tree, cylinder, X, collide_calls)) return true;
    const Eigen::Vector2d d = piece.b - piece.a;
    const double length = d.norm();
    if (length < 1e-9) return false;
    X.translation() = Eigen::Vector3d(piece.b.x(), piece.b.y(), zc);
    if (collides(*fcl_tree, cylinder, X, collide_calls)) return true;
    const fcl::Boxd box(length, 2.0 * radius, h);
    const Eigen::Vector2d mid = 0.5 * (piece.a + piece.b);
    X.linear() = Eigen::AngleAxisd(std::atan2(d.y(), d.x()), Eigen::Vector3d::UnitZ()).matrix();
    X.translation() = Eigen::Vector3d(mid.x(), mid.y(), zc);
    return collides(*fcl_tree, box, X, collide_calls);
  }

  // True when any voxel the piece's volume overlaps has never been observed.
  bool pieceEntersUnknown(const SweepPiece& piece, double radius) const {
    const double res = map->getResolution();
    const Eigen::Vector2d lo = piece.a.cwiseMin(piece.b).array() - radius;
    const Eigen::Vector2d hi = piece.a.cwiseMax(piece.b).array() + radius;
    octomap::OcTreeKey k_lo;
    octomap::OcTreeKey k_hi;
    if (!map->coordToKeyChecked(lo.x(), lo.y(), piece.z_lo, k_lo) ||
        !map->coordToKeyChecked(hi.x(), hi.y(), piece.z_hi, k_hi)) {
      return true;  // outside the addressable volume
    }
    const double half = 0.5 * res;
    for (unsigned kx = k_lo[0]; kx <= k_hi[0]; ++kx) {
      const double cx = map->keyToCoord(static_cast<octomap::key_type>(kx));
      for (unsigned ky = k_lo[1]; ky <= k_hi[1]; ++ky) {
        const double cy = map->keyToCoord(static_cast<octomap::key_type>(ky));
        const double distance = segmentRectangleDistance(
            piece.a, piece.b, {cx - half, cy - half}, {cx + half, cy + half});
        if (distance > radius) continue;
        for (unsigned kz = k_lo[2]; kz <= k_hi[2]; ++kz) {
          const octomap::OcTreeKey key(static_cast<octomap::key_type>(kx),
                                       static_cast<octomap::key_type>(ky),
                                       static_cast<octomap::key_type>(kz));
          if (map->search(key) == nullptr) return true;
        }
      }
    }
    return false;
  }
};

OctreePathValidator::OctreePathValidator(std::shared_ptr<const octomap::OcTree> map,
                                         const ValidatorParams& params)
    : params_(params), impl_(std::make_unique<Impl>()) {
  params_.validate();
  if (!map) throw InvalidArgument("map: null map given to OctreePathValidator");
  impl_->map = std::move(map);
  impl_->fcl_tree = makeFclTree(impl_->map);
}

OctreePathValidator::~OctreePathValidator() = default;

std::unique_ptr<PathValidator> OctreePathValidator::withParams(const ValidatorParams& params) const {
  return std::make_unique<OctreePathValidator>(impl_->map, params);
}

size_t OctreePathValidator::collideCalls() const { return impl_->collide_calls.load(); }

bool OctreePathValidator::isPointFree(const Eigen::Vector3d& p) const {
  const SweepPiece piece{p.head<2>(), p.head<2>(), p.z() + params_.robot.checkedBottom(),
                         p.z() + params_.robot.checkedTop()};
  const double r = params_.robot.checkedRadius();
  if (impl_->pieceCollides(piece, r)) return false;
  return params_.unknown == UnknownSpace::kFree || !impl_->pieceEntersUnknown(piece, r);
}

SegmentVerdict OctreePathValidator::checkSegment(const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b) const {
  SegmentVerdict verdict;
  const double r = params_.robot.checkedRadius();
  const auto pieces = splitSweep(a, b, params_);
  bool collision = false;
  for (const SweepPiece& piece : pieces) {
    if (impl_->pieceCollides(piece, r)) {
      collision = true;
      break;
    }
  }
  bool unknown = false;
  if (!collision && params_.unknown == UnknownSpace::kOccupied) {
    for (const SweepPiece& piece : pieces) {
      if (impl_->pieceEntersUnknown(piece, r)) {
        unknown = true;
        break;
      }
    }
  }
  if (!collision && !unknown) return verdict;
  verdict.status = collision ? SegmentStatus::kCollision : SegmentStatus::kUnknown;
  verdict.first_hit = a + (b - a) * freeFraction(a, b);
  return verdict;
}

bool OctreePathValidator::isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  const double r = params_.robot.checkedRadius();
  const auto pieces = splitSweep(a, b, params_);
  for (const SweepPiece& piece : pieces) {
    if (impl_->pieceCollides(piece, r)) return false;
  }
  if (params_.unknown == UnknownSpace::kOccupied) {
    for (const SweepPiece& piece : pieces) {
      if (impl_->pieceEntersUnknown(piece, r)) return false;
    }
  }
  return true;
}

double OctreePathValidator::freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  const double r = params_.robot.checkedRadius();
  auto blocked = [&](double t) {
    for (const SweepPiece& piece : splitSweep(a, a + (b - a) * t, params_)) {
      if (impl_->pieceCollides(piece, r)) return true;
      if (params_.unknown == UnknownSpace::kOccupied && impl_->pieceEntersUnknown(piece, r)) {
        return true;
      }
    }
    return false;
  };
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

PathVerdict OctreePathValidator::validate(const Path3& path) const {
  const auto start = std::chrono::steady_clock::now();
  PathVerdict verdict;
  if (path.empty()) throw InvalidArgument("path: no points");
  for (size_t i = 0; i < path.size(); ++i) {
    if (!path[i].allFinite()) throwInvalid("path.points[" + std::to_string(i) + "]", path[i].transpose(), "not finite");
  }
  const double floor_z = path[0].z();
  auto supported = [&](const Eigen::Vector3d& p) {
    return std::fabs(p.z() - floor_z) <= params_.max_floor_deviation;
  };
  const size_t segments = path.size() == 1 ? 1 : path.size() - 1;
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
    if (s.status != SegmentStatus::kFree) verdict.collision_free = false;
    verdict.segments.push_back(s);
  }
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
  requireParam(spacing > 0.0, "spacing", spacing, "must be > 0 m");
  impl_->fcl_tree = makeFclTree(map);
  impl_->map = std::move(map);
  impl_->robot = robot;
  impl_->spacing = spacing;
}

SampledCylinderChecker::~SampledCylinderChecker() = default;

bool SampledCylinderChecker::segmentCollides(const Eigen::Vector3d& a,
                                             const Eigen::Vector3d& b) const {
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
