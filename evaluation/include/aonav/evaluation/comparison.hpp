// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/components.hpp"

namespace aonav::evaluation {

/// What `aonav compare` compares.
struct ComparisonSpec {
  std::string config_file;         ///< --config ("" = the built-in configuration)
  std::vector<std::string> sets;   ///< --set key=value, for every arm
  std::string episodes;            ///< E.json.gz; empty = generate run.episodes on sim.scene (saved in `out`)
  std::string episode_ids;         ///< compare only these episodes ("" = all)
  std::vector<std::string> arms;   ///< safety modes (off, check, repair, oracle), each once; the first is the reference
  std::string out;                 ///< the comparison folder, one sub-folder per arm
  bool resume_other_build = false;  ///< accept rows another aonav build made (RunFolderSetup)
};

/// The --dry-run answer: the cost estimate of every arm (dryRunEstimate); nothing is written, nothing is run.
nlohmann::json comparisonDryRun(const ComparisonSpec& spec);

/// Runs the same episodes under each arm (runArm into `out`/ARM under its FolderLock and `out`'s;
/// shared cassette, same seeds, one llm.budget_usd for all) and writes summary.json, summary.md
/// (the table, every column defined under it, false alarms by clearance, paired differences against
/// the first arm, the setup), results.csv and pictures; returns the JSON answer (the summary and
/// the files written). Every arm's folder is checked (requireSameSetup) before the first arm runs,
/// so no arm spends model calls before another arm's refusal. `secrets` as for runArm.
nlohmann::json compareArms(const ComparisonSpec& spec, const executive::SecretLookup& secrets);

}  // namespace aonav::evaluation
