// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim {

Path3 dropRepeats(const Path3& positions) {
  Path3 out;
  for (const auto& p : positions) {
    if (out.empty() || (p - out.back()).norm() > 1e-9) out.push_back(p);
  }
  return out;
}

double dtw(const Path3& a, const Path3& b) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  const size_t n = a.size(), m = b.size();
  std::vector<double> prev(m + 1, std::numeric_limits<double>::infinity());
  std::vector<double> cur(m + 1, std::numeric_limits<double>::infinity());
  prev[0] = 0.0;
  for (size_t i = 1; i <= n; ++i) {
    cur[0] = std::numeric_limits<double>::infinity();
    for (size_t j = 1; j <= m; ++j) {
      const double cost = (a[i - 1] - b[j - 1]).norm();
      cur[j] = cost + std::min({prev[j], cur[j - 1], prev[j - 1]});
    }
    std::swap(prev, cur);
  }
  return prev[m];
}

EpisodeMetrics computeMetrics(const Episode& episode, const Trajectory& trajectory,
                              const Path3& reference, const GeodesicFn& geodesic,
                              double success_distance) {
  if (episode.goals.empty()) throw InvalidArgument("episode " + episode.episode_id + ": no goal");
  if (trajectory.positions.empty()) {
    throw InvalidArgument("episode " + episode.episode_id + ": empty trajectory");
  }
  const Eigen::Vector3d goal = episode.goals.front().position;
  const double radius = episode.goals.front().radius > 0 ? episode.goals.front().radius : success_distance;
  EpisodeMetrics m;
  m.navigation_error = geodesic(trajectory.positions.back(), goal);
  m.success = trajectory.called_stop && m.navigation_error < radius ? 1.0 : 0.0;
  m.success_without_stop = m.navigation_error <= radius ? 1.0 : 0.0;
  for (const auto& p : trajectory.positions) {
    if (geodesic(p, goal) < radius) {
      m.oracle_success = 1.0;
      break;
    }
  }
  m.path_length = pathLength(trajectory.positions);
  // l is the episode's start-goal distance (VLN-CE's SPL), not the prediction's first position's.
  const double l = episode.geodesic_distance > 0 ? episode.geodesic_distance : geodesic(episode.start.p_WB, goal);
  m.spl = m.success * l / std::max(l, m.path_length);
  // VLN-CE's NDTW measure drops the agent's repeated positions (turns, blocked moves) and keeps the
  // ground-truth locations as they are, normalising by their count.
  const Path3 p = dropRepeats(trajectory.positions);
  const Path3& r = reference;
  m.ndtw = r.empty() ? 0.0 : std::exp(-dtw(p, r) / (static_cast<double>(r.size()) * success_distance));
  m.sdtw = m.success * m.ndtw;
  m.collisions = trajectory.collisions;
  m.collision_rate = p.empty() ? 0.0 : static_cast<double>(trajectory.collisions) / static_cast<double>(p.size());
  m.steps = trajectory.steps;
  return m;
}

double euclideanDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); }

EpisodeMetrics missingPredictionMetrics(double start_to_goal) {
  EpisodeMetrics m;  // every rate, path length, step and collision count stays 0
  m.navigation_error = start_to_goal;
  return m;
}

Trajectory capSteps(const Trajectory& trajectory, int max_steps) {
  if (max_steps < 1) throw InvalidArgument("max_steps = " + std::to_string(max_steps) + ": must be at least 1");
  if (trajectory.steps <= max_steps) return trajectory;
  Trajectory cut;
  const size_t kept = std::min(trajectory.positions.size(), static_cast<size_t>(max_steps) + 1);
  cut.positions.assign(trajectory.positions.begin(), trajectory.positions.begin() + static_cast<std::ptrdiff_t>(kept));
  cut.called_stop = false;  // the STOP was action steps > max_steps: the episode had ended before it
  cut.steps = max_steps;
  for (const int step : trajectory.collision_steps) {
    if (step <= max_steps) cut.collision_steps.push_back(step);
  }
  cut.collisions = static_cast<int>(cut.collision_steps.size());
  return cut;
}

bool sceneMatches(const std::string& scene_id, const std::string& scene) {
  if (scene_id == scene) return true;
  // A builtin scene is only itself; a mesh matches by file name ("17DRP5sb8fy.glb").
  if (scene_id.rfind("builtin:", 0) == 0 || scene.rfind("builtin:", 0) == 0) return false;
  const std::string name = std::filesystem::path(scene).filename().string();
  return !name.empty() && name == std::filesystem::path(scene_id).filename().string();
}

void requireSceneMatches(const Episode& episode, const std::string& scene) {
  if (sceneMatches(episode.scene_id, scene)) return;
  throw InvalidArgument("episode " + episode.episode_id + ": scene_id \"" + shortPrefix(episode.scene_id) +
                        "\" is not the scene given, --scene " + shortPrefix(scene) +
                        " (scenes match by builtin id or mesh file name; score each scene's episodes with its own mesh, or use "
                        "--scenes-dir)");
}

