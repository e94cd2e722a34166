// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/camera_model.hpp"

#include <cmath>
#include <string>

#include "aonav/common/errors.hpp"

namespace aonav {

CameraIntrinsics CameraIntrinsics::fromHfov(int width, int height, double hfov) {
  requireParam(hfov > 0.0 && hfov < kPi, "camera.hfov", hfov, "must be in (0, pi) rad");
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = (width / 2.0) / std::tan(hfov / 2.0);
  k.fy = k.fx;
  k.cx = width / 2.0 - 0.5;
  k.cy = height / 2.0 - 0.5;
  k.validate();  // the sizes, with their bounds
  return k;
}

double CameraIntrinsics::hfov() const { return 2.0 * std::atan((width / 2.0) / fx); }

void CameraIntrinsics::validate() const {
  requireParam(width > 0 && width <= kMaxCameraSide, "camera.width", width,
               "must be in [1, " + std::to_string(kMaxCameraSide) + "] px (kMaxCameraSide)");
  requireParam(height > 0 && height <= kMaxCameraSide, "camera.height", height,
               "must be in [1, " + std::to_string(kMaxCameraSide) + "] px (kMaxCameraSide)");
  const long long pixels = static_cast<long long>(width) * height;
  requireParam(pixels <= kMaxCameraPixels, "camera.width * camera.height",
               std::to_string(width) + " x " + std::to_string(height) + " = " + std::to_string(pixels),
               "more than " + std::to_string(kMaxCameraPixels) + " px (kMaxCameraPixels)");
  requireParam(std::isfinite(fx) && fx > 0.0, "camera.fx", fx, "must be a finite value > 0");
  requireParam(std::isfinite(fy) && fy > 0.0, "camera.fy", fy, "must be a finite value > 0");
  requireParam(std::isfinite(cx), "camera.cx", cx, "must be finite");
  requireParam(std::isfinite(cy), "camera.cy", cy, "must be finite");
}

PixelConvention parsePixelConvention(const std::string& name) {
  if (name == "pixel_centre" || name == "pixel_center") return PixelConvention::kPixelCentre;
  if (name == "ao_planner") return PixelConvention::kAoPlanner;
  throwInvalid("camera.pixel_convention", name, "expected pixel_centre or ao_planner");
}

CameraModel::CameraModel(const CameraIntrinsics& intrinsics, PixelConvention convention)
    : intrinsics_(intrinsics),
      convention_(convention),
      offset_(convention == PixelConvention::kAoPlanner ? 0.5 : 0.0) {
  intrinsics_.validate();
}

Eigen::Vector3d CameraModel::unproject(double u, double v, double depth) const {
  return {(u - offset_ - intrinsics_.cx) * depth / intrinsics_.fx,
          (v - offset_ - intrinsics_.cy) * depth / intrinsics_.fy, depth};
}

Eigen::Vector3d CameraModel::rayDirection(double u, double v) const {
  return unproject(u, v, 1.0).normalized();
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& p_C) const {
  if (p_C.z() <= 0.0) return std::nullopt;
  return Eigen::Vector2d(intrinsics_.fx * p_C.x() / p_C.z() + intrinsics_.cx + offset_,
                         intrinsics_.fy * p_C.y() / p_C.z() + intrinsics_.cy + offset_);
}

const char* viewName(ViewDirection view) {
  switch (view) {
    case ViewDirection::kFront: return "front";
    case ViewDirection::kLeft: return "left";
    case ViewDirection::kBack: return "back";
    case ViewDirection::kRight: return "right";
  }
  return "unknown";
}

double viewYawOffset(ViewDirection view) {
  switch (view) {
    case ViewDirection::kFront: return 0.0;
    case ViewDirection::kLeft: return kPi / 2.0;
    case ViewDirection::kBack: return kPi;
    case ViewDirection::kRight: return -kPi / 2.0;
  }
  return 0.0;
}

Eigen::Isometry3d levelCameraPose(const Eigen::Vector3d& p_WC, double yaw) {
  // Columns of R_WC are the camera axes in W: x right, y down, z forward.
  const Eigen::Vector3d forward(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d down(0.0, 0.0, -1.0);
  Eigen::Matrix3d R_WC;
  R_WC.col(0) = right;
  R_WC.col(1) = down;
  R_WC.col(2) = forward;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() = R_WC;
  X_WC.translation() = p_WC;
  return X_WC;
}

Eigen::Isometry3d cameraPoseForView(const AgentPose& agent, double camera_height,
                                    ViewDirection view) {
  return levelCameraPose(agent.p_WB + Eigen::Vector3d(0.0, 0.0, camera_height),
                         agent.yaw + viewYawOffset(view));
}

}  // namespace aonav
