// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/components.hpp"

namespace aonav::evaluation {

/// `aonav safety-cost` (issue 23): what the safety layer costs in SR and SPL, every arm on the same
/// episodes of several generated apartments (and OMPL's Home world), sharded over the cores.
struct SafetyCostOptions {
  std::string config_file;             ///< --config, given to every unit ("" = the built-in configuration)
  std::vector<std::string> sets;       ///< --set key=value, given to every unit (scene keys refused)
  std::string out = "aonav-safety-cost";
  int apartments = 8;                  ///< builtin:K for K = first_apartment .. first_apartment + apartments - 1
  int first_apartment = 1;
  int episodes_per_scene = 32;         ///< generated episodes per apartment
  std::string home;                    ///< a mesh file run as one more scene ("" = none)
  double home_scale = 0.0254;          ///< its units to metres (OMPL's Home world is in inches)
  int home_episodes = 16;              ///< generated episodes in it
  int home_seed = 1;                   ///< run.seed of its episodes
  /// run.min_geodesic of the generated episodes (m): 6 = twice the goal radius, so no route's goal is
  /// within reach from its start's half (the generator warns about shorter ones).
  double min_geodesic = 6.0;
  std::string arms = "off,check,repair,oracle";
  int jobs = 1;                        ///< units run at once (the CLI's default: hardware threads)
  bool dry_run = false;                ///< the plan (JSON) only; nothing written
  bool report_only = false;            ///< only re-aggregate `out` from its plan.json and results
  bool resume_other_build = false;     ///< --resume-other-build, passed to every unit's aonav run
};

/// The label of the `oracle` arm wherever it is reported: it is the upper bound, never a result of
/// the safety layer.
inline constexpr const char* kOracleArmLabel = "oracle (upper bound: mesh judge, simulator only)";

/// What a safety-cost invocation answers: its JSON answer (the plan for --dry-run; else the summary
/// and the files), and, when a unit failed, the message naming the failed units ("" when none did).
struct SafetyCostReport {
  nlohmann::json answer;
  std::string failure;
};

/// Validates the options (@throws InvalidArgument naming the option and its value, before anything
/// is written); then, unless --dry-run or --report-only: generates each scene's episodes once
/// (`out`/scenes/NAME/episodes.json.gz), runs every (scene, arm) unit as a child `aonav run` of
/// this binary (/proc/self/exe; at most --jobs at once, longest first; logs in
/// `out`/scenes/NAME/ARM.log; a rerun resumes), and writes `out`/summary.json and summary.md
/// (pooled and per-scene tables, paired bootstrap differences, the targets). Progress on
/// stderr. `secrets` as for runArm (the units' folders are checked as their aonav run checks them).
SafetyCostReport runSafetyCost(const SafetyCostOptions& options, const executive::SecretLookup& secrets);

/// The summary of a safety-cost folder from its plan.json, run.json (when present) and the units'
/// results.jsonl rows: pooled and per-scene arms, paired differences, targets, machine facts.
nlohmann::json summariseSafetyCost(const std::string& out);

}  // namespace aonav::evaluation
