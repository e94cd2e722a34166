// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/result_rows.hpp"

#include <cmath>
#include <filesystem>
#include <iostream>

#include "aonav/common/errors.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/arm_summary.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

using ClearanceBands = JudgeStats::ClearanceBands;

namespace {

json metricsJson(const sim::EpisodeMetrics& m) {
  return {{"ne", m.navigation_error}, {"sr", m.success}, {"sr_without_stop", m.success_without_stop},
          {"osr", m.oracle_success}, {"spl", m.spl}, {"ndtw", m.ndtw}, {"sdtw", m.sdtw},
          {"path_length", m.path_length}, {"collisions", m.collisions}, {"collision_rate", m.collision_rate},
          {"steps", m.steps}};
}

json falseAlarmsJson(const JudgeStats::FalseAlarms& f) {
  json out = json::object();
  for (const char* reason : JudgeStats::FalseAlarms::kReasonNames) out[reason] = f[reason];
  return out;
}

json clearanceBandsJson(const ClearanceBands& b) {
  json out = json::object();
  for (int band = 0; band < ClearanceBands::kBands; ++band) {
    out[clearanceBandKey(band)] = {{"truly_free", b.truly_free[band]}, {"refused", b.refused[band]}};
  }
  return out;
}

// The row's "stats": the runtime's counters and the judge's (one object, as rows always had it).
json statsJson(const executive::EpisodeStats& s, const JudgeStats& j) {
  return {{"decisions", s.decisions}, {"candidates", s.candidates}, {"usable_candidates", s.usable_candidates},
          {"repairs", s.repairs}, {"added_length_m", s.added_length_m},
          {"validator", {{"true_positives", j.true_positives}, {"false_positives", j.false_positives},
                         {"false_negatives", j.false_negatives}, {"true_negatives", j.true_negatives},
                         {"unobserved_misses", j.unobserved_misses}}},
          {"truly_colliding_proposals", j.truly_colliding_proposals},
          {"truly_free_candidates", j.truly_free_candidates}, {"truly_free_unusable", j.truly_free_unusable},
          {"decisions_without_usable", s.decisions_without_usable},
          {"false_alarms", falseAlarmsJson(j.false_alarms)},
          {"false_alarms_by_clearance", clearanceBandsJson(j.false_alarms_by_clearance)},
          {"provisional",
           {{"truly_free", j.provisional.truly_free}, {"truly_colliding", j.provisional.truly_colliding},
            {"chosen_truly_free", j.provisional.chosen_truly_free},
            {"completed_truly_free", j.provisional.completed_truly_free},
            {"horizons", s.provisional_horizons}}},
          {"repaired_truly_colliding", j.repaired_truly_colliding},
          {"repaired_unobserved_colliding", j.repaired_unobserved_colliding},
          {"repaired_subvoxel_colliding", j.repaired_subvoxel_colliding}, {"guarded_steps", s.guarded_steps},
          {"guard_stops", s.guard_stops}, {"contact_collisions", j.contact_collisions}, {"recoveries", s.recoveries},
          {"give_ups", s.give_ups}, {"captured_cases", j.captured_cases}, {"footprint_clears", s.footprint_clears},
          {"fallback_proposals", s.fallback_proposals},
          {"llm", {{"calls", s.llm.calls}, {"input_tokens", s.llm.input_tokens}, {"output_tokens", s.llm.output_tokens},
                   {"latency_s", s.llm.latency_s}, {"cost", s.llm.cost}}},
          {"step_overhead_ms_per_decision", s.decisions ? 1e3 * s.step_overhead_s / s.decisions : 0.0}};
}

}  // namespace

json errorRow(const sim::Episode& e, const std::string& arm, double seconds, const std::string& error,
             const std::string& setup_sha256) {
  sim::EpisodeMetrics m;
  m.navigation_error = std::isfinite(e.geodesic_distance) && e.geodesic_distance >= 0 ? e.geodesic_distance : 0.0;
  return {{"episode_id", e.episode_id}, {"scene_id", e.scene_id}, {"arm", arm}, {"stopped", false},
          {"tree_status", "error"}, {"seconds", seconds}, {"metrics", metricsJson(m)},
          {"stats", statsJson(executive::EpisodeStats{}, JudgeStats{})}, {"status", "error"}, {"llm_failed_steps", 0},
          {"llm_error", ""}, {"error", error.empty() ? std::string("unknown error") : shortPrefix(error, 2000)},
          {"setup_sha256", setup_sha256}};
}

