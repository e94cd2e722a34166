// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/arm_summary.hpp"

#include <algorithm>
#include <map>
#include <random>
#include <utility>

#include "aonav/sim/metrics.hpp"

namespace aonav::evaluation {

using nlohmann::json;

using ClearanceBands = JudgeStats::ClearanceBands;

const char* clearanceBandKey(int band) {
  static const char* const keys[ClearanceBands::kBands] = {"below_1cm", "1_to_2cm", "2_to_5cm", "5cm_or_more"};
  return keys[band];
}

const char* clearanceBandLabel(int band) {
  static const char* const labels[ClearanceBands::kBands] = {"< 1 cm", "1–2 cm", "2–5 cm", "≥ 5 cm"};
  return labels[band];
}

namespace {

// The keys of a result row's "metrics" (result_rows.cpp) the summary averages, and the fields of
// sim::EpisodeMetrics they hold.
const std::pair<const char*, double sim::EpisodeMetrics::*> kRowMetrics[] = {
    {"sr", &sim::EpisodeMetrics::success},          {"osr", &sim::EpisodeMetrics::oracle_success},
    {"spl", &sim::EpisodeMetrics::spl},             {"ne", &sim::EpisodeMetrics::navigation_error},
    {"ndtw", &sim::EpisodeMetrics::ndtw},           {"collisions", &sim::EpisodeMetrics::collisions}};

// The counters of a result row's stats.provisional and the fields of ArmSummary that sum them.
const std::pair<const char*, long ArmSummary::*> kProvisionalCounters[] = {
    {"truly_free", &ArmSummary::provisional_truly_free},
    {"truly_colliding", &ArmSummary::provisional_truly_colliding},
    {"chosen_truly_free", &ArmSummary::provisional_chosen_truly_free},
    {"completed_truly_free", &ArmSummary::provisional_completed_truly_free},
    {"horizons", &ArmSummary::provisional_horizons}};

}  // namespace

ArmSummary summariseArm(const std::string& arm, const std::vector<json>& rows) {
  ArmSummary s;
  s.arm = arm;
  s.episodes = static_cast<int>(rows.size());
  double overhead = 0;
  std::vector<sim::EpisodeMetrics> metrics;
  metrics.reserve(rows.size());
  for (const json& r : rows) {
    const json& m = r["metrics"];
    const json& st = r["stats"];
    sim::EpisodeMetrics& episode = metrics.emplace_back();
    for (const auto& [key, field] : kRowMetrics) episode.*field = m[key].get<double>();
    s.truly_colliding += st["truly_colliding_proposals"].get<long>();
    s.repaired_truly_colliding += st["repaired_truly_colliding"].get<double>();
    s.misses += st["validator"]["false_negatives"].get<long>();
    s.true_positives += st["validator"]["true_positives"].get<long>();
    s.unobserved_misses += st["validator"].value("unobserved_misses", 0L);
    s.contact_collisions += st.value("contact_collisions", 0L);
    s.guarded_steps += st.value("guarded_steps", 0L);
    s.guard_stops += st.value("guard_stops", 0L);
    // Rows written before these counters read as 0 (see rowShape in result_rows.cpp).
    s.decisions += st.value("decisions", 0L);
    s.candidates += st.value("candidates", 0L);
    s.truly_free_candidates += st.value("truly_free_candidates", 0L);
    s.truly_free_unusable += st.value("truly_free_unusable", 0L);
    s.decisions_without_usable += st.value("decisions_without_usable", 0L);
    const json alarms = st.value("false_alarms", json::object());
    s.false_alarms_near_surface += alarms.value("collision_near_surface", 0L);
    s.false_alarms_collision += alarms.value("collision", 0L);
    s.false_alarms_unknown += alarms.value("unknown", 0L);
    s.false_alarms_unsupported += alarms.value("unsupported", 0L);
    s.false_alarms_budget += alarms.value("budget", 0L);
    // Rows written before the judge measured clearance are not recorded (not zero): left out.
    if (const auto by_clearance = st.find("false_alarms_by_clearance");
        by_clearance != st.end() && by_clearance->is_object()) {
      ++s.clearance_recorded_episodes;
      for (int band = 0; band < ClearanceBands::kBands; ++band) {
        const json counts = by_clearance->value(clearanceBandKey(band), json::object());
        s.clearance_truly_free[band] += counts.value("truly_free", 0L);
        s.clearance_refused[band] += counts.value("refused", 0L);
      }
    }
    const json provisional = st.value("provisional", json::object());
    for (const auto& [key, field] : kProvisionalCounters) s.*field += provisional.value(key, 0L);
    s.repairs += st["repairs"].get<long>();
    s.added_length += st["added_length_m"].get<double>();
    s.llm_calls += st["llm"]["calls"].get<long>();
    s.tokens += st["llm"]["input_tokens"].get<long>() + st["llm"]["output_tokens"].get<long>();
    s.llm_latency += st["llm"]["latency_s"].get<double>();
    s.fallbacks += st["fallback_proposals"].get<long>();
    overhead += st["step_overhead_ms_per_decision"].get<double>();
    s.failed += r["status"].get<std::string>() == "error";
  }
  // The episode metrics' means are sim's (one averaging for `metrics`, `run` and the summaries).
  const sim::EpisodeMetrics mean = sim::averageMetrics(metrics);
  s.sr = mean.success;
  s.osr = mean.oracle_success;
  s.spl = mean.spl;
  s.ne = mean.navigation_error;
  s.ndtw = mean.ndtw;
  s.collisions = mean.collisions;
  s.overhead_ms = overhead / std::max(1, s.episodes);
  return s;
}

long ArmSummary::falseAlarms() const {
  return false_alarms_near_surface + false_alarms_collision + false_alarms_unknown + false_alarms_unsupported +
         false_alarms_budget;
}

double ArmSummary::perTrulyFree(long count) const {
  return truly_free_candidates > 0 ? static_cast<double>(count) / static_cast<double>(truly_free_candidates) : 0.0;
}

double ArmSummary::missRate() const {
  return truly_colliding > 0 ? static_cast<double>(misses) / static_cast<double>(truly_colliding) : 0.0;
}

double ArmSummary::noUsableRate() const {
  return decisions > 0 ? static_cast<double>(decisions_without_usable) / static_cast<double>(decisions) : 0.0;
}

namespace {

// The false alarms' figures of an arm: counts by reason, their sum over the truly free candidates,
// and each reason's share of them.
json falseAlarmsSummary(const ArmSummary& s) {
  const std::pair<const char*, long> reasons[] = {{"collision_near_surface", s.false_alarms_near_surface},
                                                  {"collision", s.false_alarms_collision},
                                                  {"unknown", s.false_alarms_unknown},
                                                  {"unsupported", s.false_alarms_unsupported},
                                                  {"budget", s.false_alarms_budget}};
  json counts = json::object(), rates = json::object();
  for (const auto& [reason, count] : reasons) {
    counts[reason] = count;
    rates[reason] = s.perTrulyFree(count);
  }
  // By true clearance: null bands when no row recorded it; a band's rate null when it holds no
  // truly free candidate.
  json bands;
  if (s.clearance_recorded_episodes > 0) {
    bands = json::object();
    for (int band = 0; band < ClearanceBands::kBands; ++band) {
      const long truly_free = s.clearance_truly_free[band], refused = s.clearance_refused[band];
      bands[clearanceBandKey(band)] = {
          {"lower_m", ClearanceBands::kLower[band]},
          {"upper_m", band + 1 < ClearanceBands::kBands ? json(ClearanceBands::kLower[band + 1]) : json()},
          {"truly_free", truly_free},
          {"refused", refused},
          {"rate", truly_free > 0 ? json(static_cast<double>(refused) / static_cast<double>(truly_free)) : json()}};
    }
  }
  const json by_clearance = {{"episodes_recorded", s.clearance_recorded_episodes},
                             {"episodes", s.episodes},
                             {"bands", bands}};
  // safety.provisional: false alarms offered as proposed all the same; the rest were refused as
  // proposed (a repair may still have offered a detour: truly_free_unusable counts what was not
  // offered at all). Null without truly free candidates.
  const long refused_as_proposed = s.falseAlarms() - s.provisional_truly_free;
  const json provisional = {
      {"truly_free", s.provisional_truly_free},
      {"truly_colliding", s.provisional_truly_colliding},
      {"chosen_truly_free", s.provisional_chosen_truly_free},
      {"completed_truly_free", s.provisional_completed_truly_free},
      {"horizons", s.provisional_horizons},
      {"refused_as_proposed", refused_as_proposed},
      {"refused_as_proposed_rate",
       s.truly_free_candidates > 0 ? json(s.perTrulyFree(refused_as_proposed)) : json()}};
  return {{"candidates", s.candidates}, {"truly_free_candidates", s.truly_free_candidates},
          {"provisional", provisional},
          {"false_alarms_by_clearance", by_clearance},
          {"false_alarms", counts}, {"false_alarm_rate", s.falseAlarmRate()}, {"false_alarm_rate_by_reason", rates},
          {"truly_free_unusable", s.truly_free_unusable}, {"miss_rate", s.missRate()}, {"decisions", s.decisions},
          {"decisions_without_usable", s.decisions_without_usable}, {"no_usable_rate", s.noUsableRate()}};
}

}  // namespace

json pairedDifference(const std::vector<double>& d) {
  if (d.empty()) return json();
  double mean = 0;
  for (double x : d) mean += x;
  mean /= static_cast<double>(d.size());
  std::mt19937 rng(1);
  std::uniform_int_distribution<size_t> pick(0, d.size() - 1);
  std::vector<double> means(2000);
  for (double& m : means) {
    double sum = 0;
    for (size_t i = 0; i < d.size(); ++i) sum += d[pick(rng)];
    m = sum / static_cast<double>(d.size());
  }
  std::sort(means.begin(), means.end());
  return {{"mean", mean}, {"ci95", {means[50], means[1949]}}, {"episodes", d.size()}};
}

json toJson(const ArmSummary& s) {
  json out = {{"episodes", s.episodes}, {"sr", s.sr}, {"osr", s.osr}, {"spl", s.spl}, {"ne", s.ne},
              {"ndtw", s.ndtw}, {"collisions_per_episode", s.collisions},
              {"truly_colliding_proposals", s.truly_colliding}, {"validator_caught", s.true_positives},
              {"validator_misses", s.misses}, {"unobserved_misses", s.unobserved_misses},
              {"contact_collisions", s.contact_collisions}, {"guarded_steps", s.guarded_steps},
              {"guard_stops", s.guard_stops},
              {"repaired_truly_colliding", s.repaired_truly_colliding}, {"repairs", s.repairs},
              {"added_length_m", s.added_length}, {"llm_calls", s.llm_calls}, {"tokens", s.tokens},
              {"llm_latency_s", s.llm_latency}, {"fallback_proposals", s.fallbacks},
              {"step_overhead_ms_per_decision", s.overhead_ms}, {"failed_episodes", s.failed}};
  out.update(falseAlarmsSummary(s));
  return out;
}

json summarise(const std::vector<json>& rows) {
  std::map<std::string, std::vector<json>> by_arm;
  for (const auto& row : rows) by_arm[row["arm"].get<std::string>()].push_back(row);
  json out = json::object();
  for (const auto& [arm, list] : by_arm) out[arm] = toJson(summariseArm(arm, list));
  return out;
}

}  // namespace aonav::evaluation
