// SPDX-License-Identifier: Apache-2.0
// The validator's parameters: their checks, their names, and the policy and support rule as every
// answer states them.
#include <cmath>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/planning/path_validator.hpp"
#include "enum_names.hpp"

namespace aonav::planning {

namespace {

constexpr internal::EnumName<UnknownSpace> kUnknownSpaceNames[] = {
    {UnknownSpace::kFree, "free"}, {UnknownSpace::kOccupied, "occupied"}, {UnknownSpace::kBlindRegion, "blind_region"}};

constexpr internal::EnumName<SegmentStatus> kSegmentStatusNames[] = {{SegmentStatus::kFree, "free"},
                                                                     {SegmentStatus::kCollision, "collision"},
                                                                     {SegmentStatus::kUnknown, "unknown"},
                                                                     {SegmentStatus::kUnsupported, "unsupported"}};

}  // namespace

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
  return internal::parseName(kUnknownSpaceNames, name, "validator.unknown", "expected blind_region, occupied or free");
}

const char* toString(UnknownSpace policy) { return internal::nameOf(kUnknownSpaceNames, policy); }

const char* toString(SegmentStatus status) { return internal::nameOf(kSegmentStatusNames, status); }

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
  if (params.provable_bound) {
    out << "; A BOUND, NOT A PROOF: inside occupied voxels every sub-cell no depth return marked counts as free";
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

}  // namespace aonav::planning
