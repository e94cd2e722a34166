// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {

struct EpisodeGenParams {
  int count = 10;               ///< episodes to generate, in [1, 100000]
  unsigned seed = 1;
  double min_geodesic = 4.0;    ///< (m), > 0
  double max_geodesic = 15.0;   ///< (m), >= min_geodesic; R2R-CE averages about 10 m
  double waypoint_spacing = 2.0;///< reference_path points at most this far apart (m), > 0
  double goal_radius = 3.0;     ///< success radius written to the goals (m)
  int max_attempts = 20000;     ///< sampling attempts before giving up, >= count

  /// @throws InvalidArgument naming the bad field ("episodes.<field>").
  void validate() const;
};

/// Samples start and goal on the scene's main floor with geodesic distance in range, the
/// shortest path (densified) as reference path, and an instruction written from the route.
/// @throws InvalidArgument when too few valid pairs are found within max_attempts.
std::vector<Episode> generateEpisodes(const Scene& scene, const EpisodeGenParams& params);

/// Writes an instruction for a route: the labelled objects it passes, its turns and the rooms it
/// enters ("Walk past the sofa, turn left into the kitchen and stop by the fridge."), or generic
/// distances and turns when the scene has no labels.
std::string describeRoute(const Scene& scene, const Path3& route);

}  // namespace aonav::sim
