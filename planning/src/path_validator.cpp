// SPDX-License-Identifier: Apache-2.0
// OctreePathValidator: the verdicts, assembled from the swept volume (swept_volume.cpp), the
// unknown-space policy (unknown_space.cpp) and the floor under the footprint (floor_support.cpp).
#include "aonav/planning/path_validator.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <utility>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "fcl_octree.hpp"
#include "floor_height.hpp"
#include "floor_support.hpp"
#include "map_bounds.hpp"
#include "swept_volume.hpp"
#include "unknown_space.hpp"
#include "voxel_states.hpp"

namespace aonav::planning {

using internal::Floor;

std::optional<size_t> PathVerdict::firstBlocked() const {
  for (const SegmentVerdict& s : segments) {
    if (s.status != SegmentStatus::kFree) return s.index;
  }
  return std::nullopt;
}

struct OctreePathValidator::Shared {
  Shared(std::shared_ptr<const octomap::OcTree> map_in, std::shared_ptr<const SubVoxelEvidence> evidence_in,
         std::shared_ptr<const DepthProof> proof_in)
      : map(std::move(map_in)),
        evidence(std::move(evidence_in)),
        proof(std::move(proof_in)),
        fcl_tree(internal::makeFclTree(map)),
        bounds(*map),
        // FCL's own "occupied": a piece near none of these voxels is free of what FCL reports.
        states(*map, [tree = fcl_tree.get()](const octomap::OcTreeNode* leaf) {
          return tree->isNodeOccupied(leaf);
        }) {}

  std::shared_ptr<const octomap::OcTree> map;
  std::shared_ptr<const SubVoxelEvidence> evidence;  // null: every occupied voxel counts whole
  std::shared_ptr<const DepthProof> proof;           // null: nothing inside occupied voxels is proven
  std::shared_ptr<fcl::OcTreed> fcl_tree;
  internal::MapBounds bounds;
  internal::VoxelStates states;  // filled as checks need them, shared by every validator of the map
  mutable std::atomic<size_t> collide_calls{0};
};

namespace {

// A segment rising more than this (m) is unsupported outright: no floor climbs that in one
// straight segment, and the piece count stays bounded.
constexpr double kMaxSegmentRise = 10.0;

// The checks of one call: the shared map with one set of parameters. Their scratch and caches live
// as long as the call.
struct Checks {
  Checks(const octomap::OcTree& map, const internal::VoxelStates& states, const fcl::OcTreed& fcl_tree,
         std::atomic<size_t>& calls, const ValidatorParams& params, const SubVoxelEvidence* evidence,
         const DepthProof* proof)
      : unknown(map, states, params),
        floor_height(map, states, params),
        floor_support(map, states, params, unknown),
        volume(map, states, fcl_tree, calls, params, evidence, proof, unknown, floor_height) {}

  const internal::UnknownSpacePolicy unknown;
  const internal::FloorHeight floor_height;
  const internal::FloorSupport floor_support;
  const internal::SweptVolume volume;
};

SegmentStatus toStatus(Floor f) { return f == Floor::kUnknown ? SegmentStatus::kUnknown : SegmentStatus::kUnsupported; }

}  // namespace

OctreePathValidator::OctreePathValidator(std::shared_ptr<const octomap::OcTree> map,
                                         const ValidatorParams& params,
                                         std::shared_ptr<const SubVoxelEvidence> evidence,
                                         std::shared_ptr<const DepthProof> proof)
    : params_(params) {
  params_.validate();
  if (!map) throw InvalidArgument("map: null map given to OctreePathValidator");
  shared_ = std::make_shared<Shared>(std::move(map), std::move(evidence), std::move(proof));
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

bool OctreePathValidator::voxelIsBlind(const Eigen::Vector3d& c) const {
  return internal::UnknownSpacePolicy(*shared_->map, shared_->states, params_).voxelIsBlind(c);
}

bool OctreePathValidator::isPointFree(const Eigen::Vector3d& p) const {
  shared_->bounds.requireCheckable(p, "point");
  const Checks checks(*shared_->map, shared_->states, *shared_->fcl_tree, shared_->collide_calls, params_,
                      shared_->evidence.get(), shared_->proof.get());
  if (checks.volume.blocked(p, p, nullptr)) return false;
  return checks.floor_support.at(p) == Floor::kSupported;
}

std::optional<double> OctreePathValidator::floorHeight(const Eigen::Vector3d& p) const {
  shared_->bounds.requireCheckable(p, "point");
  return internal::FloorHeight(*shared_->map, shared_->states, params_).top(p);
}

SegmentVerdict OctreePathValidator::checkSegment(const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b) const {
  shared_->bounds.requireCheckable(a, "segment start");
  shared_->bounds.requireCheckable(b, "segment end");
  SegmentVerdict verdict;
  if (std::fabs(b.z() - a.z()) > kMaxSegmentRise) {
    verdict.status = SegmentStatus::kUnsupported;
    verdict.first_hit = a;
    return verdict;
  }
  const Checks checks(*shared_->map, shared_->states, *shared_->fcl_tree, shared_->collide_calls, params_,
                      shared_->evidence.get(), shared_->proof.get());
  SegmentStatus volume = SegmentStatus::kFree;
  const bool blocked = checks.volume.blocked(a, b, &volume);
  const auto floor = checks.floor_support.firstFailure(a, b);
  if (!blocked && !floor) {
    verdict.status = SegmentStatus::kFree;
    return verdict;
  }
  const double t_volume = blocked ? checks.volume.freeFraction(a, b) : 2.0;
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
  shared_->bounds.requireCheckable(a, "segment start");
  shared_->bounds.requireCheckable(b, "segment end");
  if (std::fabs(b.z() - a.z()) > kMaxSegmentRise) return false;
  const Checks checks(*shared_->map, shared_->states, *shared_->fcl_tree, shared_->collide_calls, params_,
                      shared_->evidence.get(), shared_->proof.get());
  return !checks.volume.blocked(a, b, nullptr) && !checks.floor_support.firstFailure(a, b);
}

double OctreePathValidator::freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  shared_->bounds.requireCheckable(a, "segment start");
  shared_->bounds.requireCheckable(b, "segment end");
  if (std::fabs(b.z() - a.z()) > kMaxSegmentRise) return 0.0;
  const Checks checks(*shared_->map, shared_->states, *shared_->fcl_tree, shared_->collide_calls, params_,
                      shared_->evidence.get(), shared_->proof.get());
  double t = checks.volume.freeFraction(a, b);
  if (const auto floor = checks.floor_support.firstFailure(a, b)) {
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
    shared_->bounds.requireCheckable(path[i], "path.points[" + std::to_string(i) + "]");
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

}  // namespace aonav::planning
