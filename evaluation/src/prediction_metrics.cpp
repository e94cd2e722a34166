// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/prediction_metrics.hpp"

#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/text.hpp"
#include "aonav/sim/episode_ids.hpp"
#include "aonav/sim/metrics.hpp"
#include "aonav/sim/scene.hpp"
#include "aonav/sim/scene_catalog.hpp"

namespace aonav::evaluation {

using nlohmann::json;

namespace {
// How far a prediction's first step may lie from the episode's start (m): the agent is placed
// there.
constexpr double kMaxStartOffset = 0.5;
// Ids listed in full in missing_episodes / unknown_episodes / cut_at_max_steps; the count is always
// whole.
constexpr size_t kMaxListedIds = 20;

// Metric names: scene-free answers carry "_euclidean" on every number measured with straight-line
// distances, so no Euclidean value is ever read as VLN-CE's geodesic NE, SR, OSR or SPL.
json metricsJson(const sim::EpisodeMetrics& m, bool geodesic) {
  const std::string e = geodesic ? "" : "_euclidean";
  return {{"ne" + e, m.navigation_error},
          {"sr" + e, m.success},
          {"sr_without_stop" + e, m.success_without_stop},
          {"osr" + e, m.oracle_success},
          {"spl" + e, m.spl},
          {"ndtw", m.ndtw},
          {"sdtw" + e, m.sdtw},
          {"path_length", m.path_length},
          {"collisions", m.collisions},
          {"collision_rate", m.collision_rate},
          {"steps", m.steps}};
}

json idList(const std::vector<std::string>& ids) {
  json shown = json::array();
  for (size_t i = 0; i < std::min(ids.size(), kMaxListedIds); ++i) shown.push_back(ids[i]);
  return {{"count", ids.size()}, {"ids", shown}, {"ids_shortened", ids.size() > kMaxListedIds}};
}

json metricsDefinitions(bool geodesic, bool have_gt, int max_steps) {
  const std::string d = geodesic ? "geodesic (navmesh)" : "Euclidean (straight-line, no mesh)";
  json out = {
      {"distance",
       geodesic
           ? "geodesic: NE, SR, OSR, SPL and SDTW use navmesh geodesic distances (VLN-CE)"
           : "euclidean: no --scene or --scenes-dir, so NE, SR, OSR, SPL and SDTW use "
             "straight-line "
             "distances (named *_euclidean; a lower bound of the geodesic, so sr_euclidean >= SR)"},
      {"ne", "NE: " + d + " distance from the final position to the goal (m)"},
      {"sr",
       "STOP called and NE < 3 m (the goal radius, 3 m in R2R-CE/RxR-CE; VLN-CE online "
       "evaluation)"},
      {"sr_without_stop", "NE <= 3 m without the STOP check (VLN-CE's offline scripts)"},
      {"osr", "NE < 3 m at some step"},
      {"spl", "SR * l / max(l, p): l = info.geodesic_distance of the episode file (else the " + d +
                  " start-goal distance), p = path length"},
      {"ndtw",
       "exp(-DTW(P, R) / (|R| * 3 m)), 3D Euclidean, P the positions with repeats dropped, R the " +
           std::string(have_gt ? "ground-truth locations (--gt)"
                               : "episode's reference_path (no --gt given)") +
           "; needs no mesh"},
      {"sdtw", "SR * nDTW"},
      {"path_length", "sum of the Euclidean steps (m)"},
      {"collisions",
       "steps whose \"collided\" flag is true (habitat's previous_step_collided count)"},
      {"collision_rate", "collisions / distinct positions"},
      {"steps", "actions taken: prediction steps - 1 (the first step is the start pose)"},
      {"max_steps", "an episode ends after " + std::to_string(max_steps) +
                        " actions (VLN-CE MAX_EPISODE_STEPS): a longer prediction is cut there and "
                        "its later STOP "
                        "dropped (SR 0); listed in cut_at_max_steps"},
      {"missing_episodes",
       "scored episodes with no prediction count as failures (VLN-CE leaderboard): SR, "
       "sr_without_stop, OSR, SPL, nDTW and SDTW 0; NE the start-goal distance (the agent never "
       "left; info.geodesic_distance when geodesic and given); path length, steps, collisions 0"},
      {"unknown_episodes", "prediction ids not in the episode file: not scored"}};
  if (!geodesic) {
    for (const char* name : {"ne", "sr", "sr_without_stop", "osr", "spl", "sdtw"}) {
      out[std::string(name) + "_euclidean"] = out[name];
      out.erase(name);
    }
  }
  return out;
}

// Where each scored episode's geodesics come from.
struct SceneSource {
  std::string scene;       // --scene
  std::string scenes_dir;  // --scenes-dir
  sim::MeshLoadParams load;
  bool up_given = false;
};

std::shared_ptr<const sim::Scene> loadEpisodeScene(const std::string& scene_id,
                                                   const SceneSource& source) {
  if (sim::parseBuiltinScene(scene_id)) return sim::Scene::load(scene_id, source.load);
  // Habitat's GLBs are y up, whether the mesh comes from --scene or --scenes-dir (as run loads
  // them).
  const sim::MeshLoadParams load = sim::sceneLoadParams(scene_id, source.load, !source.up_given);
  if (!source.scene.empty()) return sim::Scene::load(source.scene, load);
  return sim::Scene::load(sim::resolveSceneId(scene_id, source.scenes_dir), load);
}

// What is scored: the episodes (kept to --episode-ids), the predictions and ground truth read, the
// prediction ids that are not scored, and the episodes whose prediction was cut at max_steps.
struct Scoring {
  sim::EpisodeSet file_set, set;
  std::map<std::string, sim::Trajectory> predictions;
  std::map<std::string, sim::GroundTruth> gt;
  std::vector<std::string> unknown, not_selected;
  std::set<std::string> cut;
  bool geodesic = false;
};

// The files read and checked before any mesh is loaded.
Scoring readScoring(const MetricsOptions& o) {
  Scoring s;
  s.geodesic = !o.scene.empty() || !o.scenes_dir.empty();
  s.file_set = sim::readEpisodes(o.episodes);
  s.set = o.episode_ids.empty()
              ? s.file_set
              : sim::selectEpisodes(s.file_set, sim::readEpisodeIds(o.episode_ids), o.episodes);
  s.predictions = sim::readPredictions(o.predictions);
  if (!o.ground_truth.empty()) s.gt = sim::readGroundTruth(o.ground_truth);
  const sim::EpisodeSet& file_set = s.file_set;
  const sim::EpisodeSet& set = s.set;
  const auto& predictions = s.predictions;
  const auto& gt = s.gt;
  std::vector<std::string>& unknown = s.unknown;
  std::vector<std::string>& not_selected = s.not_selected;
  for (const auto& [id, t] : predictions) {
    if (file_set.find(id) == nullptr) {
      unknown.push_back(id);
    } else if (set.find(id) == nullptr) {
      not_selected.push_back(id);
    }
  }
  // Means over missing episodes only would read as SR 0 for predictions of another split: refused.
  if (unknown.size() + not_selected.size() == predictions.size()) {
    throw InvalidArgument(
        o.predictions + ": no prediction is for a scored episode of " +
        (o.episode_ids.empty() ? o.episodes : o.episode_ids) + " (" +
        std::to_string(predictions.size()) + " predictions" +
        (unknown.empty() ? "" : ", e.g. \"" + shortPrefix(unknown.front(), 40) + "\" is unknown") +
        ")");
  }
  // Checked before any mesh is loaded: a wrong --scene is refused at once, naming the episode.
  if (!o.scene.empty()) {
    for (const sim::Episode& e : set.episodes) sim::requireSceneMatches(e, o.scene);
  }
  if (!o.ground_truth.empty()) {
    for (const sim::Episode& e : set.episodes) {
      if (gt.count(e.episode_id) == 0) {
        throw InvalidArgument(o.ground_truth + ": no ground truth for episode " + e.episode_id +
                              " of " + o.episodes);
      }
    }
  }

  return s;
}

// The scored episodes grouped by scene (one group without a scene), every scene resolved before
// the first (slow) load.
std::map<std::string, std::vector<size_t>> episodesByScene(const MetricsOptions& o,
                                                           const Scoring& s) {
  const sim::EpisodeSet& set = s.set;
  const bool geodesic = s.geodesic;
  std::map<std::string, std::vector<size_t>> by_scene;
  for (size_t i = 0; i < set.episodes.size(); ++i) {
    // By scene_id with --scene too: its up axis follows the id (Habitat ids y up), as in run.
    by_scene[geodesic ? set.episodes[i].scene_id : std::string()].push_back(i);
  }
  // Every scene resolved before the first (slow) load: a missing one is refused at once.
  if (!o.scenes_dir.empty()) {
    for (const auto& [scene_id, indices] : by_scene) {
      if (sim::parseBuiltinScene(scene_id)) continue;
      try {
        sim::resolveSceneId(scene_id, o.scenes_dir);
      } catch (const InvalidArgument& e) {
        throw InvalidArgument("--scenes-dir " + o.scenes_dir + ": episode " +
                              set.episodes[indices.front()].episode_id + ": " + e.what());
      }
    }
  }
  return by_scene;
}

// One episode's metrics and its row of per_episode.
std::pair<sim::EpisodeMetrics, json> scoreEpisode(const MetricsOptions& o, Scoring& s, size_t i,
                                                  const sim::GeodesicFn& distance,
                                                  const std::string& scene_name) {
  const bool geodesic = s.geodesic;
  const auto& predictions = s.predictions;
  const auto& gt = s.gt;
  std::set<std::string>& cut = s.cut;
  const sim::Episode& episode = s.set.episodes[i];
  const std::string& id = episode.episode_id;
  const std::string where = o.predictions + ": \"" + shortPrefix(id) + "\"";
  if (episode.goals.empty()) throw InvalidArgument(o.episodes + ": episode " + id + ": no goal");
  const auto p = predictions.find(id);
  sim::EpisodeMetrics m;
  if (p == predictions.end()) {
    const double start_to_goal = geodesic && episode.geodesic_distance > 0
                                     ? episode.geodesic_distance
                                     : distance(episode.start.p_WB, episode.goals.front().position);
    if (!std::isfinite(start_to_goal)) {
      throw InvalidArgument(o.episodes + ": episode " + id +
                            ": no navmesh path from its start to its goal in " + scene_name +
                            " (the NE of its missing prediction is undefined)");
    }
    m = sim::missingPredictionMetrics(start_to_goal);
  } else {
    // VLN-CE's inference records the start pose as the first step: a trajectory that begins
    // elsewhere is another episode's, or was cut, and would be scored as a teleport.
    const double offset = (p->second.positions.front() - episode.start.p_WB).norm();
    if (offset > kMaxStartOffset) {
      throw InvalidArgument(where + "[0].position: " + std::to_string(offset) +
                            " m from the episode's start (at most " +
                            std::to_string(kMaxStartOffset) +
                            " m: the first step is the start pose)");
    }
    const sim::Trajectory t = sim::capSteps(p->second, o.max_steps);
    if (t.steps < p->second.steps) cut.insert(id);
    const auto g = gt.find(id);
    const Path3& reference = g != gt.end() ? g->second.locations : episode.reference_path;
    m = sim::computeMetrics(episode, t, reference, distance);
    // NE is a geodesic distance: a final position the navmesh cannot reach has none, and a JSON
    // answer never holds NaN or null for a number.
    if (!std::isfinite(m.navigation_error)) {
      const Eigen::Vector3d last = zUpToYUp(t.positions.back());
      throw InvalidArgument(where + "[" + std::to_string(t.positions.size() - 1) +
                            "].position = [" + std::to_string(last.x()) + ", " +
                            std::to_string(last.y()) + ", " + std::to_string(last.z()) +
                            "]: no navmesh path from it to the goal of " + scene_name +
                            " (navigation error undefined)");
    }
  }
  json row = metricsJson(m, geodesic);
  for (const auto& [name, value] : row.items()) {
    if (!value.is_number() || !std::isfinite(value.get<double>())) {
      throw InvalidArgument(where + ": metric " + name + " is not finite (" + value.dump() + ")");
    }
  }
  row["predicted"] = p != predictions.end();
  return {m, std::move(row)};
}

json answerOf(const MetricsOptions& o, const Scoring& s,
              const std::vector<sim::EpisodeMetrics>& all, std::vector<json>& rows) {
  const sim::EpisodeSet& set = s.set;
  const bool geodesic = s.geodesic;
  const auto& predictions = s.predictions;
  const auto& cut = s.cut;
  const auto& unknown = s.unknown;
  const auto& not_selected = s.not_selected;
  json per_episode = json::object();
  for (size_t i = 0; i < set.episodes.size(); ++i)
    per_episode[set.episodes[i].episode_id] = rows[i];
  std::vector<std::string> missing_in_order;
  for (const sim::Episode& e : set.episodes) {
    if (predictions.count(e.episode_id) == 0) missing_in_order.push_back(e.episode_id);
  }
  std::vector<std::string> cut_in_order;
  for (const sim::Episode& e : set.episodes) {
    if (cut.count(e.episode_id) > 0) cut_in_order.push_back(e.episode_id);
  }
  const std::vector<std::string> geodesic_names = {"ne",  "sr",  "sr_without_stop",
                                                   "osr", "spl", "sdtw"};
  std::vector<std::string> euclidean_names;
  for (const auto& name : geodesic_names) euclidean_names.push_back(name + "_euclidean");
  json out = {
      {"episodes", set.episodes.size()},
      {"predicted", set.episodes.size() - missing_in_order.size()},
      {"distance", geodesic ? "geodesic" : "euclidean"},
      {"geodesic", geodesic},
      {"geodesic_metrics", geodesic ? json(geodesic_names) : json::array()},
      {"euclidean_metrics", geodesic ? json::array() : json(euclidean_names)},
      {"distance_free_metrics", {"ndtw", "path_length", "collisions", "collision_rate", "steps"}},
      {"episode_selection",
       o.episode_ids.empty() ? "all episodes of " + o.episodes : o.episode_ids},
      {"missing_episodes", idList(missing_in_order)},
      {"unknown_episodes", idList(unknown)},
      {"not_selected_episodes", idList(not_selected)},
      {"cut_at_max_steps", idList(cut_in_order)},
      {"aggregate", metricsJson(sim::averageMetrics(all), geodesic)},
      {"per_episode", per_episode},
      {"definitions", metricsDefinitions(geodesic, !o.ground_truth.empty(), o.max_steps)}};
  if (!missing_in_order.empty()) {
    std::cerr << "aonav metrics: " << missing_in_order.size() << " of " << set.episodes.size()
              << " episodes have no prediction in " << o.predictions << "; scored as failures\n";
  }
  if (!unknown.empty()) {
    std::cerr << "aonav metrics: " << unknown.size() << " predictions are for episodes not in "
              << o.episodes << "; not scored\n";
  }
  return out;
}

}  // namespace

json scorePredictions(const MetricsOptions& o) {
  if (!o.scene.empty() && !o.scenes_dir.empty()) {
    throw InvalidArgument("give --scene (one mesh) or --scenes-dir (a scene dataset), not both");
  }
  if (o.max_steps < 1)
    throwInvalid("--max-steps", std::to_string(o.max_steps), "must be at least 1");
  Scoring s = readScoring(o);
  const bool geodesic = s.geodesic;
  // Scenes one at a time, episodes grouped by scene; the answer keeps the episode file's order.
  const std::map<std::string, std::vector<size_t>> by_scene = episodesByScene(o, s);
  const SceneSource source{o.scene, o.scenes_dir, o.load, o.up_given};
  std::vector<sim::EpisodeMetrics> all(s.set.episodes.size());
  std::vector<json> rows(s.set.episodes.size());
  for (const auto& [scene_id, indices] : by_scene) {
    std::shared_ptr<const sim::Scene> scene;
    if (geodesic) {
      try {
        scene = loadEpisodeScene(scene_id, source);
      } catch (const InvalidArgument& e) {
        if (o.scenes_dir.empty()) throw;  // --scene names itself
        throw InvalidArgument("--scenes-dir " + o.scenes_dir + ": episode " +
                              s.set.episodes[indices.front()].episode_id + ": " + e.what());
      }
    }
    const std::string scene_name = o.scene.empty() ? scene_id : o.scene;
    const sim::GeodesicFn distance =
        geodesic ? sim::GeodesicFn([&scene](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
          return scene->navmesh().geodesicDistance(a, b);
        })
                 : sim::GeodesicFn(sim::euclideanDistance);
    for (const size_t i : indices)
      std::tie(all[i], rows[i]) = scoreEpisode(o, s, i, distance, scene_name);
  }
  return answerOf(o, s, all, rows);
}

}  // namespace aonav::evaluation
