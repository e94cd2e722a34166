// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "propose_command.hpp"

namespace aonav::apps {

struct CompareOptions {
  ConfigOptions config;
  std::string episodes;
  std::string episode_ids;  ///< compare only these episodes (--episode-ids; "" = all)
  std::string arms = "off,check,repair";
  std::string out = "aonav-compare";
  bool dry_run = false;  ///< print the cost estimate (JSON) and exit without running
  bool resume_other_build = false;  ///< --resume-other-build: accept rows another aonav build made (RunFolderSetup)
};

/// evaluation::compareArms of the options (--arms parsed: each of off, check, repair, oracle once);
/// returns its JSON answer (the summary and the files written).
nlohmann::json compareArms(const CompareOptions& options);

/// compareArms, then prints its answer on stdout (one JSON document) and where the table is on stderr.
int runCompare(const CompareOptions& options);

/// `aonav demo`: `intro`, then compareArms with the table and the demo's targets on stderr, and the
/// answer with "targets" (each met or not) on stdout.
int runDemoCompare(const CompareOptions& options, const std::string& intro);

/// Prints the demo's targets (repair arm >= 90 % fewer collisions than off, SR and SPL not lower)
/// against `out`/summary.json on stderr; returns whether each is met (null without off and repair).
nlohmann::json printDemoTargets(const std::string& out);

}  // namespace aonav::apps
