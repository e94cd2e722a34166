// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

namespace aonav {
namespace {

TEST(CameraIntrinsics, FromHfovGivesAoPlannerFocalLength) {
  const CameraIntrinsics k = CameraIntrinsics::fromHfov(512, 512, kPi / 2);
  EXPECT_NEAR(k.fx, 256.0, 1e-9);
  EXPECT_NEAR(k.fy, 256.0, 1e-9);
  EXPECT_NEAR(k.cx, 255.5, 1e-12);
  EXPECT_NEAR(k.hfov(), kPi / 2, 1e-12);
}

TEST(CameraIntrinsics, RejectsBadFieldsByName) {
  CameraIntrinsics k;
  k.fx = -1.0;
  try {
    k.validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("camera.fx"), std::string::npos);
  }
  EXPECT_THROW(CameraIntrinsics::fromHfov(0, 512, 1.0), InvalidArgument);
  EXPECT_THROW(CameraIntrinsics::fromHfov(512, 512, kPi), InvalidArgument);
}

TEST(CameraModel, AoPlannerConventionMatchesTheirFormula) {
  const int W = 512;
  const double hfov = kPi / 2;
  const CameraModel camera(CameraIntrinsics::fromHfov(W, W, hfov), PixelConvention::kAoPlanner);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> pixel(0, W - 1);
  std::uniform_real_distribution<double> depth(0.2, 9.0);
  for (int i = 0; i < 200; ++i) {
    const int u = pixel(rng);
    const int v = pixel(rng);
    const double d = depth(rng);
    // Their formula, in OpenGL camera axes (x right, y up, z back).
    const double un = u / static_cast<double>(W) * 2.0 - 1.0;
    const double vn = 1.0 - v / static_cast<double>(W) * 2.0;
    const Eigen::Vector3d gl(un * d * std::tan(hfov / 2), vn * d * std::tan(hfov / 2), -d);
    const Eigen::Vector3d cv = camera.unproject(u, v, d);
    EXPECT_NEAR(cv.x(), gl.x(), 1e-9);
    EXPECT_NEAR(cv.y(), -gl.y(), 1e-9);
    EXPECT_NEAR(cv.z(), -gl.z(), 1e-9);
  }
}

TEST(CameraModel, PixelCentreConventionPutsImageCentreOnAxis) {
  const CameraModel camera(CameraIntrinsics::fromHfov(4, 4, kPi / 2));
  // The optical axis passes between pixels 1 and 2; pixel 0's centre is 1.5 px left of it.
  const Eigen::Vector3d p = camera.unproject(0, 0, 1.0);
  EXPECT_NEAR(p.x(), -1.5 / 2.0, 1e-12);
  EXPECT_NEAR(p.y(), -1.5 / 2.0, 1e-12);
  const Eigen::Vector3d q = camera.unproject(1.5, 1.5, 2.0);
  EXPECT_NEAR(q.x(), 0.0, 1e-12);
  EXPECT_NEAR(q.z(), 2.0, 1e-12);
}

TEST(CameraModel, ProjectInvertsUnproject) {
  for (PixelConvention c : {PixelConvention::kPixelCentre, PixelConvention::kAoPlanner}) {
    const CameraModel camera(CameraIntrinsics::fromHfov(640, 480, 1.2), c);
    const Eigen::Vector3d p = camera.unproject(100.25, 300.5, 3.0);
    const auto uv = camera.project(p);
    ASSERT_TRUE(uv.has_value());
    EXPECT_NEAR(uv->x(), 100.25, 1e-9);
    EXPECT_NEAR(uv->y(), 300.5, 1e-9);
    EXPECT_FALSE(camera.project(Eigen::Vector3d(0, 0, -1)).has_value());
  }
}

TEST(ViewPoses, FourViewsLookFrontLeftBackRight) {
  AgentPose agent;
  agent.p_WB = Eigen::Vector3d(1.0, 2.0, 0.5);
  agent.yaw = 0.3;
  const Eigen::Vector3d expected_forward[4] = {
      {std::cos(0.3), std::sin(0.3), 0},
      {std::cos(0.3 + kPi / 2), std::sin(0.3 + kPi / 2), 0},
      {std::cos(0.3 + kPi), std::sin(0.3 + kPi), 0},
      {std::cos(0.3 - kPi / 2), std::sin(0.3 - kPi / 2), 0}};
  for (int i = 0; i < 4; ++i) {
    const Eigen::Isometry3d X_WC = cameraPoseForView(agent, 1.25, kAllViews[i]);
    EXPECT_TRUE((X_WC.linear().col(2) - expected_forward[i]).norm() < 1e-12) << viewName(kAllViews[i]);
    EXPECT_TRUE((X_WC.linear().col(1) - Eigen::Vector3d(0, 0, -1)).norm() < 1e-12);
    EXPECT_NEAR(X_WC.linear().determinant(), 1.0, 1e-12);
    EXPECT_NEAR(X_WC.translation().z(), 1.75, 1e-12);
  }
  // The right view's image x axis points backwards relative to the agent (right of "right").
  const Eigen::Isometry3d right = cameraPoseForView(agent, 1.25, ViewDirection::kRight);
  EXPECT_TRUE((right.linear().col(0) + expected_forward[0]).norm() < 1e-12);
}

// The message validate() throws, or "" when the intrinsics are accepted.
std::string refusalOf(const CameraIntrinsics& k) {
  try {
    k.validate();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(CameraIntrinsics, ImageSizeIsBoundedByNamedLimits) {
  CameraIntrinsics k;
  k.width = kMaxCameraSide + 1;
  EXPECT_NE(refusalOf(k).find("camera.width"), std::string::npos) << refusalOf(k);
  EXPECT_NE(refusalOf(k).find("kMaxCameraSide"), std::string::npos) << refusalOf(k);
  k.width = 512;
  k.height = 0;
  EXPECT_NE(refusalOf(k).find("camera.height"), std::string::npos) << refusalOf(k);
  // Each side within its bound, the product not: 2^15 * 2^15 = 2^30 > 2^26 pixels.
  k.width = kMaxCameraSide;
  k.height = kMaxCameraSide;
  EXPECT_NE(refusalOf(k).find("kMaxCameraPixels"), std::string::npos) << refusalOf(k);
  EXPECT_NE(refusalOf(k).find("32768 x 32768"), std::string::npos) << refusalOf(k);
  // The largest square allowed, and a wide one, are cameras.
  k.width = 8192;
  k.height = 8192;
  EXPECT_EQ(refusalOf(k), "");
  k.width = kMaxCameraSide;
  k.height = 2048;  // exactly 2^26 px
  EXPECT_EQ(refusalOf(k), "");
  k.height = 2049;  // one row more
  EXPECT_THROW(CameraModel{k}, InvalidArgument);
}

TEST(CameraIntrinsics, FromHfovAppliesTheSameBounds) {
  EXPECT_THROW(CameraIntrinsics::fromHfov(100000, 100000, kPi / 2), InvalidArgument);
  EXPECT_THROW(CameraIntrinsics::fromHfov(0, 64, kPi / 2), InvalidArgument);
  EXPECT_NO_THROW(CameraIntrinsics::fromHfov(512, 512, kPi / 2));
}


// Floor cameras: tilted about their own (level) x axis, the bottom rows of four at 45 deg meet
// straight down; steepestDepression is the steepest of every pixel centre's ray, found by asking
// each pixel, over random poses, sizes and fields of view.
TEST(ViewPoses, FloorCamerasTiltTowardTheFloorAndTheirSteepestRayIsExact) {
  AgentPose agent;
  agent.p_WB = Eigen::Vector3d(1.0, 2.0, 0.5);
  agent.yaw = 0.3;
  const Eigen::Isometry3d level = cameraPoseForView(agent, 1.25, ViewDirection::kLeft);
  const Eigen::Isometry3d tilted = floorCameraPoseForView(agent, 1.25, ViewDirection::kLeft, kPi / 4);
  EXPECT_TRUE((tilted.linear().col(0) - level.linear().col(0)).norm() < 1e-12) << "x axis kept level";
  EXPECT_NEAR(tilted.linear().col(2).z(), -std::sin(kPi / 4), 1e-12) << "looks 45 deg down";
  EXPECT_NEAR(tilted.linear().determinant(), 1.0, 1e-12);
  EXPECT_TRUE((tilted.translation() - level.translation()).norm() < 1e-12);
  EXPECT_TRUE(levelCameraPose({1, 2, 3}, 0.7).isApprox(pitchedCameraPose({1, 2, 3}, 0.7, 0.0), 1e-12));

  std::mt19937 rng(5);
  std::uniform_real_distribution<double> yaw(-kPi, kPi), pitch(-0.3, kPi / 2), roll(-0.4, 0.4), fov(0.5, 2.2);
  std::uniform_int_distribution<int> side(16, 64);
  int straight_down = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double hfov = fov(rng);
    const CameraModel camera(CameraIntrinsics::fromHfov(side(rng), side(rng), hfov));
    Eigen::Isometry3d X_WC = pitchedCameraPose({0, 0, 1}, yaw(rng), pitch(rng));
    if (trial % 2) X_WC.linear() = X_WC.linear() * Eigen::AngleAxisd(roll(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const auto& k = camera.intrinsics();
    double steepest = -kPi;
    for (int v = 0; v < k.height; ++v) {
      for (int u = 0; u < k.width; ++u) {
        const Eigen::Vector3d r = X_WC.linear() * camera.unproject(u, v, 1.0);
        steepest = std::max(steepest, std::asin(-r.z() / r.norm()));
      }
    }
    const double got = steepestDepression(camera, X_WC);
    // Never below a pixel's own ray; above it only by what lies between pixel centres.
    EXPECT_GE(got, steepest - 1e-9) << "trial " << trial;
    EXPECT_LE(got, steepest + 3.0 * hfov / k.width + 1e-9) << "trial " << trial;
    if (got >= kPi / 2) ++straight_down;
  }
  EXPECT_GT(straight_down, 0) << "some cameras see straight down";
  const CameraModel vlnce(CameraIntrinsics::fromHfov(256, 256, kPi / 2));
  EXPECT_NEAR(steepestDepression(vlnce, cameraPoseForView(agent, 1.25, ViewDirection::kFront)) * 180 / kPi,
              std::atan(127.5 / 128.0) * 180 / kPi, 1e-9)
      << "a level view's steepest ray: its bottom row's centre";
  EXPECT_NEAR(steepestDepression(vlnce, floorCameraPoseForView(agent, 1.25, ViewDirection::kFront, kPi / 4)) * 180 / kPi,
              45.0 + std::atan(127.5 / 128.0) * 180 / kPi, 1e-9);
}

}  // namespace
}  // namespace aonav
