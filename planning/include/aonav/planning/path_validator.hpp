// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"
#include "aonav/planning/robot_shape.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::planning {

/// How space the map has never observed is treated.
enum class UnknownSpace {
  kFree,      ///< unknown is traversable (the robot's own blind spot is always unknown at first)
  kOccupied,  ///< unknown is an obstacle: segments entering it get SegmentStatus::kUnknown
};

/// Parses "free" | "occupied". @throws InvalidArgument.
UnknownSpace parseUnknownSpace(const std::string& name);
const char* toString(UnknownSpace policy);

/// Verdict on one straight segment of a path.
enum class SegmentStatus {
  kFree,         ///< the swept robot volume touches no occupied voxel
  kCollision,    ///< the swept volume touches an occupied voxel
  kUnknown,      ///< enters unknown space while UnknownSpace::kOccupied
  kUnsupported,  ///< an end point is far above or below the floor the robot stands on
};

const char* toString(SegmentStatus status);

/// Parameters of path validation.
struct ValidatorParams {
  RobotShape robot;
  UnknownSpace unknown = UnknownSpace::kFree;
  /// A point whose height differs from the path's first point (the floor the robot stands on)
  /// by more than this is unsupported (m), in (0, 10]. 0.2 m is Habitat's max climb.
  double max_floor_deviation = 0.2;
  /// Segments climbing or descending are checked in pieces of at most this height change (m),
  /// each with a volume covering the piece's whole height range, in (0, 1].
  double max_piece_rise = 0.02;
  /// Accuracy of SegmentVerdict::first_hit along the segment (m), in (0, 1].
  double first_hit_tolerance = 0.01;

  /// @throws InvalidArgument naming the bad field.
  void validate() const;
};

struct SegmentVerdict {
  size_t index = 0;                  ///< segment i joins points i and i+1
  SegmentStatus status = SegmentStatus::kFree;
  /// First foot point along the segment (within first_hit_tolerance) at which the robot would
  /// be blocked (for kUnsupported: the unsupported end point); nullopt when free.
  std::optional<Eigen::Vector3d> first_hit;
};

struct PathVerdict {
  bool collision_free = true;        ///< every segment is kFree
  std::vector<SegmentVerdict> segments;
  double check_seconds = 0.0;        ///< wall time of the check

  /// Index of the first segment that is not free, or nullopt.
  std::optional<size_t> firstBlocked() const;
};

/// Decides whether a robot can follow a path of foot points through a map. A seam: the octree
/// implementation below, or a ground-truth checker against a scene mesh.
///
/// All methods are const and thread-safe.
class PathValidator {
 public:
  virtual ~PathValidator() = default;

  /// Checks every segment of `path` (foot points in W). The first point is the floor the robot
  /// stands on. A single-point path yields one degenerate segment checking that point.
  virtual PathVerdict validate(const Path3& path) const = 0;

  /// Checks the straight sweep a -> b for collisions and unknown space (not floor support).
  virtual SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const = 0;

  /// True when the sweep a -> b is free (collision and unknown policy); like checkSegment but
  /// without locating the first hit, so cheaper for planners.
  virtual bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const = 0;

  /// Largest fraction t in [0, 1] such that the sweep a -> a + t (b - a) is free (within
  /// first_hit_tolerance); 1 when the whole segment is free, 0 when a itself is blocked.
  virtual double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const = 0;

  /// True when the robot standing at foot point p is free (collision and unknown policy).
  virtual bool isPointFree(const Eigen::Vector3d& p) const = 0;

  virtual const ValidatorParams& params() const = 0;

  /// A validator of the same map with other parameters (e.g. another unknown-space policy or
  /// more padding). @throws InvalidArgument for bad params.
  virtual std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const = 0;

  /// withParams() with only the unknown-space policy changed.
  std::unique_ptr<PathValidator> withUnknown(UnknownSpace unknown) const {
    ValidatorParams p = params();
    p.unknown = unknown;
    return withParams(p);
  }
};

/// Exact swept-volume validation against an OctoMap with FCL.
///
/// A vertical cylinder swept along a straight horizontal segment is exactly a box (length L,
/// width 2r, the checked height, centred at the midpoint, yawed along the segment) plus a cylinder
/// at each end, so each segment costs three FCL `collide()` calls instead of sparse samples.
/// Unknown space, which FCL reads as free, is checked with OctoMap queries over the voxels the
/// volume overlaps. Inner occupancy of the map must be up to date (OccupancyMapBuilder and
/// readOcTree guarantee it).
class OctreePathValidator final : public PathValidator {
 public:
  /// Shares `map` (must not be null or modified while this validator is used).
  /// @throws InvalidArgument for bad params or a null map.
  OctreePathValidator(std::shared_ptr<const octomap::OcTree> map, const ValidatorParams& params);
  ~OctreePathValidator() override;

  PathVerdict validate(const Path3& path) const override;
  SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  bool isPointFree(const Eigen::Vector3d& p) const override;
  const ValidatorParams& params() const override { return params_; }
  std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const override;

  /// Number of FCL collide() calls made so far (for benchmarks).
  size_t collideCalls() const;

 private:
  struct Impl;
  ValidatorParams params_;
  std::unique_ptr<Impl> impl_;
};

/// Reference checker for benchmarks and comparisons: FCL cylinder checks sampled every
/// `spacing` metres along each segment (what most stacks do). It can miss thin obstacles
/// between samples.
class SampledCylinderChecker {
 public:
  SampledCylinderChecker(std::shared_ptr<const octomap::OcTree> map, const RobotShape& robot,
                         double spacing);
  ~SampledCylinderChecker();
  /// True when any sample along a -> b collides.
  bool segmentCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aonav::planning
