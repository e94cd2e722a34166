// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/evaluation/arm_summary.hpp"

namespace aonav::evaluation {

/// The parts of a comparison's summary.md and results.csv (compareArms writes them). `rows` holds
/// the result rows of each arm of `arms` (every arm present, maybe without rows).

/// The summary table (one row per arm, in order) and a line per arm whose episodes failed with an error.
std::string summaryTableMarkdown(const std::vector<ArmSummary>& summaries);
/// What every column of the summary table means (written under the table).
std::string comparisonColumnDefinitions();
/// Each arm's false alarms by true clearance band ("not recorded" for an arm none of whose rows did).
std::string clearanceMarkdown(const std::vector<ArmSummary>& summaries);
/// Paired (same episode) differences of SR, SPL and collisions of every arm against the first
/// (pairedDifference): {"ARM_minus_FIRST": {metric: ...}}; `markdown` gets their section.
nlohmann::json pairedAgainstFirst(const std::vector<std::string>& arms,
                                  const std::map<std::string, std::vector<nlohmann::json>>& rows, std::string& markdown);
/// results.csv: a line per (arm, episode) with its metrics and counters; a band's cells empty in a
/// row written before the judge measured clearance (not 0).
std::string resultsCsv(const std::vector<std::string>& arms, const std::map<std::string, std::vector<nlohmann::json>>& rows);

}  // namespace aonav::evaluation
