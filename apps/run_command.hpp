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
  std::string capture_failures;  ///< write failing steps as regression cases here ("" = off)
  bool dry_run = false;          ///< print the cost estimate (JSON) and exit without running
  std::string episode_ids;   ///< run only these episodes of the file (--episode-ids; "" = all)
  bool resume_other_build = false;  ///< --resume-other-build: accept rows another aonav build made (RunFolderSetup)
};

struct MergeOptions {
  std::vector<std::string> inputs;
  std::string out;
  bool resume_other_build = false;  ///< --resume-other-build: join shards made by different aonav builds
};

/// `aonav run`: evaluation::runSplit under `out`'s FolderLock (or, with --dry-run, the cost
/// estimate), the answer on stdout; exit 2 after it when an episode failed with an error.
int runRun(const RunOptions& options);
/// `aonav merge`: evaluation::mergeRunFolders under `out`'s FolderLock, the answer on stdout.
int runMerge(const MergeOptions& options);

}  // namespace aonav::apps
