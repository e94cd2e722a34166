// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/evaluation/cost_control.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/navigation.hpp"

namespace aonav::evaluation {

/// Runs (or resumes) every episode of `set` not yet in `out`/results.jsonl under the config's
/// safety mode; returns the outcomes of the episodes run now. The caller holds `out`'s FolderLock.
/// Each episode is judged (runJudgedEpisode) and recorded as it ends: its result row, its
/// decisions and trajectory (EpisodeRecords), the views of its choices under `out`/choices and its
/// tree's replay under `out`/btlog/ARM; progress on stderr. `secrets` gives the model clients
/// their keys and the credentials redacted from config.yaml.
/// Episodes run grouped by scene and a shard takes whole scenes (sim::shardEpisodesByScene); scenes
/// are all resolved first, then loaded on demand into a cache of sim.max_cached_scenes.
/// With a `budget`, no episode starts that it does not admit (the arm ends there) and each one
/// run is charged to it. `scenes_loaded` (optional) gets the number of scene loads. Rows already
/// in `out` made with another setup are refused before anything is written (RunFolderSetup; rows
/// of another aonav build accepted only with `resume_other_build`).
std::vector<EpisodeOutcome> runArm(executive::AonavConfig config, const executive::SecretLookup& secrets,
                                              const sim::EpisodeSet& set, const std::string& out, size_t shard,
                                              size_t shards, const std::string& capture_dir = "",
                                              CostBudget* budget = nullptr, size_t* scenes_loaded = nullptr,
                                              bool resume_other_build = false);

/// What runArm checks before it writes anything into `out`: every result row there was made with
/// the setup it would have under `config` (RunFolderSetup). @throws InvalidArgument naming the
/// folder, the rows and every key that differs (rows of another aonav build among them unless
/// `resume_other_build`).
void requireSameSetup(const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                      const sim::EpisodeSet& set, const std::string& out, bool resume_other_build = false);

}  // namespace aonav::evaluation
