// SPDX-License-Identifier: Apache-2.0
#include "route.hpp"

#include <algorithm>
#include <cmath>

namespace aonav::benchmarks::internal {

std::vector<AgentPose> routePoses(const sim::Scene& scene, std::mt19937& rng, int count, double spacing,
                                  double* length_m) {
  std::vector<AgentPose> poses;
  Eigen::Vector3d here = scene.randomNavigablePoint(rng);
  double next = 0.0, along = 0.0;  // distance of the next pose along the route, distance so far
  for (int attempt = 0; attempt < 1000 && static_cast<int>(poses.size()) < count; ++attempt) {
    const Eigen::Vector3d there = scene.randomNavigablePoint(rng);
    const auto path = scene.navmesh().shortestPath(here, there);
    if (!path || path->size() < 2 || pathLength(*path) < 2.0) continue;
    for (size_t k = 0; k + 1 < path->size() && static_cast<int>(poses.size()) < count; ++k) {
      const Eigen::Vector3d d = (*path)[k + 1] - (*path)[k];
      const double length = d.head<2>().norm();
      if (length <= 0.0) continue;
      while (next <= along + length && static_cast<int>(poses.size()) < count) {
        AgentPose agent;
        agent.p_WB = scene.onSurface((*path)[k] + (next - along) / length * d);
        agent.yaw = std::atan2(d.y(), d.x());
        poses.push_back(agent);
        next += spacing;
      }
      along += length;
    }
    here = path->back();
  }
  if (length_m) *length_m = std::min(along, next - spacing);
  return poses;
}

}  // namespace aonav::benchmarks::internal
