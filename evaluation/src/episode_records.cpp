// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/episode_records.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>
#include <tuple>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/json_nesting.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/json_output.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json choiceJson(int choice) {
  if (choice == -1) return "STOP";
  if (choice == llm::kNoSafeCandidate) return "no_safe_candidate";
  return choice;
}

// habitat-lab's heading of a rotation about +y: the angle theta of the quaternion
// (0, sin(theta/2), 0, cos(theta/2)), in [0, 2 pi). Our yaw is about +z from +x in W, and Habitat's
// forward (-z) is W's +y (yaw pi/2), so theta = yaw - pi/2 (as sim::yawToHabitatRotation).
double habitatHeading(double yaw) {
  const double theta = std::fmod(yaw - kPi / 2, 2 * kPi);
  return theta < 0 ? theta + 2 * kPi : theta;
}

// Keeps the lines of `file` whose (episode_id, arm) is in `finished` and whose key (from `key`)
// is new; rewrites the file when any line goes. Returns the number of lines dropped.
size_t keepFinished(const std::string& file, const std::set<std::pair<std::string, std::string>>& finished,
                    const std::function<std::string(const json&)>& key) {
  if (!recordFileExists(file)) return 0;
  RecordFileReader in(file);  // a regular file only, each line and the whole bounded
  std::string kept;
  std::set<std::string> seen;
  size_t dropped = 0;
  std::string line;
  while (in.next(line)) {
    json row = jsonNestingExceeded(line) ? json() : json::parse(line, nullptr, false);
    const bool complete = in.lineTerminated();  // a last line without its newline is torn
    const bool named = row.is_object() && row.contains("episode_id") && row["episode_id"].is_string() &&
                       row.contains("arm") && row["arm"].is_string();
    if (!complete || !named ||
        !finished.count({row["episode_id"].get<std::string>(), row["arm"].get<std::string>()}) ||
        !seen.insert(key(row)).second) {
      ++dropped;
      continue;
    }
    kept += line + "\n";
  }
  if (dropped > 0) writeFileAtomic(file, kept);
  return dropped;
}

}  // namespace

json decisionJson(const std::string& arm, const EpisodeOutcome& outcome,
                  const executive::DecisionRecord& d) {
  std::map<int, const CandidateJudgement*> truth;
  for (const auto& j : outcome.judged.candidates) {
    if (j.decision + 1 == d.decision) truth[j.candidate] = &j;
  }
  json candidates = json::array();
  for (const executive::ProposalCandidate& c : d.candidates) {
    json pixels = json::array();
    for (const auto& p : c.pixels) pixels.push_back({p.x(), p.y()});
    const auto blocked = c.raw_verdict.firstBlocked();
    json segments = json::array();
    for (const auto& s : c.raw_verdict.segments) segments.push_back(planning::toString(s.status));
    json candidate = {
        {"id", c.id},
        {"shown_as", c.shown > 0 ? json(c.shown) : json()},
        {"view", viewName(c.view)},
        {"markers", c.markers},
        {"pixels", pixels},
        {"waypoints_W", toJson(c.raw)},
        {"validator",
         {{"status", blocked ? planning::toString(c.raw_verdict.segments[*blocked].status) : "free"},
          {"collision_free", c.raw_verdict.collision_free},
          {"first_blocked_segment", blocked ? json(*blocked) : json()},
          {"first_hit_W", blocked && c.raw_verdict.segments[*blocked].first_hit
                              ? toJson(*c.raw_verdict.segments[*blocked].first_hit)
                              : json()},
          {"segments", segments}}},
        {"repair",
         {{"status", planning::toString(c.repair.status)},
          {"waypoints_W", toJson(c.repair.points)},
          {"repaired_segments", c.repair.repaired_segments},
          {"added_length_m", c.repair.added_length_m},
          {"approached", std::any_of(c.repair.spans.begin(), c.repair.spans.end(),
                                     [](const planning::RepairedSpan& s) { return s.approached; })},
          {"output_collision_free", c.repair.verdict.collision_free}}},
        {"path_W", toJson(c.path)},
        {"usable", c.usable},
        {"safety", c.safety},
        {"provisional", c.provisional},
        {"proven_prefix_m", c.proven_prefix_m},
        {"chosen", c.id == d.choice}};
    if (!c.error.empty()) candidate["error"] = c.error;
    const auto t = truth.find(c.id);
    if (t != truth.end()) {
      candidate["truth"] = {{"raw_truly_collides", t->second->raw_truly_collides},
                            {"repaired_truly_collides", t->second->repaired_truly_collides},
                            {"blind_region", t->second->blind_region},
                            {"refusal", t->second->refusal}};
      // Truly free candidates only: the true clearance (CandidateJudgement::clearance_m).
      if (t->second->clearance_m) candidate["truth"]["clearance_m"] = *t->second->clearance_m;
    }
    candidates.push_back(std::move(candidate));
  }
  return {{"episode_id", outcome.episode.episode_id},
          {"arm", arm},
          {"decision", d.decision},
          {"step", d.step},
          {"pose", {{"position_W", toJson(d.agent.p_WB)}, {"yaw", d.agent.yaw}}},
          {"provider", d.provider},
          {"candidates", candidates},
          {"choice", choiceJson(d.choice)},
          {"follow", d.follow.empty() ? json() : json(d.follow)},
          {"followed_actions", d.followed},
          {"thought", d.thought}};
}

