// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/components.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/sim/episode.hpp"

namespace aonav::evaluation {

/// The version aonav was built from: `git describe --always --dirty --tags` when it was built,
/// "unknown" outside a git checkout.
const char* aonavVersion();

/// Everything a reader needs to know what a run or comparison was (issue 12): the aonav version;
/// for each arm (name, effective config) its safety mode, the SHA-256 of the effective YAML, each
/// prompt's source (`builtin` or the file) with the SHA-256 of its text, the tree, the proposers
/// (low/high provider, and model for model-backed ones), the fallback and the seeds; the scenes;
/// the episode file with its SHA-256 and episode count. The episode file is `episodes_option` (the
/// --episodes value) or, when empty, the generated set saved as `out`/episodes.json.gz. Hashes are
/// SHA-256 (OpenSSL libcrypto), lower-case hex; `secrets` gives the credentials redacted from the
/// proposers' base_url. @throws InvalidArgument when the file cannot be read.
nlohmann::json runSetup(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                        const sim::EpisodeSet& set, const std::string& episodes_option, const std::string& out,
                        const executive::SecretLookup& secrets);

/// A Markdown section ("## Setup") of a runSetup() document, for summary.md.
std::string setupMarkdown(const nlohmann::json& setup);

/// Lower-case hex SHA-256 of a regular file's bytes, read in 1 MiB pieces (never whole in memory).
/// @throws InvalidArgument naming the file when it is not a regular file or cannot be read, or
/// `limit_name` and `max_bytes` when it is larger.
std::string sha256OfFile(const std::string& file, std::uint64_t max_bytes, const std::string& limit_name);

/// The configuration part of a result row's setup (issue 27 item 7), flat: every key of the
/// effective configuration with credentials redacted, as "a.b.c": value (numbers as doubles, so
/// 1 and 1.0 are one value), and "text of K": the SHA-256 of the text each prompt key K and
/// executive.tree name. Left out, as they do not make a row: safety.mode (each row names its arm),
/// run.* (they make generated episodes, and each row's setup holds its episode), llm.budget_usd
/// (a cap of one invocation: a rerun may raise it), llm.prices.*, the resource limits that only
/// refuse (sim.max_cached_scenes, sim.max_mesh_bytes, sim.max_mesh_vertices,
/// sim.max_mesh_triangles, sim.max_texture_pixels, sim.max_episode_file_bytes,
/// llm.max_response_bytes, llm.cassette.max_line_bytes, llm.cassette.max_file_bytes,
/// executive.max_transition_log_bytes, executive.max_tree_nodes) and the paths whose contents are
/// held otherwise (llm.prompts.*, executive.tree: their texts' hashes; sim.scene, sim.scenes_dir:
/// each row's scene file hash; llm.cassette.path: a cache of answers).
nlohmann::json configSetup(const executive::AonavConfig& config, const executive::SecretLookup& secrets);
/// configSetup's keys from an effective YAML alone (a config.yaml written before rows had setups;
/// no "text of" keys). @throws InvalidArgument naming `where` when it is not YAML.
nlohmann::json configSetupOfYaml(const std::string& yaml, const std::string& where);
/// "KEY: BEFORE then, NOW now" for every key of both flat setups whose value differs, in key order.
/// A key only one of them has (a key another aonav build added or removed, at its default) is not a
/// difference: it goes to `one_sided` when given, for the caller to mention.
std::vector<std::string> setupDifferences(const nlohmann::json& before, const nlohmann::json& now,
                                          std::set<std::string>* one_sided = nullptr);

/// The result rows a merge takes from one shard folder: (arm, setup_sha256 or "" without one).
struct ShardRows {
  std::string folder;
  std::vector<std::pair<std::string, std::string>> rows;
};
/// The setup.json of a merge of `shards` into `out` (aonav merge): every shard's configurations and
/// its rows' setups. @throws InvalidArgument (before anything is written; exit 2) naming the shards
/// and the keys that differ when two shards ran one arm with different configurations, or, unless
/// `resume_other_build` (then said on stderr), with different aonav builds. Rows whose setup their
/// folder's setup.json does not hold (made before setups) are named on stderr, unchecked.
/// @returns the document to write as `out`/setup.json.
nlohmann::json mergedSetup(const std::vector<ShardRows>& shards, bool resume_other_build);
/// Writes `doc` as `out`/setup.json (atomically).
void writeSetupFile(const nlohmann::json& doc, const std::string& out);

/// The setups of a run folder's rows (issue 27 item 7). A row's setup is its configuration
/// (configSetup), its episode (the SHA-256 of the episode's record as read) and its scene (the
/// mesh file's SHA-256, or the builtin id, and the scale and up axis it is loaded with). Each row
/// records the SHA-256 of its setup as "setup_sha256"; `out`/setup.json keeps every setup by that
/// hash, so that a resume under another setup names what differs. Not thread-safe.
class RunFolderSetup {
 public:
  /// The setups of the episodes `mine` (of `set`: those that will run) under `config`, each scene
  /// file hashed once. Then every row of `rows` (the folder's complete rows, any arm) whose episode
  /// is in `set` is compared with the setup it would have now (a row whose scene no longer resolves
  /// by its configuration and episode only); a row written before setups (no setup_sha256) with
  /// `out`/config.yaml. Rows of other episodes are left alone (runs leave them out of summaries).
  /// The aonav build (aonavVersion()) is part of a row's setup: a row made by another build (or
  /// before setups), and a row without setup_sha256 in a folder without config.yaml (nothing to
  /// compare it with), differ unless `resume_other_build` (--resume-other-build) accepts them,
  /// which is then said on stderr with the builds; their keys are still compared.
  /// @throws InvalidArgument (nothing written) naming the folder, how many rows differ and every
  /// key that differs, when any does; or, as runArm would, an episode of `mine` whose scene does
  /// not resolve.
  RunFolderSetup(const executive::AonavConfig& config, const executive::SecretLookup& secrets, const sim::EpisodeSet& set,
                 const std::vector<const sim::Episode*>& mine, const std::string& out,
                 const std::vector<nlohmann::json>& rows, bool resume_other_build = false);

  /// The setup_sha256 of a row of `episode` (one of `mine`).
  const std::string& hashOf(const sim::Episode& episode) const;
  /// Writes `out`/setup.json (atomically): the configuration and the setup of every episode of `mine`.
  void write() const;

 private:
  struct RowSetup {
    std::string hash;
    nlohmann::json parts;  ///< {"aonav_version", "config_sha256", "episode_id", "episode_sha256", "scene_id", "scene_file", "scene_sha256", "scale", "up"}
  };
  RowSetup setupOf(const sim::Episode& episode, const std::string& scene_file, const std::string& scene_sha256,
                   const sim::SceneFrame& frame) const;
  /// The setup `episode` would have now under `config`; each scene file is hashed once into `file_sha256`.
  RowSetup setupNow(const sim::Episode& episode, const executive::AonavConfig& config,
                    std::map<std::string, std::string>& file_sha256) const;
  class RowComparison;

  std::string out_;
  nlohmann::json config_;
  std::string config_sha256_;
  std::map<std::string, RowSetup> by_episode_;  ///< episode_id -> its setup now
};

}  // namespace aonav::evaluation
