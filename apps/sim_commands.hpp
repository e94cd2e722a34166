// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"

namespace aonav::apps {

struct RenderOptions {
  std::string scene;
  sim::MeshLoadParams load;
  // One camera:
  std::string intrinsics;  ///< "fx fy cx cy W H"
  std::string pose_file;   ///< 4x4 camera-to-world in the scene file's frame
  std::string depth_out;
  std::string rgb_out;
  // Four views:
  std::string agent_pose;  ///< "x y z yaw" in W
  unsigned seed = 1;
  std::string out;
  int view_size = 512;
};

struct EpisodesOptions {
  std::string scene;
  sim::MeshLoadParams load;
  sim::EpisodeGenParams gen;
  std::string out;
  std::string info;
};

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

int runRender(const RenderOptions& options);
int runEpisodes(const EpisodesOptions& options);
int runMetrics(const MetricsOptions& options);

}  // namespace aonav::apps
