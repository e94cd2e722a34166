// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include "aonav/evaluation/prediction_metrics.hpp"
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

/// `aonav metrics`' options: evaluation's (scorePredictions).
using MetricsOptions = evaluation::MetricsOptions;

int runRender(const RenderOptions& options);
int runEpisodes(const EpisodesOptions& options);
int runMetrics(const MetricsOptions& options);

}  // namespace aonav::apps
