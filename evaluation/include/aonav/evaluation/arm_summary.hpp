// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/evaluation/judge_stats.hpp"

namespace aonav::evaluation {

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
  /// False alarms (truly free raw candidates the validator refused) by reason (JudgeStats::FalseAlarms).
  long false_alarms_near_surface = 0, false_alarms_collision = 0, false_alarms_unknown = 0,
       false_alarms_unsupported = 0, false_alarms_budget = 0;

  /// Truly free raw candidates and the refused ones by true clearance band
  /// (JudgeStats::ClearanceBands), summed over the rows that recorded them: rows written before
  /// the judge measured clearance lack stats.false_alarms_by_clearance and are not counted (they
  /// are not recorded, not zero); clearance_recorded_episodes says how many rows were.
  long clearance_recorded_episodes = 0;
  long clearance_truly_free[JudgeStats::ClearanceBands::kBands] = {};
  long clearance_refused[JudgeStats::ClearanceBands::kBands] = {};
  /// safety.provisional (JudgeStats::Provisional), summed; rows without them read as 0.
  long provisional_truly_free = 0, provisional_truly_colliding = 0, provisional_chosen_truly_free = 0,
       provisional_completed_truly_free = 0, provisional_horizons = 0;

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

/// Per-arm summaries of result rows: {ARM: toJson(summariseArm(ARM, its rows))}.
nlohmann::json summarise(const std::vector<nlohmann::json>& rows);

}  // namespace aonav::evaluation
