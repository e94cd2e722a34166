// SPDX-License-Identifier: Apache-2.0
#pragma once

// The world points of a depth image's returns, computed the plain way: the reference a map update
// is checked and timed against (the cloud a caller hands OctoMap's insertPointCloud).

#include <cmath>

#include <Eigen/Geometry>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/image.hpp"

namespace aonav {

/// Calls `visit(p_W)` for each finite positive depth d of `depth` (a camera.intrinsics()-sized
/// planar z-depth image, m) with its world point p_W = X_WC * camera.unproject(u, v, d) (W, m), row
/// by row. Zero, negative and non-finite depths (no measurement) are skipped.
template <typename Visit>
void forEachReturnPoint(const DepthImage& depth, const CameraModel& camera, const Eigen::Isometry3d& X_WC,
                        Visit visit) {
  const CameraIntrinsics& k = camera.intrinsics();
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const float d = depth.at(u, v);
      if (!std::isfinite(d) || d <= 0.0f) continue;
      visit(Eigen::Vector3d(X_WC * camera.unproject(u, v, d)));
    }
  }
}

}  // namespace aonav