json predictionSteps(const EpisodeOutcome& outcome) {
  const Path3& positions = outcome.trajectory.positions;
  json steps = json::array();
  for (size_t i = 0; i < positions.size(); ++i) {
    const Eigen::Vector3d p = zUpToYUp(positions[i]);
    const bool last = i + 1 == positions.size();
    json step = {{"position", {p.x(), p.y(), p.z()}},
                 {"heading", habitatHeading(i < outcome.yaws.size() ? outcome.yaws[i] : outcome.yaws.back())},
                 {"stop", last && outcome.trajectory.called_stop}};
    if (i < outcome.collided.size() && outcome.collided[i]) step["collided"] = true;
    steps.push_back(std::move(step));
  }
  return steps;
}

EpisodeRecords::EpisodeRecords(const std::string& out,
                               const std::set<std::pair<std::string, std::string>>& finished)
    : decisions_((fs::path(out) / "decisions.jsonl").string()),
      predictions_lines_((fs::path(out) / "predictions.jsonl").string()),
      predictions_json_((fs::path(out) / "predictions.json").string()) {
  const size_t d = keepFinished(decisions_, finished, [](const json& r) {
    return r["episode_id"].get<std::string>() + "\n" + r["arm"].get<std::string>() + "\n" + r.value("decision", json()).dump();
  });
  const size_t p = keepFinished(predictions_lines_, finished, [](const json& r) {
    return r["episode_id"].get<std::string>() + "\n" + r["arm"].get<std::string>();
  });
  if (d + p > 0) {
    std::cerr << "aonav run: dropped " << d << " line(s) of " << decisions_ << " and " << p << " of "
              << predictions_lines_ << " (episodes without a result row, left by an interrupted run; they run again)\n";
  }
}

void EpisodeRecords::append(const std::string& arm, const EpisodeOutcome& outcome) const {
  std::string lines;
  for (const auto& d : outcome.decisions) lines += decisionJson(arm, outcome, d).dump() + "\n";
  if (!lines.empty()) appendFileDurably(decisions_, lines);
  const json row = {{"episode_id", outcome.episode.episode_id}, {"arm", arm}, {"steps", predictionSteps(outcome)}};
  appendFileDurably(predictions_lines_, row.dump() + "\n");
}

void EpisodeRecords::writePredictions(const std::string& arm, const sim::EpisodeSet& set) const {
  json predictions = json::object();
  if (recordFileExists(predictions_lines_)) {
    RecordFileReader in(predictions_lines_);
    for (std::string line; in.next(line);) {
      const json row = json::parse(line, nullptr, false);
      if (!row.is_object() || row.value("arm", "") != arm || !row.contains("steps")) continue;
      const std::string id = row.value("episode_id", "");
      if (set.find(id) == nullptr || predictions.contains(id)) continue;
      predictions[id] = row["steps"];
    }
  }
  writeFileAtomic(predictions_json_, predictions.dump() + "\n");
}

json mergeEpisodeRecords(
    const std::vector<std::pair<std::string, std::set<std::pair<std::string, std::string>>>>& taken,
    const std::string& out) {
  std::string decisions, predictions_lines;
  size_t decision_count = 0;
  std::map<std::string, json> predictions;  // per arm: {episode_id: steps}
  for (const auto& [dir, pairs] : taken) {
    for (const bool is_decisions : {true, false}) {
      const std::string file = (fs::path(dir) / (is_decisions ? "decisions.jsonl" : "predictions.jsonl")).string();
      if (!recordFileExists(file)) continue;
      RecordFileReader in(file);
      std::set<std::string> seen;  // a line once (a decision's key, or an episode's)
      for (std::string line; in.next(line);) {
        if (jsonNestingExceeded(line)) continue;  // nested too deep to be ours
        json row = json::parse(line, nullptr, false);
        if (!row.is_object() || !row.contains("episode_id") || !row["episode_id"].is_string() || !row.contains("arm") ||
            !row["arm"].is_string()) {
          continue;  // torn or foreign: its episode's row decides, and a row's records are whole
        }
        const std::pair<std::string, std::string> key{row["episode_id"].get<std::string>(), row["arm"].get<std::string>()};
        if (!pairs.count(key)) continue;
        const std::string id = key.first + "\n" + key.second + "\n" + (is_decisions ? row.value("decision", json()).dump() : "");
        if (!seen.insert(id).second) continue;
        if (is_decisions) {
          decisions += line + "\n";
          ++decision_count;
        } else if (row.contains("steps")) {
          predictions_lines += line + "\n";
          predictions[key.second][key.first] = row["steps"];
        }
      }
    }
  }
  json written = json::object();
  const std::string decisions_file = (fs::path(out) / "decisions.jsonl").string();
  const std::string lines_file = (fs::path(out) / "predictions.jsonl").string();
  writeFileAtomic(decisions_file, decisions);
  writeFileAtomic(lines_file, predictions_lines);
  written["decisions"] = {{"file", decisions_file}, {"lines", decision_count}};
  json per_arm = json::object();
  for (const auto& [arm, steps] : predictions) {
    const std::string name = predictions.size() == 1 ? "predictions.json" : "predictions_" + arm + ".json";
    const std::string file = (fs::path(out) / name).string();
    writeFileAtomic(file, steps.dump() + "\n");
    per_arm[arm] = {{"file", file}, {"episodes", steps.size()}};
  }
  written["predictions"] = per_arm;
  return written;
}

}  // namespace aonav::evaluation
