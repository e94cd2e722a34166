// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/depth_proof.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/subvoxel_evidence.hpp"
#include "aonav/planning/robot_shape.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::planning {

/// How space the map has never observed is treated (by the validator and, through it, by repairs).
enum class UnknownSpace {
  kFree,         ///< unknown is traversable: nothing is proven about it (not a safe default)
  kOccupied,     ///< unknown is an obstacle everywhere, even where no camera can ever look
  /// The shipped default: unknown is an obstacle except inside the blind region of the cameras at
  /// the robot's current viewpoint (ValidatorParams::viewpoint), the space no view's frustum contains
  /// by construction (below the bottom edge and above the top edge of the views). A voxel counts as
  /// blind when part of it lies in that region: the part the views can see of a voxel on the
  /// frustum's edge is crossed by the edge rows' rays, which would have marked it.
  kBlindRegion,
};

/// Where kBlindRegion lets unobserved space be assumed: everywhere in the cameras' blind region
/// (judging a path someone proposed, and the robot's own pose), or only in the column the robot
/// stands on at the viewpoint (planning: a detour never goes through unobserved space).
enum class BlindScope {
  kRegion,     ///< the whole blind region of the cameras at the viewpoint
  kOwnColumn,  ///< below the cameras, only voxels of the blind region within the robot's footprint
               ///< (radius + one voxel) at the viewpoint's foot point; above them the blind region
               ///< as kRegion has it (the level views' upper edges: near the cameras nothing sees
               ///< the band up to the robot's top, and every move from the viewpoint passes the
               ///< robot's head through it, as every raw path judged with kRegion does); elsewhere
               ///< unknown is an obstacle. Below the cameras is where a planner would exploit
               ///< the concession (the floor the level views never see near the robot).
};

/// Parses "free" | "occupied" | "blind_region". @throws InvalidArgument.
UnknownSpace parseUnknownSpace(const std::string& name);
const char* toString(UnknownSpace policy);

/// Where the robot stands now, for the blind region: its foot point and, when known, its heading
/// (the four views face yaw, yaw + 90, 180 and 270 deg). Without a heading the region is the cone
/// inscribed in the four views' pyramid, which is blind whatever the heading.
struct Viewpoint {
  Eigen::Vector3d foot = Eigen::Vector3d::Zero();
  std::optional<double> yaw;
};

/// Verdict on one straight segment of a path.
enum class SegmentStatus {
  kFree,         ///< the swept robot volume touches no occupied voxel and the floor is observed under it
  kCollision,    ///< the swept volume touches an occupied voxel
  kUnknown,      ///< the volume or the floor under it is unobserved space the unknown policy forbids
  kUnsupported,  ///< no floor: an end point far above or below the robot's floor, or the
                 ///< footprint's centre within a radius of a gap in the observed floor (a
                 ///< drop-off, a stairwell)
};

const char* toString(SegmentStatus status);

