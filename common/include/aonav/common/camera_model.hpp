// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aonav/common/frames.hpp"

namespace aonav {

/// Largest image side (px) a camera may have: 32768, beyond any sensor or render aonav uses.
inline constexpr int kMaxCameraSide = 32768;
/// Largest image (width * height, px) a camera may have: 2^26 (about 67 Mpx, e.g. 8192 x 8192).
/// A depth image of it takes 256 MiB as floats; a larger camera would exhaust memory before use.
inline constexpr long long kMaxCameraPixels = 1ll << 26;

/// Pinhole intrinsics in pixels, OpenCV convention: integer pixel coordinates are pixel centres.
struct CameraIntrinsics {
  double fx = 256.0;  ///< focal length along u (px), > 0
  double fy = 256.0;  ///< focal length along v (px), > 0
  double cx = 255.5;  ///< principal point u (px)
  double cy = 255.5;  ///< principal point v (px)
  int width = 512;    ///< image width (px), in [1, kMaxCameraSide]
  int height = 512;   ///< image height (px), in [1, kMaxCameraSide]; width * height <= kMaxCameraPixels

  /// Intrinsics of a centred pinhole with horizontal field of view `hfov` (rad, in (0, pi)) and
  /// square pixels: fx = fy = (W/2)/tan(hfov/2), principal point at the image centre.
  static CameraIntrinsics fromHfov(int width, int height, double hfov);
  /// Horizontal field of view (rad).
  double hfov() const;
  /// @throws InvalidArgument naming the bad field (sizes beyond kMaxCameraSide or
  /// kMaxCameraPixels included).
  void validate() const;
};

/// How a pixel index (u, v) maps to the continuous image plane.
enum class PixelConvention {
  /// (u, v) is the pixel centre (OpenCV): x = (u - cx) d / fx.
  kPixelCentre,
  /// AO-Planner's released formula: u_n = u/W*2-1 with no half-pixel offset, which equals
  /// x = (u - 0.5 - cx) d / fx for a centred camera (REFERENCE.md "Pixel -> 3D").
  kAoPlanner,
};

/// Parses "pixel_centre" | "ao_planner". @throws InvalidArgument.
PixelConvention parsePixelConvention(const std::string& name);

/// A pinhole camera: unprojects pixels with planar z-depth into the camera frame C (OpenCV axes).
class CameraModel {
 public:
  explicit CameraModel(const CameraIntrinsics& intrinsics,
                       PixelConvention convention = PixelConvention::kPixelCentre);

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  PixelConvention convention() const { return convention_; }

  /// Camera-frame point p_C (m) of pixel (u, v) with planar depth `depth` (m, along +z of C).
  Eigen::Vector3d unproject(double u, double v, double depth) const;
  /// Unit ray direction in C through pixel (u, v).
  Eigen::Vector3d rayDirection(double u, double v) const;
  /// Pixel (u, v) of a camera-frame point in front of the camera, or nullopt behind it.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_C) const;

 private:
  CameraIntrinsics intrinsics_;
  PixelConvention convention_;
  double offset_;  // subtracted from pixel indices before the pinhole model
};

/// The four views AO-Planner uses, as yaw offsets from the agent's heading.
enum class ViewDirection { kFront = 0, kLeft = 1, kBack = 2, kRight = 3 };

constexpr std::array<ViewDirection, 4> kAllViews = {ViewDirection::kFront, ViewDirection::kLeft,
                                                    ViewDirection::kBack, ViewDirection::kRight};

/// "front", "left", "back", "right".
const char* viewName(ViewDirection view);
/// Yaw offset of a view (rad): front 0, left +pi/2, back pi, right -pi/2.
double viewYawOffset(ViewDirection view);

/// Pose X_WC of a level camera (OpenCV axes) mounted `camera_height` (m) above the agent's foot
/// point, looking along the agent's yaw plus the view's offset.
Eigen::Isometry3d cameraPoseForView(const AgentPose& agent, double camera_height,
                                    ViewDirection view);

/// Pose X_WC of a level camera at p_WC looking along `yaw` (rad) in W.
Eigen::Isometry3d levelCameraPose(const Eigen::Vector3d& p_WC, double yaw);

/// Pose X_WC of a camera at p_WC looking along `yaw` (rad) in W, tilted `pitch_down` (rad) below
/// the horizontal about its own x axis (its x axis stays level).
Eigen::Isometry3d pitchedCameraPose(const Eigen::Vector3d& p_WC, double yaw, double pitch_down);

/// Pose X_WC of a floor camera: as cameraPoseForView, tilted `pitch_down` (rad) toward the floor.
Eigen::Isometry3d floorCameraPoseForView(const AgentPose& agent, double camera_height, ViewDirection view,
                                         double pitch_down);

/// The steepest downward angle (rad below the horizontal of W, z up) of the rays through the
/// camera's pixel centres: pi/2 when the straight-down ray lies within them. Exact (the steepest
/// ray lies on the image's boundary unless straight down is inside it).
double steepestDepression(const CameraModel& camera, const Eigen::Isometry3d& X_WC);

}  // namespace aonav
