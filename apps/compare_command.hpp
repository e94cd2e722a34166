// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include "propose_command.hpp"

namespace aonav::apps {

struct CompareOptions {
  ConfigOptions config;
  std::string episodes;
  std::string episode_ids;  ///< compare only these episodes (--episode-ids; "" = all)
  std::string arms = "off,check,repair";
  std::string out = "aonav-compare";
  bool dry_run = false;  ///< print the cost estimate (JSON) and exit without running
};

/// Runs the same episodes under each safety arm (shared cassette, same seeds) and writes
/// summary.json, summary.md, results.csv and pictures; prints the side-by-side table.
int runCompare(const CompareOptions& options);

/// Prints the demo's targets (repair arm >= 90 % fewer collisions than off, SR and SPL not lower)
/// against `out`/summary.json.
void printDemoTargets(const std::string& out);

}  // namespace aonav::apps
