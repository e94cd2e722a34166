// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// Frame and unit conventions of aonav, stated once.
///
/// - SI units: metres, radians, seconds.
/// - World frame W: z up, right-handed (ROS REP 103, OctoMap). Yaw is the counter-clockwise angle
///   about +z from +x.
/// - Body frame B of the agent: origin at the foot point (on the floor, below the centre of the
///   robot cylinder), x forward, z up.
/// - Camera frame C: OpenCV (x right, y down, z forward).
/// - Names follow Drake: `X_WC` is the pose of C in W (maps points from C to W), `p_WB` a position
///   of B expressed in W, `R_WC` a rotation.
/// - Habitat / R2R-CE data is y up with yaw 0 facing -z; it is converted at the sim boundary only.

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aonav {

/// A path of foot points in W (metres), joined by straight segments.
using Path3 = std::vector<Eigen::Vector3d>;

/// Planar pose of the agent: foot point p_WB (m) in W and yaw (rad, CCW about +z from +x).
struct AgentPose {
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  double yaw = 0.0;
};

constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle to (-pi, pi].
inline double wrapToPi(double angle) {
  double wrapped = std::fmod(angle + kPi, 2.0 * kPi);
  if (wrapped <= 0.0) wrapped += 2.0 * kPi;
  return wrapped - kPi;
}

inline double degToRad(double degrees) { return degrees * kPi / 180.0; }
inline double radToDeg(double radians) { return radians * 180.0 / kPi; }

/// Converts a point of a y-up frame (Habitat, glTF, MP3D GLB: x right, y up, -z forward) into the
/// z-up world frame W: (x, y, z) -> (x, -z, y), a +90 deg rotation about x. The one place this
/// conversion is made.
inline Eigen::Vector3d yUpToZUp(const Eigen::Vector3d& p) { return {p.x(), -p.z(), p.y()}; }
/// Inverse of yUpToZUp: (x, y, z) -> (x, z, -y).
inline Eigen::Vector3d zUpToYUp(const Eigen::Vector3d& p) { return {p.x(), p.z(), -p.y()}; }
/// Rotation matrix of yUpToZUp.
inline Eigen::Matrix3d yUpToZUpRotation() {
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return R;
}

/// Sum of the Euclidean lengths of a path's segments (m).
inline double pathLength(const Path3& path) {
  double length = 0.0;
  for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

}  // namespace aonav
