// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::testing {

/// The one episode the generator makes on `scene` with `seed` and a start-goal geodesic distance
/// in [min_geodesic, max_geodesic] m.
inline sim::Episode oneEpisode(const sim::Scene& scene, unsigned seed, double min_geodesic, double max_geodesic) {
  sim::EpisodeGenParams gen;
  gen.count = 1;
  gen.seed = seed;
  gen.min_geodesic = min_geodesic;
  gen.max_geodesic = max_geodesic;
  return sim::generateEpisodes(scene, gen).front();
}

}  // namespace aonav::testing
