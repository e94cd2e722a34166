// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "propose_command.hpp"

namespace aonav::apps {

struct RunOptions {
  ConfigOptions config;
  std::string episodes;      ///< E.json.gz; empty = generate run.episodes on sim.scene
  std::string safety;        ///< overrides safety.mode when set
  std::string out = "aonav-run";
  std::string shard;         ///< "i/N"
};

struct MergeOptions {
  std::vector<std::string> inputs;
  std::string out;
};

int runRun(const RunOptions& options);
int runMerge(const MergeOptions& options);

}  // namespace aonav::apps
