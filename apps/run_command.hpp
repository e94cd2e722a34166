// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/navigation.hpp"
#include "cost_control.hpp"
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

int runRun(const RunOptions& options);

/// The configuration `aonav run --config FILE --set ...` runs with: loadConfig, and with a model a
/// cassette (llm.cassette.mode off becomes replay_or_record).
executive::AonavConfig runConfig(const std::string& config_file, std::vector<std::string> sets);
/// What runArm checks before it writes anything into `out`: every result row there was made with
/// the setup it would have under `config` (RunFolderSetup). @throws InvalidArgument naming the
/// folder, the rows and every key that differs (rows of another aonav build among them unless
/// `resume_other_build`).
void requireSameSetup(const executive::AonavConfig& config, const sim::EpisodeSet& set, const std::string& out,
                      bool resume_other_build = false);

/// "i/N" of --shard: two decimal integers, 0 <= i < N. @throws InvalidArgument naming --shard.
std::pair<size_t, size_t> parseShard(const std::string& text);

/// An exclusive lock on an output folder, held while a run (or merge) writes into it: flock(2) on the
/// folder itself (so deleting a file cannot release it) and on `folder`/.aonav.lock, which holds the
/// holder's pid. The kernel releases both when the holder exits, even on kill -9, so a stale lock
/// file never blocks the next run.
class FolderLock {
 public:
  /// Creates `folder` when missing and takes its lock without waiting. @throws InvalidArgument naming
  /// the folder and the pid of the process holding it, or the lock file when it cannot be used.
  explicit FolderLock(const std::string& folder);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  void release();

  std::string file_;
  int fd_ = -1;         ///< .aonav.lock
  int folder_fd_ = -1;  ///< the folder; -1 where its file system cannot lock a folder
};

/// Why `row` is not a complete result row with the fields and types aonav writes ("" when it is).
std::string resultRowProblem(const nlohmann::json& row);

/// Where an episode's scene comes from and how it is loaded.
struct SceneSource {
  std::string source;         ///< builtin:K or a mesh file
  sim::MeshLoadParams load;   ///< executive::sceneLoadFor (y up for Habitat ids under sim.up auto)
};
/// The scene of an episode's `scene_id`: builtin:K; with sim.scenes_dir, sim::resolveSceneId under
/// it; else sim.scene when the id names it (same path or file name), else the id itself when it is
/// an existing mesh file (absolute or relative to the current folder).
/// @throws InvalidArgument naming the scene_id and how to give its mesh.
SceneSource sceneSourceFor(const std::string& scene_id, const executive::AonavConfig& config);

/// Runs (or resumes) every episode of `set` not yet in `out`/results.jsonl under the config's
/// safety mode; returns the outcomes of the episodes run now. The caller holds `out`'s FolderLock.
/// Episodes run grouped by scene and a shard takes whole scenes (sim::shardEpisodesByScene); scenes
/// are all resolved first, then loaded on demand into a cache of sim.max_cached_scenes.
/// With a `budget`, no episode starts that it does not admit (the arm ends there) and each one
/// run is charged to it. `scenes_loaded` (optional) gets the number of scene loads. Rows already
/// in `out` made with another setup are refused before anything is written (RunFolderSetup; rows
/// of another aonav build accepted only with `resume_other_build`).
std::vector<executive::EpisodeOutcome> runArm(executive::AonavConfig config, const sim::EpisodeSet& set,
                                              const std::string& out, size_t shard, size_t shards,
                                              const std::string& capture_dir = "", CostBudget* budget = nullptr,
                                              size_t* scenes_loaded = nullptr, bool resume_other_build = false);
/// The episodes of `set` that runArm would run for `config` in `out` (not finished there, this shard).
std::vector<const sim::Episode*> episodesToRun(const executive::AonavConfig& config, const sim::EpisodeSet& set,
                                               const std::string& out, size_t shard, size_t shards);
