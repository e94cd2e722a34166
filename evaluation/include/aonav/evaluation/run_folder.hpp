// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/components.hpp"
#include "aonav/executive/config.hpp"

namespace aonav::evaluation {

/// What `aonav run` runs into one folder.
struct SplitRun {
  std::string episodes;          ///< E.json.gz; empty = generate run.episodes on sim.scene (saved in `out`)
  std::string episode_ids;       ///< run only these episodes of the file ("" = all)
  std::string out;               ///< the run folder; the caller holds its FolderLock
  size_t shard = 0, shards = 1;  ///< this shard of `shards` (whole scenes to a shard)
  std::string capture_failures;  ///< write failing steps as regression cases here ("" = off)
  bool resume_other_build = false;  ///< accept rows another aonav build made (RunFolderSetup)
};

/// What a run reports: its JSON answer, the rows of its episodes and the results file they are in.
struct RunReport {
  nlohmann::json answer;  ///< {out, results, scenes_loaded, summary, setup, stopped, budget, episodes_not_run, failed_episodes}
  std::vector<nlohmann::json> rows;
  std::string results;
};

/// Runs (or resumes) the episodes of `run` under `config` (runArm, within llm.budget_usd) and
/// summarises this run's episodes only: a row of another episode set in the folder is named on
/// stderr and left out (it would change the averages). The caller prints the answer and then calls
/// throwIfEpisodesFailed(rows, results).
RunReport runSplit(const executive::AonavConfig& config, const executive::SecretLookup& secrets, const SplitRun& run);

/// `aonav merge`: joins the complete rows of each folder's results.jsonl into `out`/results.jsonl
/// (the first row of an (episode, arm) counts), with setup.json (mergedSetup, checked before
/// anything is written) and the episodes' records (mergeEpisodeRecords). The caller holds `out`'s
/// FolderLock. Returns the JSON answer. @throws InvalidArgument naming a folder without results.
nlohmann::json mergeRunFolders(const std::vector<std::string>& inputs, const std::string& out, bool resume_other_build);

}  // namespace aonav::evaluation
