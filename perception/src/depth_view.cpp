// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/depth_view.hpp"

#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"

namespace aonav::perception {

ZeroDepth parseZeroDepth(const std::string& name) {
  if (name == "invalid") return ZeroDepth::kInvalid;
  if (name == "no_return") return ZeroDepth::kNoReturn;
  throwInvalid("map.zero_depth", name, "expected invalid or no_return");
}

DepthStats& DepthStats::operator+=(const DepthStats& other) {
  pixels += other.pixels;
  hits += other.hits;
  beyond_max_range += other.beyond_max_range;
  positive_infinity += other.positive_infinity;
  zero += other.zero;
  nan += other.nan;
  negative += other.negative;
  below_min_range += other.below_min_range;
  out_of_map += other.out_of_map;
  return *this;
}

std::vector<DepthView> depthViewsOf(const Observation& observation) {
  std::vector<DepthView> views;
  for (const auto* list : {&observation.views, &observation.map_views}) {
    for (const ObservationView& v : *list) {
      if (v.depth.empty()) continue;
      views.push_back({v.depth, CameraModel(v.intrinsics), v.X_WC});
    }
  }
  return views;
}

void validateDepthView(const DepthView& view, const std::string& name) {
  const DepthImage& depth = view.depth;
  const CameraIntrinsics& k = view.camera.intrinsics();
  std::ostringstream size;
  size << depth.width << "x" << depth.height << "x" << depth.channels << " (" << depth.data.size()
       << " values)";
  if (!depth.consistent()) {
    throw InvalidArgument(name + " = " + size.str() +
                          ": malformed depth image (buffer size does not match its dimensions)");
  }
  if (depth.channels != 1) {
    throw InvalidArgument(name + " = " + size.str() + ": a depth image has one channel");
  }
  if (depth.width != k.width || depth.height != k.height) {
    throw InvalidArgument(name + " = " + size.str() + ": does not match the camera's " +
                          std::to_string(k.width) + "x" + std::to_string(k.height));
  }
  if (!isFiniteRigidTransform(view.X_WC)) throw InvalidArgument(name + ".X_WC: not a finite rigid transform");
}

}  // namespace aonav::perception