/// The `--dry-run` answer of run and compare: the estimate of estimateCost() for the episodes of
/// `episodes_option` (read, not run; kept to `episode_ids` when given) or `config`'s run.episodes
/// generated ones (not generated). Every scene of those episodes (or sim.scene, for generated
/// ones) is resolved first, as the run resolves them before its first episode.
/// @throws InvalidArgument naming the missing scenes (the count, the first one's reason, the others' ids).
nlohmann::json dryRunEstimate(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                              const std::string& episodes_option, size_t shard, size_t shards,
                              const std::string& episode_ids = "");
/// @throws InvalidArgument naming `file`, the scene and the field when the set's scene_load (how
/// its scenes were loaded when the episodes were made) differs from how `config` loads a scene.
void requireSceneFrames(const sim::EpisodeSet& set, const executive::AonavConfig& config, const std::string& file);
/// The episodes of a run: the given file, those saved in `out`, or newly generated (and saved, with
/// the scale and up axis of their scene); a file's scene_load is checked (requireSceneFrames).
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
  long guarded_steps = 0, guard_stops = 0;  ///< actions the execution guard judged; paths it stopped
  double added_length = 0, llm_latency = 0, overhead_ms = 0, repaired_truly_colliding = 0;
  long failed = 0;  ///< episodes that ended with an error (status "error": SR 0, never a success)
  long decisions = 0, candidates = 0;
  long truly_free_candidates = 0;     ///< raw candidates that are not truly unsafe
  long truly_free_unusable = 0;       ///< of which not usable in the arm
  long decisions_without_usable = 0;  ///< decisions with no usable candidate
  /// False alarms (truly free raw candidates the validator refused) by reason (EpisodeStats::FalseAlarms).
  long false_alarms_near_surface = 0, false_alarms_collision = 0, false_alarms_unknown = 0,
       false_alarms_unsupported = 0, false_alarms_budget = 0;

  /// Truly free raw candidates and the refused ones by true clearance band
  /// (EpisodeStats::ClearanceBands), summed over the rows that recorded them: rows written before
  /// the judge measured clearance lack stats.false_alarms_by_clearance and are not counted (they
  /// are not recorded, not zero); clearance_recorded_episodes says how many rows were.
  long clearance_recorded_episodes = 0;
  long clearance_truly_free[executive::EpisodeStats::ClearanceBands::kBands] = {};
  long clearance_refused[executive::EpisodeStats::ClearanceBands::kBands] = {};

  long falseAlarms() const;
  /// `count` / truly_free_candidates, 0 when there is none.
  double perTrulyFree(long count) const;
  double falseAlarmRate() const { return perTrulyFree(falseAlarms()); }
  /// Validator misses (false negatives) / truly colliding proposals, 0 when there is none.
  double missRate() const;
  /// Decisions without a usable candidate / decisions, 0 when there is none.
  double noUsableRate() const;
};
ArmSummary summariseArm(const std::string& arm, const std::vector<nlohmann::json>& rows);
/// The JSON key of clearance band `band` (0 .. ClearanceBands::kBands - 1) in
/// stats.false_alarms_by_clearance and the summaries: "below_1cm", "1_to_2cm", "2_to_5cm",
/// "5cm_or_more".
const char* clearanceBandKey(int band);
/// The band as a table says it: "< 1 cm", "1–2 cm", "2–5 cm", "≥ 5 cm".
const char* clearanceBandLabel(int band);
/// Mean of paired (per-episode) differences with a 95 % bootstrap interval (2000 resamples, fixed
/// seed): {"mean", "ci95": [lo, hi], "episodes"}; null for none. `compare` and `safety-cost` use it.
nlohmann::json pairedDifference(const std::vector<double>& differences);
nlohmann::json toJson(const ArmSummary& summary);

/// Per-arm summaries of result rows.
nlohmann::json summarise(const std::vector<nlohmann::json>& rows);
/// The rows of episodes that failed with an error ("status": "error", the message in "error").
std::vector<const nlohmann::json*> failedEpisodes(const std::vector<nlohmann::json>& rows);
/// @throws InvalidArgument (exit 2) saying how many of `rows` (read from `results`) failed and the
/// first one's error, when any did; the run has already written every row and its answer.
void throwIfEpisodesFailed(const std::vector<nlohmann::json>& rows, const std::string& results);
int runMerge(const MergeOptions& options);

}  // namespace aonav::apps
