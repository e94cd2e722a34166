// SPDX-License-Identifier: Apache-2.0
#include "run_command.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <random>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/output_paths.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/mesh_judge.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/scene_cache.hpp"
#include "aonav/sim/scene_catalog.hpp"
#include "json_output.hpp"
#include "propose_command.hpp"
#include "run_setup.hpp"
#include "aonav/sim/episode_ids.hpp"
#include "episode_records.hpp"

namespace aonav::apps {

using nlohmann::json;
namespace fs = std::filesystem;

using ClearanceBands = executive::EpisodeStats::ClearanceBands;

const char* clearanceBandKey(int band) {
  static const char* const keys[ClearanceBands::kBands] = {"below_1cm", "1_to_2cm", "2_to_5cm", "5cm_or_more"};
  return keys[band];
}

const char* clearanceBandLabel(int band) {
  static const char* const labels[ClearanceBands::kBands] = {"< 1 cm", "1–2 cm", "2–5 cm", "≥ 5 cm"};
  return labels[band];
}

ArmSummary summariseArm(const std::string& arm, const std::vector<json>& rows) {
  ArmSummary s;
  s.arm = arm;
  s.episodes = static_cast<int>(rows.size());
  double overhead = 0;
  for (const json& r : rows) {
    const json& m = r["metrics"];
    const json& st = r["stats"];
    s.sr += m["sr"].get<double>();
    s.osr += m["osr"].get<double>();
    s.spl += m["spl"].get<double>();
    s.ne += m["ne"].get<double>();
    s.ndtw += m["ndtw"].get<double>();
    s.collisions += m["collisions"].get<double>();
    s.truly_colliding += st["truly_colliding_proposals"].get<long>();
    s.repaired_truly_colliding += st["repaired_truly_colliding"].get<double>();
    s.misses += st["validator"]["false_negatives"].get<long>();
    s.true_positives += st["validator"]["true_positives"].get<long>();
    s.unobserved_misses += st["validator"].value("unobserved_misses", 0L);
    s.contact_collisions += st.value("contact_collisions", 0L);
    s.guarded_steps += st.value("guarded_steps", 0L);
    s.guard_stops += st.value("guard_stops", 0L);
    // Rows written before these counters read as 0 (see rowShape).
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
    s.repairs += st["repairs"].get<long>();
    s.added_length += st["added_length_m"].get<double>();
    s.llm_calls += st["llm"]["calls"].get<long>();
    s.tokens += st["llm"]["input_tokens"].get<long>() + st["llm"]["output_tokens"].get<long>();
    s.llm_latency += st["llm"]["latency_s"].get<double>();
    s.fallbacks += st["fallback_proposals"].get<long>();
    overhead += st["step_overhead_ms_per_decision"].get<double>();
    s.failed += r["status"].get<std::string>() == "error";
  }
  const double n = std::max(1, s.episodes);
  s.sr /= n;
  s.osr /= n;
  s.spl /= n;
  s.ne /= n;
  s.ndtw /= n;
  s.collisions /= n;
  s.overhead_ms = overhead / n;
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
  return {{"candidates", s.candidates}, {"truly_free_candidates", s.truly_free_candidates},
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


namespace {

json metricsJson(const sim::EpisodeMetrics& m) {
  return {{"ne", m.navigation_error}, {"sr", m.success}, {"sr_without_stop", m.success_without_stop},
          {"osr", m.oracle_success}, {"spl", m.spl}, {"ndtw", m.ndtw}, {"sdtw", m.sdtw},
          {"path_length", m.path_length}, {"collisions", m.collisions}, {"collision_rate", m.collision_rate},
          {"steps", m.steps}};
}

json falseAlarmsJson(const executive::EpisodeStats::FalseAlarms& f) {
  return {{"collision_near_surface", f.collision_near_surface}, {"collision", f.collision}, {"unknown", f.unknown},
          {"unsupported", f.unsupported}, {"budget", f.budget}};
}

json clearanceBandsJson(const ClearanceBands& b) {
  json out = json::object();
  for (int band = 0; band < ClearanceBands::kBands; ++band) {
    out[clearanceBandKey(band)] = {{"truly_free", b.truly_free[band]}, {"refused", b.refused[band]}};
  }
  return out;
}

json statsJson(const executive::EpisodeStats& s) {
  return {{"decisions", s.decisions}, {"candidates", s.candidates}, {"usable_candidates", s.usable_candidates},
          {"repairs", s.repairs}, {"added_length_m", s.added_length_m},
          {"validator", {{"true_positives", s.true_positives}, {"false_positives", s.false_positives},
                         {"false_negatives", s.false_negatives}, {"true_negatives", s.true_negatives},
                         {"unobserved_misses", s.unobserved_misses}}},
          {"truly_colliding_proposals", s.truly_colliding_proposals},
          {"truly_free_candidates", s.truly_free_candidates}, {"truly_free_unusable", s.truly_free_unusable},
          {"decisions_without_usable", s.decisions_without_usable},
          {"false_alarms", falseAlarmsJson(s.false_alarms)},
          {"false_alarms_by_clearance", clearanceBandsJson(s.false_alarms_by_clearance)},
          {"repaired_truly_colliding", s.repaired_truly_colliding},
          {"repaired_unobserved_colliding", s.repaired_unobserved_colliding},
          {"repaired_subvoxel_colliding", s.repaired_subvoxel_colliding}, {"guarded_steps", s.guarded_steps}, {"guard_stops", s.guard_stops}, {"contact_collisions", s.contact_collisions},
          {"recoveries", s.recoveries}, {"give_ups", s.give_ups}, {"captured_cases", s.captured_cases}, {"footprint_clears", s.footprint_clears}, {"fallback_proposals", s.fallback_proposals},
          {"llm", {{"calls", s.llm.calls}, {"input_tokens", s.llm.input_tokens}, {"output_tokens", s.llm.output_tokens},
                   {"latency_s", s.llm.latency_s}, {"cost", s.llm.cost}}},
          {"step_overhead_ms_per_decision", s.decisions ? 1e3 * s.step_overhead_s / s.decisions : 0.0}};
}

// The row of an episode that ended with an exception (its scene, the environment, a node, the
// tree's tick budget): status "error" with the message in "error", counted as a failure. Nothing
// of the episode is known: SR, OSR, SPL and nDTW are 0, NE is the start's geodesic distance to the
// goal (as if it had not moved), the counters are 0.
json errorRow(const sim::Episode& e, const std::string& arm, double seconds, const std::string& error,
             const std::string& setup_sha256) {
  sim::EpisodeMetrics m;
  m.navigation_error = std::isfinite(e.geodesic_distance) && e.geodesic_distance >= 0 ? e.geodesic_distance : 0.0;
  return {{"episode_id", e.episode_id}, {"scene_id", e.scene_id}, {"arm", arm}, {"stopped", false},
          {"tree_status", "error"}, {"seconds", seconds}, {"metrics", metricsJson(m)},
          {"stats", statsJson(executive::EpisodeStats{})}, {"status", "error"}, {"llm_failed_steps", 0},
          {"llm_error", ""}, {"error", error.empty() ? std::string("unknown error") : shortPrefix(error, 2000)},
          {"setup_sha256", setup_sha256}};
}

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
                {"stats", statsJson(executive::EpisodeStats{})},
                {"status", "ok"},
                {"llm_failed_steps", 0},
                {"llm_error", ""}};
    // Counters added after rows were first written: a row without them is still complete (its
    // episode is not run again), and the summaries read them as 0 (false_alarms_by_clearance: as
    // not recorded, see summariseArm).
    for (const char* added : {"truly_free_candidates", "truly_free_unusable", "decisions_without_usable", "false_alarms",
                              "false_alarms_by_clearance"}) {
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

namespace {

// Finished (episode_id, arm) pairs of a results file: only complete rows count. Every other line is
// reported on stderr with its file and line number (`consequence` says what happens to it), so a
// damaged row makes its episode run again instead of silently counting as done.
std::set<std::pair<std::string, std::string>> finished(const std::string& file, std::vector<json>* rows,
                                                       const char* consequence, size_t* skipped = nullptr) {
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

// This shard's episodes of `set` in run order: grouped by scene, whole scenes to a shard
// (sim::shardEpisodesByScene), without the (episode_id, `arm`) pairs `done` holds.
std::vector<const sim::Episode*> shardEpisodes(const sim::EpisodeSet& set, size_t shard, size_t shards,
                                               const std::set<std::pair<std::string, std::string>>& done = {},
                                               const std::string& arm = "") {
  std::vector<std::string> scene_ids;
  for (const sim::Episode& e : set.episodes) scene_ids.push_back(e.scene_id);
  std::vector<const sim::Episode*> mine;
  for (const size_t i : sim::shardEpisodesByScene(scene_ids, shard, shards)) {
    if (!done.count({set.episodes[i].episode_id, arm})) mine.push_back(&set.episodes[i]);
  }
  return mine;
}

}  // namespace

// "i/N": two decimal integers and nothing else, 0 <= i < N.
std::pair<size_t, size_t> parseShard(const std::string& text) {
  const char* why = "expected i/N: two decimal integers with 0 <= i < N";
  const auto slash = text.find('/');
  if (slash == std::string::npos) throwInvalid("--shard", text, why);
  auto number = [&](const std::string& part) {
    if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos) throwInvalid("--shard", text, why);
    unsigned long long value = 0;
    const auto [end, error] = std::from_chars(part.data(), part.data() + part.size(), value);
    if (error != std::errc() || end != part.data() + part.size() || value > std::numeric_limits<size_t>::max()) {
      throwInvalid("--shard", text, "a number is out of range");
    }
    return static_cast<size_t>(value);
  };
  const size_t shard = number(text.substr(0, slash));
  const size_t shards = number(text.substr(slash + 1));
  if (shards == 0 || shard >= shards) throwInvalid("--shard", text, why);
  return {shard, shards};
}

namespace {

json aggregate(const std::vector<json>& rows) {
  std::map<std::string, std::vector<json>> by_arm;
  for (const auto& row : rows) by_arm[row["arm"].get<std::string>()].push_back(row);
  json out = json::object();
  for (const auto& [arm, list] : by_arm) out[arm] = toJson(summariseArm(arm, list));
  return out;
}

}  // namespace

SceneSource sceneSourceFor(const std::string& scene_id, const executive::AonavConfig& config) {
  SceneSource out;
  out.load = executive::sceneLoadFor(config, scene_id);
  if (sim::parseBuiltinScene(scene_id)) {
    out.source = scene_id;
  } else if (!config.scenes_dir.empty()) {
    out.source = sim::resolveSceneId(scene_id, config.scenes_dir);
  } else if (scene_id == config.scene || fs::path(scene_id).filename() == fs::path(config.scene).filename()) {
    out.source = config.scene;  // the user's mesh for this scene_id
  } else if (std::error_code error; fs::is_regular_file(scene_id, error)) {
    out.source = scene_id;  // the episode file names its mesh
  } else {
    throw InvalidArgument("scene_id " + shortPrefix(scene_id) +
                          ": no such scene here; give the scene dataset folder with --set sim.scenes_dir=DIR, or its "
                          "mesh with --set sim.scene=PATH (matched by file name), or run builtin episodes");
  }
  return out;
}

std::vector<executive::EpisodeOutcome> runArm(executive::AonavConfig config, const sim::EpisodeSet& set,
                                              const std::string& out, size_t shard, size_t shards,
                                              const std::string& capture_dir, CostBudget* budget,
                                              size_t* scenes_loaded, bool resume_other_build) {
  createFolders(out);
  if (config.cassette_mode != "off" && fs::path(config.cassette_path).is_relative()) {
    config.cassette_path = (fs::path(out) / config.cassette_path).string();
  }
  sim::SceneCache scenes(config.max_cached_scenes);
  const std::string arm = executive::toString(config.safety);
  const std::string results = (fs::path(out) / "results.jsonl").string();
  // A resume under another setup (a --set, the config, an episode, a scene file, its scale or up
  // axis) would add rows of a second setup to the first one's and count its rows as done: refused
  // before anything is written, naming what differs (issue 27). The folder's config.yaml and
  // setup.json then describe every row.
  std::vector<json> rows_before;
  const auto done_before = finished(results, &rows_before, nullptr);
  const RunFolderSetup setup(config, set, shardEpisodes(set, shard, shards, done_before, arm), out, rows_before,
                             resume_other_build);
  writeTextFileAtomic((fs::path(out) / "config.yaml").string(), redactedConfigYaml(config) + "\n");
  setup.write();
  // A line without its newline is the row a killed run was writing: cut it away (durably) before
  // appending, so the file stays one complete row per line.
  if (const std::uint64_t cut = truncateTornLastLine(results); cut > 0) {
    std::cerr << results << ": cut away a torn last line (" << cut
              << " bytes without a newline, left by an interrupted run); its episode runs again\n";
  }
  const auto done = finished(results, nullptr, "its episode runs again");
  // decisions.jsonl and predictions.jsonl: an episode's lines go before its result row (the commit).
  const EpisodeRecords records(out, done);
  // Every scene is resolved before the first episode runs, so a missing mesh stops the run at once
  // rather than hours into a split.
  const std::vector<const sim::Episode*> todo = shardEpisodes(set, shard, shards, done, arm);
  std::map<std::string, SceneSource> sources;
  std::map<std::string, size_t> todo_per_scene;
  for (const sim::Episode* e : todo) {
    if (!sources.count(e->scene_id)) sources.emplace(e->scene_id, sceneSourceFor(e->scene_id, config));
    ++todo_per_scene[e->scene_id];
  }
  // Progress goes to stderr: stdout holds only the JSON answer.
  const bool tty = ::isatty(::fileno(stderr)) != 0;
  std::cerr << "aonav run: " << todo.size() << " episode(s) to run, arm " << arm << ", " << done.size()
            << " already in " << results << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string log = (fs::path(out) / "bt_transitions.log").string();
  // Each episode's tree run as Groot2's replay file, btlog/ARM/ID.btlog (arms may share a folder;
  // episode ids are file names already, sim::readEpisodes checks them); a resume leaves the files
  // of the episodes it skips.
  const std::string btlogs = (fs::path(out) / "btlog" / arm).string();
  createFolders(btlogs);
  std::vector<executive::EpisodeOutcome> outcomes;
  int captured = 0;
  for (size_t k = 0; k < todo.size(); ++k) {
    if (budget != nullptr && !budget->admit()) break;  // llm.budget_usd: the finished rows stay
    const sim::Episode& e = *todo[k];
    const SceneSource& source = sources.at(e.scene_id);
    // An episode that throws (its scene, the environment, a node, the tree's tick budget) gets a
    // row with status "error" and its message, and the run goes on with the next one.
    const auto episode_t0 = std::chrono::steady_clock::now();
    std::optional<executive::EpisodeOutcome> ran;
    std::string error;
    try {
      const size_t loads_before = scenes.loads();
      const auto scene = scenes.get(source.source, source.load);
      if (scenes.loads() != loads_before) {
        std::cerr << "aonav run: arm " << arm << ": loaded scene " << e.scene_id
                  << (source.source != e.scene_id ? " (" + source.source + ")" : std::string()) << ", "
                  << (source.load.up == sim::UpAxis::kY ? "y" : "z") << " up, for " << todo_per_scene[e.scene_id]
                  << " episode(s)\n";
      }
      // The scene's own load parameters (its up axis) go with it, e.g. into captured regression cases.
      executive::AonavConfig episode_config = config;
      episode_config.scene_load = source.load;
      ran = evaluation::runJudgedEpisode(e, scene, episode_config, environmentVariable, log, capture_dir,
                                         /*keep_choice_images=*/true, pathUnder(btlogs, e.episode_id + ".btlog"));
    } catch (const bt::TransitionLogError& x) {
      // A file of the run that cannot be written (a full disk) ends the run, naming it: it is not
      // an episode's failure.
      throw InvalidArgument(x.what());
    } catch (const std::exception& x) {
      error = x.what();
    }
    if (!ran) {
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - episode_t0).count();
      const json row = errorRow(e, arm, seconds, error, setup.hashOf(e));
      // What the episode spent is not known: the budget counts its upper bound.
      if (budget != nullptr) budget->charge(episodeCostUpperBound(config, set));
      appendFileDurably(results, row.dump() + "\n");
      if (tty) std::cerr << "\n";
      std::cerr << "[" << k + 1 << "/" << todo.size() << "] " << arm << " episode " << e.episode_id
                << ": error: " << row["error"].get<std::string>() << " (recorded in " << results << "; the run goes on)\n";
      continue;
    }
    executive::EpisodeOutcome result = std::move(*ran);
    // The annotated view of every chosen step, written now (not kept in memory for the whole run).
    const fs::path choices = fs::path(out) / "choices" / ("episode_" + e.episode_id);
    if (!result.choice_images.empty()) createFolders(choices.string());
    for (const auto& c : result.choice_images) {
      perception::writeRgbPng(c.image, (choices / ("decision_" + std::to_string(c.decision) + "_candidate_" +
                                                   std::to_string(c.candidate) + "_" + viewName(c.view) + ".png"))
                                           .string());
    }
    result.choice_images.clear();
    captured += result.stats.captured_cases;
    if (budget != nullptr) budget->charge(result.stats.llm.cost);
    const json row = {{"episode_id", e.episode_id}, {"scene_id", e.scene_id}, {"arm", arm},
                      {"stopped", result.trajectory.called_stop}, {"tree_status", result.tree_status},
                      {"seconds", result.seconds}, {"metrics", metricsJson(result.metrics)}, {"stats", statsJson(result.stats)},
                      // "llm_failed": some step's model calls all failed (the episode ran on fallbacks or stopped).
                      {"status", result.stats.llm_failed_steps > 0 ? "llm_failed" : "ok"},
                      {"llm_failed_steps", result.stats.llm_failed_steps}, {"llm_error", result.stats.llm_error},
                      {"setup_sha256", setup.hashOf(e)}};
    // Only a row this reader would count as done is written (a NaN metric would be dumped as null).
    const std::string line_text = row.dump();
    const std::string problem = resultRowProblem(json::parse(line_text));
    if (!problem.empty()) {
      throw InvalidArgument(results + ": the row of episode " + e.episode_id + " would be incomplete (" + problem +
                            "); not written");
    }
    records.append(arm, result);
    appendFileDurably(results, line_text + "\n");
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = elapsed / static_cast<double>(k + 1) * static_cast<double>(todo.size() - k - 1);
    std::ostringstream line;
    line << "[" << k + 1 << "/" << todo.size() << "] " << arm << " episode " << e.episode_id << ": SR "
         << result.metrics.success << " NE " << std::fixed << std::setprecision(2) << result.metrics.navigation_error
         << " m, collisions " << std::setprecision(0) << result.metrics.collisions << ", ETA " << eta << " s";
    if (tty) {
      const int width = 30;
      const int filled = static_cast<int>(width * (k + 1) / todo.size());
      std::cerr << "\r[" << std::string(static_cast<size_t>(filled), '#') << std::string(static_cast<size_t>(width - filled), ' ')
                << "] " << line.str() << std::flush;
    } else {
      std::cerr << line.str() << "\n";
    }
    outcomes.push_back(std::move(result));
  }
  if (tty && !todo.empty()) std::cerr << "\n";
  std::cerr << "aonav run: arm " << arm << ": " << scenes.loads() << " scene load(s) for " << todo_per_scene.size()
            << " scene(s)\n";
  if (scenes_loaded != nullptr) *scenes_loaded = scenes.loads();
  records.writePredictions(arm, set);
  if (!capture_dir.empty()) {
    std::cerr << "captured " << captured << " regression case(s) under " << capture_dir << " (run them: aonav regress "
              << capture_dir << ")\n";
  }
  return outcomes;
}

void requireSceneFrames(const sim::EpisodeSet& set, const executive::AonavConfig& config, const std::string& file) {
  for (const auto& [scene_id, frame] : sim::sceneFrames(set, file)) {
    SceneSource source;
    try {
      source = sceneSourceFor(scene_id, config);
    } catch (const InvalidArgument&) {
      continue;  // not a scene this run resolves (another shard's, or named by no episode): runArm says so when it is
    }
    const sim::SceneFrame now = sim::sceneFrameOf(source.source, source.load);
    const std::string field = file + ": scene_load[\"" + shortPrefix(scene_id) + "\"]";
    if (now.scale != frame.scale) {
      std::ostringstream message;
      message << field << ".scale = " << frame.scale << ": the episodes were made on the scene loaded at this scale, "
              << "but this run loads it at sim.scale = " << now.scale << "; give --set sim.scale=" << frame.scale;
      throw InvalidArgument(message.str());
    }
    if (now.up != frame.up) {
      throw InvalidArgument(field + ".up = \"" + frame.up + "\": the episodes were made on the scene loaded " + frame.up +
                            " up, but this run loads it " + now.up + " up (sim.up); give --set sim.up=" + frame.up);
    }
  }
}

sim::EpisodeSet episodesFor(const executive::AonavConfig& config, const std::string& file, const std::string& out) {
  sim::EpisodeSet set;
  // A file that says how its scenes were loaded (aonav writes it) is run only with its scenes loaded that way.
  auto checked = [&](sim::EpisodeSet read, const std::string& name) {
    requireSceneFrames(read, config, name);
    return read;
  };
  if (!file.empty()) return checked(sim::readEpisodes(file, config.max_episode_file_bytes), file);
  const std::string saved = (fs::path(out) / "episodes.json.gz").string();
  if (fs::is_regular_file(saved)) {
    return checked(sim::readEpisodes(saved, config.max_episode_file_bytes), saved);  // a resumed run keeps its episodes
  }
  const SceneSource source = sceneSourceFor(config.scene, config);
  const auto scene = sim::Scene::load(source.source, source.load);
  sim::EpisodeGenParams gen;
  gen.count = config.run_episodes;
  gen.seed = config.run_seed;
  gen.min_geodesic = config.run_min_geodesic;
  gen.max_geodesic = config.run_max_geodesic;
  gen.goal_radius = config.run_goal_radius;
  set.episodes = sim::generateEpisodes(*scene, gen);
  const std::string warning = sim::shortRoutesWarning(set.episodes);
  if (!warning.empty()) {
    std::cerr << "aonav: warning: generated episodes: " << warning << " (run.min_geodesic, run.goal_radius)\n";
  }
  // The id as the user gave it (e.g. "mp3d/X/X.glb" under sim.scenes_dir), not the resolved path:
  // the run resolves it, and picks its up axis, the same way.
  for (sim::Episode& e : set.episodes) e.scene_id = config.scene;
  sim::setSceneFrame(set, config.scene, sim::sceneFrameOf(source.source, source.load));
  createFolders(out);
  sim::writeGeneratedSplit(set, saved);  // and episodes_gt.json.gz beside it
  // Run what was saved, as a resume will read it: the file's decimal numbers are not always the
  // generated doubles bit for bit (a start yaw can differ in its last digit), and a row's setup
  // hashes its episode's record, so the first run and its resume must run the same records.
  return checked(sim::readEpisodes(saved, config.max_episode_file_bytes), saved);
}

sim::EpisodeSet withEpisodeIds(sim::EpisodeSet set, const std::string& ids_file, const std::string& episodes_name) {
  if (ids_file.empty()) return set;
  return sim::selectEpisodes(set, sim::readEpisodeIds(ids_file), episodes_name);
}

std::vector<const sim::Episode*> episodesToRun(const executive::AonavConfig& config, const sim::EpisodeSet& set,
                                               const std::string& out, size_t shard, size_t shards) {
  const std::string arm = executive::toString(config.safety);
  return shardEpisodes(set, shard, shards, finished((fs::path(out) / "results.jsonl").string(), nullptr, nullptr), arm);
}

namespace {

// What runArm resolves before its first episode, checked by a dry run: every scene must resolve
// (sceneSourceFor) to a builtin scene or a mesh file that exists. @throws InvalidArgument naming the
// count, the first missing scene's reason and the other missing ids (the first 5).
void requireScenes(const executive::AonavConfig& config, const std::vector<std::string>& scene_ids) {
  std::vector<std::string> unique;
  for (const std::string& id : scene_ids) {
    if (std::find(unique.begin(), unique.end(), id) == unique.end()) unique.push_back(id);
  }
  std::vector<std::pair<std::string, std::string>> missing;  // scene_id, why
  for (const std::string& id : unique) {
    try {
      const SceneSource source = sceneSourceFor(id, config);
      std::error_code error;
      if (!sim::parseBuiltinScene(source.source) && !fs::is_regular_file(source.source, error)) {
        missing.emplace_back(id, "scene_id " + shortPrefix(id) + ": no mesh file " + shortPrefix(source.source));
      }
    } catch (const InvalidArgument& e) {
      missing.emplace_back(id, e.what());
    }
  }
  if (missing.empty()) return;
  std::string others;
  for (size_t i = 1; i < missing.size() && i <= 5; ++i) others += (i > 1 ? ", " : "") + shortPrefix(missing[i].first);
  if (missing.size() > 6) others += " and " + std::to_string(missing.size() - 6) + " more";
  throw InvalidArgument(std::to_string(missing.size()) + " of " + std::to_string(unique.size()) +
                        " scene(s) of the episodes are missing (the run refuses them before its first episode): " +
                        missing.front().second + (others.empty() ? "" : "; also missing: " + others));
}

}  // namespace

json dryRunEstimate(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                    const std::string& episodes_option, size_t shard, size_t shards, const std::string& episode_ids) {
  const executive::AonavConfig& config = *arms.front().second;
  if (episodes_option.empty()) {
    requireScenes(config, {config.scene});  // the run generates its episodes in it
    // Generated episodes are not generated by a dry run: --episode-ids keeps at most its ids' count
    // of them (the file is still read and checked).
    size_t all = static_cast<size_t>(config.run_episodes);
    if (!episode_ids.empty()) all = std::min(all, sim::readEpisodeIds(episode_ids).ids.size());
    return estimateCost(arms, {}, all / shards + (shard < all % shards ? 1 : 0));
  }
  const sim::EpisodeSet set =
      withEpisodeIds(sim::readEpisodes(episodes_option, config.max_episode_file_bytes), episode_ids, episodes_option);
  requireSceneFrames(set, config, episodes_option);
  const std::vector<const sim::Episode*> mine = shardEpisodes(set, shard, shards);  // as runArm picks them
  std::vector<std::string> scene_ids;
  for (const sim::Episode* e : mine) scene_ids.push_back(e->scene_id);
  requireScenes(config, scene_ids);
  if (mine.empty()) return estimateCost(arms, {}, 0);
  return estimateCost(arms, mine, mine.size());
}

std::vector<json> readResults(const std::string& dir) {
  std::vector<json> rows;
  finished((fs::path(dir) / "results.jsonl").string(), &rows, nullptr);
  return rows;
}

json summarise(const std::vector<json>& rows) { return aggregate(rows); }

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

namespace {

// flock(2) without waiting, retried on EINTR: 0, or the errno (EWOULDBLOCK: another holder).
int tryLock(int fd) {
  int status = 0;
  while ((status = ::flock(fd, LOCK_EX | LOCK_NB)) != 0 && errno == EINTR) {
  }
  return status == 0 ? 0 : errno;
}

// The pid the holder wrote into `file`, or "unknown" (no file, or not a pid). Opened without
// blocking: the file may be a FIFO planted in the folder.
std::string holderPid(const std::string& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return "unknown";
  char buffer[32] = {};
  const ssize_t n = ::pread(fd, buffer, sizeof(buffer) - 1, 0);
  ::close(fd);
  std::string holder = n > 0 ? std::string(buffer, static_cast<size_t>(n)) : "";
  while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
  return holder.empty() || holder.find_first_not_of("0123456789") != std::string::npos ? "unknown" : holder;
}

[[noreturn]] void throwTaken(const std::string& folder, const std::string& file) {
  throw InvalidArgument(folder + ": another aonav (pid " + holderPid(file) + ") is writing to this folder (it holds " +
                        file + "); wait for it to finish or give another --out");
}

}  // namespace

FolderLock::FolderLock(const std::string& folder) : file_((fs::path(folder) / ".aonav.lock").string()) {
  createFolders(folder);
  // The lock is held on the folder itself: the lock file can be deleted while it is held, and a
  // second run would then lock a new one (issue 27). The lock file stays, locked too, for the pid
  // and for older aonav builds; on a file system that cannot lock a folder (some NFS mounts) it is
  // the only lock.
  folder_fd_ = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (folder_fd_ < 0) throw InvalidArgument(folder + ": cannot open the output folder to lock it: " + std::strerror(errno));
  const int folder_error = tryLock(folder_fd_);
  if (folder_error == EWOULDBLOCK) {
    release();
    throwTaken(folder, file_);
  }
  if (folder_error != 0) {
    ::close(folder_fd_);
    folder_fd_ = -1;
  }
  fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    const int error = errno;
    release();
    throw InvalidArgument(file_ + ": cannot open the folder's lock file: " + std::strerror(error));
  }
  const int error = tryLock(fd_);
  if (error == EWOULDBLOCK) {
    release();
    throwTaken(folder, file_);
  }
  if (error != 0) {
    release();
    throw InvalidArgument(file_ + ": cannot lock the folder: " + std::strerror(error));
  }
  // The holder's pid, for the message of the next run that finds the folder taken.
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int write_error = errno;
    release();
    throw InvalidArgument(file_ + ": cannot write the lock file: " + std::strerror(write_error));
  }
}

void FolderLock::release() {
  // The kernel drops each lock with the last descriptor of its open file.
  if (fd_ >= 0) ::close(fd_);
  if (folder_fd_ >= 0) ::close(folder_fd_);
  fd_ = folder_fd_ = -1;
}

FolderLock::~FolderLock() { release(); }

executive::AonavConfig runConfig(const std::string& config_file, std::vector<std::string> sets) {
  executive::AonavConfig config = executive::loadConfig(config_file, sets);
  // As in compare: with a model, every answer is kept in DIR/cassette.jsonl, so a rerun of finished
  // decisions (an interrupted episode, a budget stop) asks nothing again.
  const auto model = [](const std::string& p) { return p == "openai" || p == "gemini" || p == "replay"; };
  if ((model(config.low.provider) || model(config.high.provider)) && config.cassette_mode == "off") {
    sets.push_back("llm.cassette.mode=replay_or_record");
    config = executive::loadConfig(config_file, sets);
  }
  return config;
}

void requireSameSetup(const executive::AonavConfig& config, const sim::EpisodeSet& set, const std::string& out,
                      bool resume_other_build) {
  const std::string results = (fs::path(out) / "results.jsonl").string();
  std::vector<json> rows;
  finished(results, &rows, nullptr);
  if (rows.empty()) return;
  const RunFolderSetup checked(config, set, {}, out, rows, resume_other_build);  // throws when a row's setup differs
}

int runRun(const RunOptions& o) {
  size_t shard = 0, shards = 1;
  if (!o.shard.empty()) std::tie(shard, shards) = parseShard(o.shard);
  std::vector<std::string> sets = o.config.sets;
  if (!o.safety.empty()) sets.push_back("safety.mode=" + o.safety);
  const executive::AonavConfig config = runConfig(o.config.file, sets);
  if (o.dry_run) {  // nothing is written, nothing is run
    std::cout << dumpAnswer(dryRunEstimate({{executive::toString(config.safety), &config}}, o.episodes, shard, shards,
                                           o.episode_ids))
              << "\n";
    return 0;
  }
  const FolderLock lock(o.out);
  const sim::EpisodeSet set = withEpisodeIds(episodesFor(config, o.episodes, o.out), o.episode_ids,
                                             o.episodes.empty() ? "the run's episodes" : o.episodes);
  CostBudget budget(config.budget_usd, episodeCostUpperBound(config, set));
  size_t scenes_loaded = 0;
  runArm(config, set, o.out, shard, shards, o.capture_failures, &budget, &scenes_loaded, o.resume_other_build);
  // The summary covers this run's episodes only: a row of another episode set in the folder is
  // named and left out (it would change the averages).
  std::vector<json> rows;
  for (json& row : readResults(o.out)) {
    const std::string id = row["episode_id"].get<std::string>();
    if (set.find(id) != nullptr) {
      rows.push_back(std::move(row));
    } else {
      std::cerr << "aonav run: " << (fs::path(o.out) / "results.jsonl").string() << ": episode " << shortPrefix(id, 40)
                << " is not in this run's episodes; left out of the summary\n";
    }
  }
  const json setup = runSetup({{executive::toString(config.safety), &config}}, set, o.episodes, o.out);
  std::cout << dumpAnswer(json{{"out", o.out}, {"results", (fs::path(o.out) / "results.jsonl").string()},
                    {"scenes_loaded", scenes_loaded}, {"summary", aggregate(rows)}, {"setup", setup}, {"stopped", budget.toJson()["stopped"]}, {"budget", budget.toJson()},
                    {"episodes_not_run", episodesToRun(config, set, o.out, shard, shards).size()},
                    {"failed_episodes", failedEpisodes(rows).size()}})
            << "\n";
  throwIfEpisodesFailed(rows, (fs::path(o.out) / "results.jsonl").string());
  return 0;
}

int runMerge(const MergeOptions& o) {
  if (o.inputs.empty()) throw InvalidArgument("merge: give the run folders to join");
  const FolderLock lock(o.out);
  std::vector<json> rows;
  std::set<std::pair<std::string, std::string>> seen;
  std::vector<std::pair<std::string, std::set<std::pair<std::string, std::string>>>> taken;  // per folder
  size_t skipped = 0;
  std::vector<ShardRows> shard_rows;  // every shard's rows' setups, compared before anything is written
  for (const auto& dir : o.inputs) {
    const std::string file = (fs::path(dir) / "results.jsonl").string();
    if (!recordFileExists(file)) throw InvalidArgument(file + ": no results to merge");
    std::vector<json> part;
    finished(file, &part, "left out of the merge", &skipped);
    shard_rows.push_back({dir, {}});
    for (const json& r : part) {
      shard_rows.back().rows.emplace_back(r["arm"].get<std::string>(),
                                          r.contains("setup_sha256") && r["setup_sha256"].is_string()
                                              ? r["setup_sha256"].get<std::string>()
                                              : std::string());
    }
    taken.emplace_back(dir, std::set<std::pair<std::string, std::string>>{});
    for (auto& r : part) {
      std::pair<std::string, std::string> key{r["episode_id"].get<std::string>(), r["arm"].get<std::string>()};
      if (seen.insert(key).second) {
        taken.back().second.insert(std::move(key));
        rows.push_back(std::move(r));
      }
    }
  }
  // Shards of one run share each arm's setup; the merged folder's setup.json describes its rows.
  const json setups = mergedSetup(shard_rows, o.resume_other_build);
  const std::string merged = (fs::path(o.out) / "results.jsonl").string();
  std::string text;
  for (const auto& r : rows) text += r.dump() + "\n";
  writeTextFileAtomic(merged, text);
  writeSetupFile(setups, o.out);  // after the rows: a full disk names results.jsonl and leaves the old one whole
  // Each row's decisions and trajectory come from the folder its row was taken from.
  const json records = mergeEpisodeRecords(taken, o.out);
  std::cout << dumpAnswer(json{{"out", merged}, {"episodes", rows.size()}, {"skipped_lines", skipped}, {"records", records},
                    {"summary", aggregate(rows)}})
            << "\n";
  return 0;
}

}  // namespace aonav::apps
