// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "propose_command.hpp"

namespace aonav::apps {

/// `aonav safety-cost` (issue 23): what the safety layer costs in SR and SPL, every arm on the same
/// episodes of several generated apartments (and OMPL's Home world), sharded over the cores.
struct SafetyCostOptions {
  ConfigOptions config;                ///< --config and --set, given to every unit (scene keys refused)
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
  bool dry_run = false;                ///< print the plan (JSON) and exit without writing anything
  bool report_only = false;            ///< only re-aggregate `out` from its plan.json and results
  bool resume_other_build = false;     ///< --resume-other-build, passed to every unit's aonav run
};

/// The label of the `oracle` arm wherever it is reported: it is the upper bound, never a result of
/// the safety layer.
inline constexpr const char* kOracleArmLabel = "oracle (upper bound: mesh judge, simulator only)";

/// Validates the options (@throws InvalidArgument naming the option and its value, before anything
/// is written); then, unless --dry-run or --report-only: generates each scene's episodes once
/// (`out`/scenes/NAME/episodes.json.gz), runs every (scene, arm) unit as a child `aonav run` (at most
/// --jobs at once, longest first; logs in `out`/scenes/NAME/ARM.log; a rerun resumes), and writes
/// `out`/summary.json and summary.md (pooled and per-scene tables, paired bootstrap differences, the
/// issue's targets). Prints one JSON answer on stdout; exits 2 at the end when a unit failed.
int runSafetyCost(const SafetyCostOptions& options);

/// The summary of a safety-cost folder from its plan.json, run.json (when present) and the units'
/// results.jsonl rows: pooled and per-scene arms, paired differences, targets, machine facts.
nlohmann::json summariseSafetyCost(const std::string& out);

}  // namespace aonav::apps