json episodeRow(const sim::Episode& e, const std::string& arm, const EpisodeOutcome& result,
                const std::string& setup_sha256) {
  return {{"episode_id", e.episode_id}, {"scene_id", e.scene_id}, {"arm", arm},
          {"stopped", result.trajectory.called_stop}, {"tree_status", result.tree_status},
          {"seconds", result.seconds}, {"metrics", metricsJson(result.metrics)}, {"stats", statsJson(result.stats, result.judged.stats)},
          // "llm_failed": some step's model calls all failed (the episode ran on fallbacks or stopped).
          {"status", result.stats.llm_failed_steps > 0 ? "llm_failed" : "ok"},
          {"llm_failed_steps", result.stats.llm_failed_steps}, {"llm_error", result.stats.llm_error},
          {"setup_sha256", setup_sha256}};
}

namespace {

// The fields of a result row and their JSON types, from the writers themselves.
const json& rowShape() {
  static const json shape = [] {
    json row = {{"episode_id", "1"},
                {"scene_id", "builtin:1"},
                {"arm", "repair"},
                {"stopped", false},
                {"tree_status", "SUCCESS"},
                {"seconds", 0.0},
                {"metrics", metricsJson(sim::EpisodeMetrics{})},
                {"stats", statsJson(executive::EpisodeStats{}, JudgeStats{})},
                {"status", "ok"},
                {"llm_failed_steps", 0},
                {"llm_error", ""}};
    // Counters added after rows were first written: a row without them is still complete (its
    // episode is not run again), and the summaries read them as 0 (false_alarms_by_clearance: as
    // not recorded, see summariseArm).
    for (const char* added : {"truly_free_candidates", "truly_free_unusable", "decisions_without_usable", "false_alarms",
                              "false_alarms_by_clearance", "provisional"}) {
      row["stats"].erase(added);
    }
    return row;
  }();
  return shape;
}

// Why `value` does not have every field of `shape` with its type ("" when it has).
std::string shapeProblem(const json& value, const json& shape, const std::string& where) {
  if (!value.is_object()) return where + " is not an object";
  for (const auto& [key, expected] : shape.items()) {
    const std::string field = where.empty() ? key : where + "." + key;
    const auto it = value.find(key);
    if (it == value.end()) return "no " + field;
    bool ok = false;
    if (expected.is_object()) {
      const std::string inner = shapeProblem(*it, expected, field);
      if (!inner.empty()) return inner;
      ok = true;
    } else if (expected.is_number_float()) {
      ok = it->is_number();
    } else if (expected.is_number()) {
      ok = it->is_number_integer();  // counters: integers (signed or unsigned)
    } else if (expected.is_boolean()) {
      ok = it->is_boolean();
    } else if (expected.is_string()) {
      ok = it->is_string();
    }
    if (!ok) return field + " is " + std::string(it->type_name()) + ", expected " + expected.type_name();
  }
  return "";
}

}  // namespace

