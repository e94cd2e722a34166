// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/sim/episode.hpp"

namespace aonav::evaluation {

/// The result row (a line of results.jsonl) of `episode` run under `arm`: ids, whether it called
/// STOP, the tree's status, seconds, the VLN-CE metrics, the episode's stats, "status" ("ok", or
/// "llm_failed" when some step's model calls all failed) and the hash of its setup (RunFolderSetup).
nlohmann::json episodeRow(const sim::Episode& episode, const std::string& arm,
                          const EpisodeOutcome& outcome, const std::string& setup_sha256);
/// The row of an episode that ended with an exception (its scene, the environment, a node, the
/// tree's tick budget): status "error" with the message in "error", counted as a failure. Nothing
/// of the episode is known: SR, OSR, SPL and nDTW are 0, NE is the start's geodesic distance to the
/// goal (as if it had not moved), the counters are 0.
nlohmann::json errorRow(const sim::Episode& episode, const std::string& arm, double seconds, const std::string& error,
                        const std::string& setup_sha256);

/// Why `row` is not a complete result row with the fields and types aonav writes ("" when it is).
std::string resultRowProblem(const nlohmann::json& row);

/// Finished (episode_id, arm) pairs of a results file: only complete rows count (their rows go to
/// `rows` when given). Every other line is reported on stderr with its file and line number when
/// `consequence` (what happens to it) is given, and counted in `skipped`, so a damaged row makes
/// its episode run again instead of silently counting as done.
std::set<std::pair<std::string, std::string>> finishedRows(const std::string& file, std::vector<nlohmann::json>* rows,
                                                           const char* consequence, size_t* skipped = nullptr);
/// The complete rows of `dir`/results.jsonl (other lines are left out silently).
std::vector<nlohmann::json> readResults(const std::string& dir);
/// The rows of episodes that failed with an error ("status": "error", the message in "error").
std::vector<const nlohmann::json*> failedEpisodes(const std::vector<nlohmann::json>& rows);
/// @throws InvalidArgument (exit 2) saying how many of `rows` (read from `results`) failed and the
/// first one's error, when any did; the run has already written every row and its answer.
void throwIfEpisodesFailed(const std::vector<nlohmann::json>& rows, const std::string& results);

}  // namespace aonav::evaluation
