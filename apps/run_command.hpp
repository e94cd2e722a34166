// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/navigation.hpp"
#include "propose_command.hpp"

namespace aonav::apps {

struct RunOptions {
  ConfigOptions config;
  std::string episodes;      ///< E.json.gz; empty = generate run.episodes on sim.scene
  std::string safety;        ///< overrides safety.mode when set
  std::string out = "aonav-run";
  std::string shard;         ///< "i/N"
  std::string capture_failures;  ///< write failing steps as regression cases here ("" = off)
  std::string episode_ids;   ///< run only these episodes of the file (--episode-ids; "" = all)
};

struct MergeOptions {
  std::vector<std::string> inputs;
  std::string out;
};

int runRun(const RunOptions& options);

/// An exclusive lock on an output folder, held while a run (or merge) writes into it: flock(2) on
/// `folder`/.aonav.lock, which holds the holder's pid. The kernel releases it when the holder exits,
/// even on kill -9, so a stale lock file never blocks the next run.
class FolderLock {
 public:
  /// Creates `folder` when missing and takes its lock without waiting. @throws InvalidArgument naming
  /// the folder and the pid of the process holding it, or the lock file when it cannot be used.
  explicit FolderLock(const std::string& folder);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  std::string file_;
  int fd_ = -1;
};

/// Why `row` is not a complete result row with the fields and types aonav writes ("" when it is).
std::string resultRowProblem(const nlohmann::json& row);

/// Runs (or resumes) every episode of `set` not yet in `out`/results.jsonl under the config's
/// safety mode; returns the outcomes of the episodes run now. The caller holds `out`'s FolderLock.
std::vector<executive::EpisodeOutcome> runArm(executive::AonavConfig config, const sim::EpisodeSet& set,
                                              const std::string& out, size_t shard, size_t shards,
                                              const std::string& capture_dir = "");
/// The episodes of a run: the given file, those saved in `out`, or newly generated (and saved).
sim::EpisodeSet episodesFor(const executive::AonavConfig& config, const std::string& file, const std::string& out);
/// `set` kept to the ids of `ids_file` (--episode-ids), or whole when it is "". `episodes_name`
/// names the episode file in errors. @throws InvalidArgument naming the id file, line and id.
sim::EpisodeSet withEpisodeIds(sim::EpisodeSet set, const std::string& ids_file, const std::string& episodes_name);
/// The complete rows of `dir`/results.jsonl (other lines are left out silently).
std::vector<nlohmann::json> readResults(const std::string& dir);
/// Means (and sums of counters) of one arm's result rows.
struct ArmSummary {
  std::string arm;
  int episodes = 0;
  double sr = 0, osr = 0, spl = 0, ne = 0, ndtw = 0, collisions = 0;
  long truly_colliding = 0, misses = 0, repairs = 0, llm_calls = 0, tokens = 0, fallbacks = 0;
  long true_positives = 0, unobserved_misses = 0, contact_collisions = 0;
  double added_length = 0, llm_latency = 0, overhead_ms = 0, repaired_truly_colliding = 0;
};
ArmSummary summariseArm(const std::string& arm, const std::vector<nlohmann::json>& rows);
nlohmann::json toJson(const ArmSummary& summary);

/// Per-arm summaries of result rows.
nlohmann::json summarise(const std::vector<nlohmann::json>& rows);
int runMerge(const MergeOptions& options);

}  // namespace aonav::apps
