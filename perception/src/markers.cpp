// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/markers.hpp"

#include <cmath>

#include "aonav/common/errors.hpp"

namespace aonav::perception {

void MarkerGridParams::validate() const {
  requireParam(spacing_at_512 >= 4 && spacing_at_512 <= 256, "markers.spacing_at_512", spacing_at_512, "must be in [4, 256] px");
  requireParam(count >= 1 && count <= 64, "markers.count", count, "must be in [1, 64]");
  requireParam(max_markers >= 1 && max_markers <= 1000, "markers.max_markers", max_markers, "must be in [1, 1000]");
}

ViewMarkers sampleMarkers(const ObservationView& view, const GroundMask& mask, const AgentPose& agent,
                          const MarkerGridParams& params) {
  params.validate();
  const int W = view.intrinsics.width;
  const int H = view.intrinsics.height;
  if (mask.width != W || mask.height != H) {
    throwInvalid(std::string("mask of view ") + viewName(view.direction),
                 std::to_string(mask.width) + "x" + std::to_string(mask.height),
                 "does not match the view's " + std::to_string(W) + "x" + std::to_string(H));
  }
  ViewMarkers out;
  out.view = view.direction;
  Marker foot;
  foot.id = 0;
  foot.pixel = Eigen::Vector2d(W / 2.0, H - 1);
  foot.p_W = agent.p_WB;
  out.markers.push_back(foot);
  const CameraModel camera(view.intrinsics);
  const int spacing = std::max(1, static_cast<int>(std::lround(params.spacing_at_512 * W / 512.0)));
  for (int i = 1; i <= params.count; ++i) {
    const int v = H - 1 - spacing * i;
    if (v < 0) break;
    for (int j = 1; j <= params.count; ++j) {
      const int u = spacing * j;
      if (u >= W) break;
      if (mask.at(u, v) == 0) continue;
      const float d = view.depth.empty() ? 0.0f : view.depth.at(u, v);
      if (!std::isfinite(d) || d <= 0.0f) continue;
      Marker m;
      m.id = static_cast<int>(out.markers.size());
      m.pixel = Eigen::Vector2d(u, v);
      m.p_W = view.X_WC * camera.unproject(u, v, d);
      out.markers.push_back(m);
    }
  }
  const int grid = static_cast<int>(out.markers.size()) - 1;
  if (grid == 0) {
    out.skipped = true;
    out.skip_reason = "no ground visible";
  } else if (grid > params.max_markers) {
    out.skipped = true;
    out.skip_reason = std::to_string(grid) + " markers (> " + std::to_string(params.max_markers) + "): facing a wall";
  }
  return out;
}

}  // namespace aonav::perception