/// Parameters of path validation.
struct ValidatorParams {
  RobotShape robot;
  UnknownSpace unknown = UnknownSpace::kBlindRegion;
  /// A point whose height differs from the path's first point (the floor the robot stands on)
  /// by more than this is unsupported (m), in (0, 10]. 0.2 m is Habitat's max climb.
  double max_floor_deviation = 0.2;
  /// Segments climbing or descending are checked in pieces of at most this height change (m),
  /// each with a volume covering the piece's whole height range, in [0.001, 1].
  double max_piece_rise = 0.02;
  /// Accuracy of SegmentVerdict::first_hit along the segment (m), in (0, 1].
  double first_hit_tolerance = 0.01;
  /// Floor support, Habitat's rule (navmesh erosion): the footprint's centre keeps at least
  /// robot.radius from any floor gap or unobserved floor edge. On the map: along every segment, at
  /// most every robot.radius / 2, every voxel column whose square comes nearer than robot.radius +
  /// one voxel to the foot point (the floor's edge may lie anywhere inside a floor voxel) must hold
  /// floor: an occupied voxel lying wholly within this height of the foot point (m), in (0, 1], with
  /// no stack of occupied voxels under it ending over two observed free ones (a wall's face at a
  /// pit's rim, seen by rays that went on below it, is no floor), or an unobserved one the unknown
  /// policy allows. A column of observed free space there is a gap
  /// (kUnsupported); a forbidden unobserved one makes the verdict kUnknown.
  ///
  /// Body height: the robot stands on the observed floor, not where the path's z says. The floor
  /// under a foot point spans the occupied voxel of its column within floor_band nearest to the
  /// foot (the floor may lie anywhere in it) up to the column's highest floor face within the band
  /// (a step's top caught in the foot's column). A foot point inside that span is taken at its own
  /// height (the map cannot tell it from the floor: the body may stand up to a voxel off the true
  /// floor); a foot point outside it (a path given above or below the floor) is placed on the
  /// floor, and the checked volume covers the robot standing at every height of the span:
  /// clearance above the lowest, height above the highest. Where the column holds no observed
  /// floor (the blind region under the robot's own pose) the point's own z is taken.
  double floor_band = 0.2;
  /// The floor check above; switch it off only for maps that never observe the floor (a 2D laser
  /// map) — then a free verdict says nothing about drop-offs, and describePolicy() says so.
  bool floor_check = true;
  /// Camera height above the foot point (m), in (0, 5], and vertical field of view of the views
  /// (deg), in (0, 180): the geometry of the blind region. VLN-CE: 1.25 m, 90 deg.
  double camera_height = 1.25;
  double camera_vfov_deg = 90.0;
  /// The steepest downward angle any camera at the viewpoint sees (deg below the horizontal), in
  /// (0, 90]. Unset: the level views alone, whose blind region below is their pyramid at
  /// camera_vfov_deg / 2. Set (the executive sets it when the observation has floor cameras):
  /// below the cameras only what lies steeper than it is blind, the cone inside every camera's
  /// blind region; at 90 (floor cameras meeting straight down) nothing below the cameras is.
  std::optional<double> camera_steepest_deg;
  /// Where the cameras really stood, for kBlindRegion. Without it there is no blind region: the
  /// policy answers as kOccupied (fail closed: an assumed viewpoint would put the exemption in the
  /// wrong place), and describePolicy() says so.
  std::optional<Viewpoint> viewpoint;
  /// See BlindScope. OmplPathRepairer plans with kOwnColumn whatever it is given.
  BlindScope blind_scope = BlindScope::kRegion;
  /// A bound, never a proof: with the map's depth proof, every sub-cell of an occupied voxel that
  /// no return marked counts as free (DepthProof::provable: what views from anywhere could still
  /// prove), as if a close view had seen through it. A free verdict then says only that no return
  /// lies in the robot's volume. The executive's safety.provisional asks it (with unknown: free)
  /// which refused candidates a closer look might prove; nothing is followed on its word (the
  /// execution guard proves every action on the strict validator). describePolicy() says so.
  bool provable_bound = false;

  /// @throws InvalidArgument naming the bad field.
  void validate() const;
};

/// The policy a verdict was reached under, as every JSON answer states it.
std::string describePolicy(const ValidatorParams& params);

/// The unknown-space policy the validator really applies: kBlindRegion without a viewpoint
/// answers as kOccupied.
UnknownSpace effectiveUnknown(const ValidatorParams& params);

/// The support rule, in one sentence, as every JSON answer states it.
std::string describeSupportRule(const ValidatorParams& params);

struct SegmentVerdict {
  size_t index = 0;                  ///< segment i joins points i and i+1
  /// Blocked until proven free: a verdict nobody filled in is never "free".
  SegmentStatus status = SegmentStatus::kCollision;
  /// First foot point along the segment (within first_hit_tolerance) at which the robot would
  /// be blocked (for kUnsupported: the unsupported end point or the gap's edge); nullopt when free.
  std::optional<Eigen::Vector3d> first_hit;
};

struct PathVerdict {
  bool collision_free = false;       ///< every segment is kFree (false until proven)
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
  ///
  /// Every checking call fails closed: a non-finite coordinate, or one beyond the map's bounds by
  /// more than kMapMargin (or outside OctoMap's addressable volume), throws InvalidArgument naming
  /// the point; it is never an answer.
  virtual PathVerdict validate(const Path3& path) const = 0;

  /// Checks the straight sweep a -> b for collisions, unknown space and floor support under the
  /// swept footprint (not the end points' height relative to a path's first point).
  virtual SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const = 0;

