// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "aonav/sim/mesh_loader.hpp"

namespace aonav::evaluation {

/// What `aonav metrics` scores: VLN-CE predictions {episode_id: [{position, heading, stop}, ...]}
/// (Habitat frame) against an episode file.
struct MetricsOptions {
  std::string episodes;
  std::string predictions;
  std::string scene;         ///< one mesh (or builtin:K) every scored episode's scene_id must match
  std::string scenes_dir;    ///< or: a scene dataset folder each episode's scene_id is resolved under
  std::string ground_truth;
  std::string episode_ids;   ///< score only these episodes ("" = all of the episode file)
  int max_steps = 500;       ///< VLN-CE's step limit: longer predictions are cut there
  sim::MeshLoadParams load;
  bool up_given = false;     ///< --up was given (else Habitat dataset ids load y up under --scenes-dir)
};

/// VLN-CE's metrics of the predictions, per episode and aggregated, with geodesic distances on the
/// scenes' navmeshes (--scene or --scenes-dir; scenes loaded one at a time) or, without a scene,
/// straight-line ones (named *_euclidean); an episode without a prediction scores as a failure.
/// Notes on missing and unknown predictions go to stderr. @throws InvalidArgument naming the file,
/// episode and field of bad input (no scored prediction, a wrong scene, a first step away from the
/// start, a final position the navmesh cannot reach, a missing ground truth).
nlohmann::json scorePredictions(const MetricsOptions& options);

}  // namespace aonav::evaluation