std::string resultRowProblem(const json& row) {
  if (!row.is_object()) return "not a JSON object";
  const std::string problem = shapeProblem(row, rowShape(), "");
  if (!problem.empty()) return problem;
  // Values no episode can have: a row edited or written by something else.
  const json& m = row["metrics"];
  for (const char* rate : {"sr", "sr_without_stop", "osr", "spl", "ndtw", "sdtw", "collision_rate"}) {
    const double v = m[rate].get<double>();
    if (!(v >= 0.0 && v <= 1.0)) return std::string("metrics.") + rate + " = " + shortPrefix(m[rate].dump(), 20) + " is not in [0, 1]";
  }
  for (const char* length : {"ne", "path_length", "collisions", "steps"}) {
    const double v = m[length].get<double>();
    if (!(v >= 0.0)) return std::string("metrics.") + length + " = " + shortPrefix(m[length].dump(), 20) + " is negative";
  }
  const std::string status = row["status"].get<std::string>();
  if (status != "ok" && status != "llm_failed" && status != "error") {
    return "status \"" + shortPrefix(status, 20) + "\" is not ok, llm_failed or error";
  }
  if (status == "error" && !(row.contains("error") && row["error"].is_string() && !row["error"].get<std::string>().empty())) {
    return "status error without its error";
  }
  if (row["episode_id"].get<std::string>().empty()) return "episode_id is empty";
  // The hash of the setup that made the row (rows written before setups have none).
  if (row.contains("setup_sha256")) {
    const json& setup = row["setup_sha256"];
    if (!setup.is_string() || setup.get<std::string>().size() != 64 ||
        setup.get<std::string>().find_first_not_of("0123456789abcdef") != std::string::npos) {
      return "setup_sha256 = " + shortPrefix(setup.dump(-1, ' ', false, json::error_handler_t::replace), 80) +
             " is not 64 lower-case hex digits";
    }
  }
  const std::string arm = row["arm"].get<std::string>();
  if (arm != "off" && arm != "check" && arm != "repair" && arm != "oracle") {
    return "arm \"" + shortPrefix(arm, 20) + "\" is not off, check, repair or oracle";
  }
  return "";
}

std::set<std::pair<std::string, std::string>> finishedRows(const std::string& file, std::vector<json>* rows,
                                                           const char* consequence, size_t* skipped) {
  std::set<std::pair<std::string, std::string>> done;
  if (!recordFileExists(file)) return done;
  RecordFileReader in(file);  // a regular file only, each line and the whole bounded
  std::string line;
  while (in.next(line)) {
    const size_t number = in.lineNumber();
    std::string problem;
    json row;
    try {
      requireJsonNesting(line, "line");
      row = json::parse(line, nullptr, false);
      problem = row.is_discarded() ? "not valid JSON" : resultRowProblem(row);
    } catch (const InvalidArgument& e) {
      problem = e.what();
    }
    if (!problem.empty()) {
      if (consequence != nullptr) {
        std::cerr << file << ":" << number << ": not a complete result row: " << problem << "; " << consequence << "\n";
      }
      if (skipped != nullptr) ++*skipped;
      continue;
    }
    if (!done.insert({row["episode_id"].get<std::string>(), row["arm"].get<std::string>()}).second) {
      if (consequence != nullptr) {
        std::cerr << file << ":" << number << ": a second row of episode "
                  << shortPrefix(row["episode_id"].get<std::string>(), 40) << ", arm " << row["arm"].get<std::string>()
                  << "; the first one counts\n";
      }
      if (skipped != nullptr) ++*skipped;
      continue;
    }
    if (rows != nullptr) rows->push_back(std::move(row));
  }
  return done;
}

std::vector<json> readResults(const std::string& dir) {
  std::vector<json> rows;
  finishedRows((fs::path(dir) / "results.jsonl").string(), &rows, nullptr);
  return rows;
}

std::vector<const json*> failedEpisodes(const std::vector<json>& rows) {
  std::vector<const json*> failed;
  for (const json& row : rows) {
    if (row.value("status", "") == "error") failed.push_back(&row);
  }
  return failed;
}

void throwIfEpisodesFailed(const std::vector<json>& rows, const std::string& results) {
  const std::vector<const json*> failed = failedEpisodes(rows);
  if (failed.empty()) return;
  const json& first = *failed.front();
  throw InvalidArgument(std::to_string(failed.size()) + " of " + std::to_string(rows.size()) + " episode(s) in " + results +
                        " failed with an error (rows with \"status\": \"error\"; the others ran); the first, episode " +
                        shortPrefix(first["episode_id"].get<std::string>(), 40) + " arm " + first["arm"].get<std::string>() +
                        ": " + first.value("error", ""));
}

}  // namespace aonav::evaluation
