// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <random>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::benchmarks::internal {

/// `count` poses every `spacing` metres along a long route through `scene`: navmesh shortest paths
/// between random navigable points, each starting where the last ended, yaw along the route. Fewer
/// when the scene gives no more routes. `length_m` receives the route's length.
std::vector<AgentPose> routePoses(const sim::Scene& scene, std::mt19937& rng, int count, double spacing,
                                  double* length_m = nullptr);

}  // namespace aonav::benchmarks::internal
