// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aonav/common/image.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/common/camera_model.hpp"

namespace aonav::perception {

/// One depth image with its camera and pose.
struct DepthView {
  DepthImage depth;         ///< planar z-depth (m); see DepthHandling for special values
  CameraModel camera{CameraIntrinsics{}};
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  ///< camera pose in W (OpenCV axes)
};

/// What a depth value of exactly 0 means.
enum class ZeroDepth {
  kInvalid,   ///< no measurement (3DMatch, Kinect-class sensors): ignored
  kNoReturn,  ///< nothing within range (some renderers): clears up to max range
};

/// Parses "invalid" | "no_return". @throws InvalidArgument.
ZeroDepth parseZeroDepth(const std::string& name);

/// How each class of depth value is treated, following ROS REP 117:
/// - finite d in [min_range, max_range] (range measured along the ray): a hit, the endpoint
///   voxel is occupied and the ray before it is free;
/// - finite d beyond max_range and +inf ("no return"): the ray is cleared up to max_range, no
///   obstacle is added;
/// - NaN, -inf, negative values and finite d below min_range: ignored (counted);
/// - 0: per ZeroDepth.
struct DepthStats {
  size_t pixels = 0;            ///< pixels examined
  size_t hits = 0;              ///< valid endpoints
  size_t beyond_max_range = 0;  ///< finite values beyond max range: free space only
  size_t positive_infinity = 0; ///< +inf: free space only
  size_t zero = 0;              ///< exactly 0 (invalid or no-return, per ZeroDepth)
  size_t nan = 0;               ///< NaN: ignored
  size_t negative = 0;          ///< negative values and -inf: ignored
  size_t below_min_range = 0;   ///< closer than min range: ignored
  size_t out_of_map = 0;        ///< outside the octree's addressable volume: ignored

  DepthStats& operator+=(const DepthStats& other);
};

/// The depth views of an observation, its map-only views (Observation::map_views) after the four
/// (views without depth are left out), for map building.
std::vector<DepthView> depthViewsOf(const Observation& observation);

/// Checks that a view's image is well formed: consistent buffer, one channel, and the same size
/// as its camera. @throws InvalidArgument naming `name` (e.g. "views[2].depth").
void validateDepthView(const DepthView& view, const std::string& name);

}  // namespace aonav::perception