EpisodeMetrics averageMetrics(const std::vector<EpisodeMetrics>& all) {
  EpisodeMetrics mean;
  if (all.empty()) return mean;
  for (const auto& m : all) {
    mean.navigation_error += m.navigation_error;
    mean.success += m.success;
    mean.success_without_stop += m.success_without_stop;
    mean.oracle_success += m.oracle_success;
    mean.spl += m.spl;
    mean.ndtw += m.ndtw;
    mean.sdtw += m.sdtw;
    mean.path_length += m.path_length;
    mean.collision_rate += m.collision_rate;
    mean.collisions += m.collisions;
    mean.steps += m.steps;
  }
  const double n = static_cast<double>(all.size());
  mean.navigation_error /= n;
  mean.success /= n;
  mean.success_without_stop /= n;
  mean.oracle_success /= n;
  mean.spl /= n;
  mean.ndtw /= n;
  mean.sdtw /= n;
  mean.path_length /= n;
  mean.collision_rate /= n;
  mean.collisions /= n;
  mean.steps /= n;
  return mean;
}

namespace {

using nlohmann::json;

// "<where> = <the value, shortened>: <why>".
[[noreturn]] void refuse(const std::string& where, const json& value, const std::string& why) {
  throw InvalidArgument(where + " = " + shortPrefix(value.dump()) + ": " + why);
}

bool optionalFlag(const json& step, const char* key, const std::string& where) {
  const auto found = step.find(key);
  if (found == step.end()) return false;
  if (!found->is_boolean()) refuse(where + "." + key, *found, "expected true or false");
  return found->get<bool>();
}

// A JSON object keeps the last of two equal keys: a predictions file with two trajectories for one
// episode (two shards' files joined by hand) or a step with two "stop"s would be scored on one of
// them without a word. This parser callback refuses a repeated key, naming where it is.
class RepeatedKeyCheck {
 public:
  explicit RepeatedKeyCheck(std::string source) : source_(std::move(source)) {}

  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        if (open_.size() == 1) ++step_;  // a step: an object in an episode's list
        open_.emplace_back();
        break;
      case json::parse_event_t::object_end:
        if (!open_.empty()) open_.pop_back();
        break;
      case json::parse_event_t::key:
        key(parsed.get<std::string>());
        break;
      default:
        break;
    }
    return true;
  }

 private:
  void key(const std::string& name) {
    if (open_.empty()) return;
    const bool repeated = !open_.back().insert(name).second;
    if (open_.size() == 1) {
      episode_ = name;
      step_ = -1;
      if (repeated) {
        throw InvalidArgument(source_ + ": episode \"" + shortPrefix(name) +
                              "\" has two predictions (an episode id may appear once; were two files joined?)");
      }
      return;
    }
    if (repeated) {
      const std::string step = step_ >= 0 ? "[" + std::to_string(step_) + "]" : "";
      throw InvalidArgument(source_ + ": \"" + shortPrefix(episode_) + "\"" + step + ": the key \"" + shortPrefix(name) +
                            "\" appears twice in one object (which one counts would be a guess)");
    }
  }

  std::string source_;
  std::vector<std::set<std::string>> open_;  // the keys of each open object, outermost first
  std::string episode_;
  long step_ = -1;
};

}  // namespace

std::map<std::string, Trajectory> parsePredictions(const std::string& text, const std::string& source) {
  requireJsonNesting(text, source);
  json doc;
  try {
    doc = json::parse(text, RepeatedKeyCheck(source));
  } catch (const json::exception& e) {  // syntax errors, and numbers out of range (1e400)
    throw InvalidArgument(source + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object()) refuse(source, doc, "expected {episode_id: [steps...]}");
  std::map<std::string, Trajectory> out;
  for (const auto& [id, steps] : doc.items()) {
    const std::string where = source + ": \"" + shortPrefix(id) + "\"";
    if (!steps.is_array() || steps.empty()) refuse(where, steps, "expected a non-empty list of steps");
    Trajectory t;
    for (size_t i = 0; i < steps.size(); ++i) {
      const json& s = steps[i];
      const std::string at = where + "[" + std::to_string(i) + "]";
      // An episode ends at its STOP (VLN-CE): a step after it would be scored as if it happened.
      if (t.called_stop) {
        throw InvalidArgument(at + ": a step after the STOP at step " + std::to_string(i - 1) +
                              " (an episode ends at its first STOP)");
      }
      if (!s.is_object()) refuse(at, s, "expected {\"position\": [x, y, z], ...}");
      const auto position = s.find("position");
      if (position == s.end()) throw InvalidArgument(at + ".position: missing (expected [x, y, z])");
      if (!position->is_array() || position->size() != 3) refuse(at + ".position", *position, "expected [x, y, z]");
      Eigen::Vector3d p_habitat;
      for (size_t k = 0; k < 3; ++k) {
        const json& v = (*position)[k];
        if (!v.is_number()) refuse(at + ".position", *position, "expected three numbers");
        p_habitat[static_cast<Eigen::Index>(k)] = v.get<double>();
        if (!std::isfinite(p_habitat[static_cast<Eigen::Index>(k)])) {
          refuse(at + ".position", *position, "not finite");
        }
      }
      const auto heading = s.find("heading");
      if (heading != s.end() && (!heading->is_number() || !std::isfinite(heading->get<double>()))) {
        refuse(at + ".heading", *heading, "expected a finite number (rad)");
      }
      t.positions.push_back(yUpToZUp(p_habitat));
      if (optionalFlag(s, "stop", at)) t.called_stop = true;
      if (optionalFlag(s, "collided", at)) {
        ++t.collisions;
        t.collision_steps.push_back(static_cast<int>(i));
      }
    }
    t.steps = static_cast<int>(steps.size()) - 1;
    out.emplace(id, std::move(t));
  }
  return out;
}

std::map<std::string, Trajectory> readPredictions(const std::string& filename) {
  return parsePredictions(readTextFile(filename, kMaxPredictionsBytes, "the predictions size limit"), filename);
}

}  // namespace aonav::sim
