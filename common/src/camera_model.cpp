// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/camera_model.hpp"

#include <algorithm>
#include <array>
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
  return pitchedCameraPose(p_WC, yaw, 0.0);
}

Eigen::Isometry3d pitchedCameraPose(const Eigen::Vector3d& p_WC, double yaw, double pitch_down) {
  // Columns of R_WC are the camera axes in W: x right, y down, z forward (x cross y = z).
  const Eigen::Vector3d forward(std::cos(pitch_down) * std::cos(yaw), std::cos(pitch_down) * std::sin(yaw),
                                -std::sin(pitch_down));
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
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

Eigen::Isometry3d floorCameraPoseForView(const AgentPose& agent, double camera_height, ViewDirection view,
                                         double pitch_down) {
  return pitchedCameraPose(agent.p_WB + Eigen::Vector3d(0.0, 0.0, camera_height),
                           agent.yaw + viewYawOffset(view), pitch_down);
}

double steepestDepression(const CameraModel& camera, const Eigen::Isometry3d& X_WC) {
  const CameraIntrinsics& k = camera.intrinsics();
  const Eigen::Matrix3d& R_WC = X_WC.linear();
  // Straight down within the image (between the outermost pixel centres): the steepest possible.
  const Eigen::Vector3d down_C = R_WC.transpose() * Eigen::Vector3d(0.0, 0.0, -1.0);
  if (const auto px = camera.project(down_C)) {
    if (px->x() >= 0.0 && px->x() <= k.width - 1.0 && px->y() >= 0.0 && px->y() <= k.height - 1.0) {
      return kPi / 2.0;
    }
  }
  // Otherwise the steepest ray lies on the image's boundary (depression has no other critical point
  // on the sphere). Along an edge's rays r(t) = a + t b, the sine of the depression -r_z / |r| has
  // one critical point, where (a_z a.b - b_z |a|^2) + t (a_z |b|^2 - b_z a.b) = 0.
  const std::array<Eigen::Vector2d, 4> corners = {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(k.width - 1.0, 0.0),
                                                  Eigen::Vector2d(k.width - 1.0, k.height - 1.0),
                                                  Eigen::Vector2d(0.0, k.height - 1.0)};
  auto ray = [&](const Eigen::Vector2d& px) { return Eigen::Vector3d(R_WC * camera.unproject(px.x(), px.y(), 1.0)); };
  auto sine = [](const Eigen::Vector3d& r) { return -r.z() / r.norm(); };
  double best = -1.0;
  for (size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector3d a = ray(corners[i]);
    const Eigen::Vector3d b = ray(corners[(i + 1) % corners.size()]) - a;
    best = std::max({best, sine(a), sine(a + b)});
    const double slope = a.z() * b.squaredNorm() - b.z() * a.dot(b);
    if (std::fabs(slope) > 1e-15) {
      const double t = (b.z() * a.squaredNorm() - a.z() * a.dot(b)) / slope;
      if (t > 0.0 && t < 1.0) best = std::max(best, sine(a + t * b));
    }
  }
  return std::asin(std::clamp(best, -1.0, 1.0));
}

}  // namespace aonav