  /// True when the sweep a -> b is free (collision and unknown policy); like checkSegment but
  /// without locating the first hit, so cheaper for planners.
  virtual bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const = 0;

  /// Largest fraction t in [0, 1] such that the sweep a -> a + t (b - a) is free (within
  /// first_hit_tolerance); 1 when the whole segment is free, 0 when a itself is blocked.
  virtual double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const = 0;

  /// True when the robot standing at foot point p is free (collision at every height its foot may
  /// have, unknown policy, floor).
  virtual bool isPointFree(const Eigen::Vector3d& p) const = 0;

  /// The height (m, W) the foot at p has standing on the observed floor (see floor_band): p.z when
  /// it lies within the floor's span under it, else the nearest height of that span; nullopt when
  /// the column holds no observed floor within floor_band (or the floor check is off).
  virtual std::optional<double> floorHeight(const Eigen::Vector3d& p) const = 0;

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

  /// withParams() with only the viewpoint changed.
  std::unique_ptr<PathValidator> withViewpoint(const Viewpoint& viewpoint) const {
    ValidatorParams p = params();
    p.viewpoint = viewpoint;
    return withParams(p);
  }
};

/// How far outside the map's bounding box (m) a checked point may lie before it is refused.
inline constexpr double kMapMargin = 10.0;

/// Touching is contact: the octree validator's checked volume is grown by this (m) in radius and
/// at its top, so a robot whose surface meets a voxel face exactly (common where paths and
/// obstacles sit on the voxel grid) is blocked rather than decided by floating-point luck.
inline constexpr double kContactMargin = 1e-3;

/// Exact swept-volume validation against an OctoMap with FCL.
///
/// The checked volume is the robot's (RobotShape::checkedRadius, checkedBottom, checkedTop) grown
/// by 1 mm in radius and at the top: touching a voxel counts as contact.
///
/// A vertical cylinder swept along a straight horizontal segment is exactly a box (length L,
/// width 2r, the checked height, centred at the midpoint, yawed along the segment) plus a cylinder
/// at each end, so each segment costs three FCL `collide()` calls instead of sparse samples.
/// Unknown space, which FCL reads as free, is checked with OctoMap queries over the voxels the
/// volume overlaps, and so is the floor under the swept footprint. Inner occupancy of the map must
/// be up to date (OccupancyMapBuilder and readOcTree guarantee it). The map's bounding box is read
/// once, at construction.
class OctreePathValidator final : public PathValidator {
 public:
  /// Shares `map` (must not be null or modified while this validator is used) and, when given,
  /// the map's sub-voxel evidence (perception::OccupancyMapBuilder::evidence(); the same rule): an
  /// occupied voxel then blocks the robot only where its box of returns does (a voxel without a box
  /// counts whole). Free, unknown and floor are judged on the voxels as without it. With the map's
  /// depth proof (perception::OccupancyMapBuilder::proof()), an occupied voxel blocks the robot only
  /// where a sub-cell the volume meets is not proven free (DepthProof); with both, a voxel counts
  /// when its box meets the volume and the proof does not clear it.
  /// @throws InvalidArgument for bad params or a null map.
  OctreePathValidator(std::shared_ptr<const octomap::OcTree> map, const ValidatorParams& params,
                      std::shared_ptr<const SubVoxelEvidence> evidence = nullptr,
                      std::shared_ptr<const DepthProof> proof = nullptr);
  ~OctreePathValidator() override;

  PathVerdict validate(const Path3& path) const override;
  SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override;
  bool isPointFree(const Eigen::Vector3d& p) const override;
  std::optional<double> floorHeight(const Eigen::Vector3d& p) const override;
  const ValidatorParams& params() const override { return params_; }
  std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const override;

  /// Number of FCL collide() calls made so far by this validator and those made from it with
  /// withParams() (for benchmarks).
  size_t collideCalls() const;

  /// True when part of the voxel with centre c (edge = the map's resolution) lies in the blind
  /// region of params().viewpoint; false without a viewpoint.
  bool voxelIsBlind(const Eigen::Vector3d& c) const;

 private:
  struct Shared;
  struct SharedTag {};
  OctreePathValidator(SharedTag, std::shared_ptr<const Shared> shared, const ValidatorParams& params);
  ValidatorParams params_;
  std::shared_ptr<const Shared> shared_;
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
