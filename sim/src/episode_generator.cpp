// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/episode_generator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "aonav/common/action.hpp"
#include "aonav/common/demand.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"

namespace aonav::sim {

void EpisodeGenParams::validate() const {
  requireParam(count >= 1 && count <= 100000, "episodes.count", count, "must be in [1, 100000]");
  requireParam(min_geodesic > 0, "episodes.min_geodesic", min_geodesic, "must be > 0 m");
  requireParam(max_geodesic >= min_geodesic, "episodes.max_geodesic", max_geodesic, "must be >= min_geodesic");
  requireParam(waypoint_spacing > 0, "episodes.waypoint_spacing", waypoint_spacing, "must be > 0 m");
  requireParam(std::isfinite(goal_radius) && goal_radius > 0, "episodes.goal_radius", goal_radius,
               "must be > 0 m and finite");
  requireParam(max_attempts >= count, "episodes.max_attempts", max_attempts, "must be >= count");
}

namespace {

bool isStructure(const std::string& category) {
  return category == "wall" || category == "floor" || category == "ceiling";
}

Path3 densify(const Path3& corners, double spacing) {
  Path3 out;
  if (corners.empty()) return out;
  out.push_back(corners.front());
  for (size_t i = 1; i < corners.size(); ++i) {
    const Eigen::Vector3d a = corners[i - 1], b = corners[i];
    const int pieces = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing)));
    for (int k = 1; k <= pieces; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / pieces));
  }
  return out;
}

// "1 metre", "2 metres": the noun follows the number printed, so 0.4 m (at least 1) reads "1 metre", not "1 metres".
std::string metres(double d) {
  const long count = std::max(1L, std::lround(d));
  return std::to_string(count) + (count == 1 ? " metre" : " metres");
}

// Drops corners closer than 0.3 m so that door jambs do not read as turns.
Path3 simplify(const Path3& route) {
  Path3 out;
  for (const auto& p : route) {
    if (out.empty() || (p - out.back()).head<2>().norm() > 0.3) out.push_back(p);
  }
  if (out.size() == 1 && route.size() > 1) out.push_back(route.back());
  return out;
}

}  // namespace

std::string describeRoute(const Scene& scene, const Path3& raw_route) {
  const Path3 route = simplify(raw_route);
  std::vector<std::string> phrases;
  if (route.size() < 2) return "Stay where you are and stop.";
  const TriangleMesh& mesh = scene.mesh();
  std::set<size_t> mentioned;
  auto heading = [&](size_t i) {
    const Eigen::Vector3d d = route[i + 1] - route[i];
    return std::atan2(d.y(), d.x());
  };
  for (size_t leg = 0; leg + 1 < route.size(); ++leg) {
    const Eigen::Vector3d a = route[leg], b = route[leg + 1];
    std::string phrase;
    if (scene.labelled()) {
      // The first labelled object the leg passes within 1 m.
      double best_t = 2.0;
      size_t best = mesh.objects.size();
      for (size_t o = 0; o < mesh.objects.size(); ++o) {
        const SceneObject& obj = mesh.objects[o];
        if (isStructure(obj.category) || mentioned.count(o) || obj.bounds.isEmpty()) continue;
        const Eigen::Vector2d lo = obj.bounds.min().head<2>(), hi = obj.bounds.max().head<2>();
        if (segmentRectangleDistance(a.head<2>(), b.head<2>(), lo, hi) > 1.0) continue;
        const Eigen::Vector2d d = (b - a).head<2>();
        const double t = d.squaredNorm() > 0 ? (0.5 * (lo + hi) - a.head<2>()).dot(d) / d.squaredNorm() : 0.0;
        if (t < best_t && t > -0.2) {
          best_t = t;
          best = o;
        }
      }
      if (best < mesh.objects.size()) {
        mentioned.insert(best);
        phrase = "walk past the " + mesh.objects[best].category;
      } else {
        phrase = "walk forward";
      }
    } else {
      phrase = "walk forward about " + metres((b - a).head<2>().norm());
    }
    phrases.push_back(phrase);
    if (leg + 2 < route.size()) {
      const double turn = wrapToPi(heading(leg + 1) - heading(leg));
      std::string t;
      if (std::fabs(turn) > 2.6) {
        t = "turn around";
      } else if (turn > 0.5) {
        t = "turn left";
      } else if (turn < -0.5) {
        t = "turn right";
      }
      const std::string here = scene.roomAt(0.5 * (a + b));
      const std::string next = scene.roomAt(0.5 * (route[leg + 1] + route[leg + 2]));
      if (!next.empty() && next != here) {
        t += t.empty() ? "go into the " + next : " into the " + next;
      }
      if (!t.empty()) phrases.push_back(t);
    }
  }
  // The ending: the nearest labelled object to the goal, else the room.
  const Eigen::Vector3d goal = route.back();
  std::string ending = "stop";
  if (scene.labelled()) {
    double best = 1.5;
    for (const SceneObject& obj : mesh.objects) {
      if (isStructure(obj.category) || obj.bounds.isEmpty()) continue;
      const double d = segmentRectangleDistance(goal.head<2>(), goal.head<2>(), obj.bounds.min().head<2>(),
                                                obj.bounds.max().head<2>());
      if (d < best) {
        best = d;
        ending = "stop by the " + obj.category;
      }
    }
    if (ending == "stop" && !scene.roomAt(goal).empty()) ending = "stop in the " + scene.roomAt(goal);
  }
  // Merge consecutive "walk forward" phrases.
  std::vector<std::string> merged;
  for (const auto& p : phrases) {
    if (!merged.empty() && p == "walk forward" && merged.back() == "walk forward") continue;
    merged.push_back(p);
  }
  // "walk past the table and stop by the table" names the object twice: "walk to the table and stop there".
  const std::string by = "stop by the ";
  if (!merged.empty() && ending.compare(0, by.size(), by) == 0 &&
      merged.back() == "walk past the " + ending.substr(by.size())) {
    merged.back() = "walk to the " + ending.substr(by.size());
    ending = "stop there";
  }
  std::string text;
  for (size_t i = 0; i < merged.size(); ++i) text += (i == 0 ? "" : ", ") + merged[i];
  text += (text.empty() ? "" : " and ") + ending + ".";
  text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return text;
}

std::vector<Episode> generateEpisodes(const Scene& scene, const EpisodeGenParams& params) {
  params.validate();
  std::mt19937 rng(params.seed);
  const NavMesh& nav = scene.navmesh();
  // The main floor: the lower decile of navigable heights (table and bed tops are islands).
  std::vector<double> heights;
  for (int i = 0; i < 200; ++i) heights.push_back(scene.randomNavigablePoint(rng).z());
  std::sort(heights.begin(), heights.end());
  const double floor_z = heights[heights.size() / 10];
  std::vector<Episode> out;
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  for (int attempt = 0; attempt < params.max_attempts && static_cast<int>(out.size()) < params.count; ++attempt) {
    const Eigen::Vector3d start = scene.randomNavigablePoint(rng);
    const Eigen::Vector3d goal = scene.randomNavigablePoint(rng);
    if (std::fabs(start.z() - floor_z) > 0.3 || std::fabs(goal.z() - floor_z) > 0.3) continue;
    if ((goal - start).norm() < 0.5 * params.min_geodesic) continue;
    const auto path = nav.shortestPath(start, goal);
    if (!path) continue;
    const double geodesic = pathLength(*path);
    if (geodesic < params.min_geodesic || geodesic > params.max_geodesic) continue;
    Episode ep;
    ep.episode_id = std::to_string(out.size() + 1);
    ep.trajectory_id = ep.episode_id;
    ep.scene_id = scene.id();
    ep.start.p_WB = start;
    ep.start.yaw = yaw(rng);
    ep.goals.push_back({goal, params.goal_radius});
    ep.reference_path = densify(*path, params.waypoint_spacing);
    for (auto& p : ep.reference_path) p = scene.onSurface(p);
    ep.geodesic_distance = geodesic;
    ep.instruction = describeRoute(scene, *path);
    out.push_back(std::move(ep));
  }
  if (static_cast<int>(out.size()) < params.count) {
    throwInvalid("episodes.count", params.count,
                 "only " + std::to_string(out.size()) + " start/goal pairs with geodesic distance in [" +
                     std::to_string(params.min_geodesic) + ", " + std::to_string(params.max_geodesic) +
                     "] m found in " + scene.id());
  }
  return out;
}

void FollowerParams::validate() const {
  requireParam(std::isfinite(forward_step) && forward_step > 0, "follower.forward_step", forward_step, "must be > 0 m");
  requireParam(std::isfinite(turn_angle) && turn_angle > 0 && turn_angle <= kPi / 2, "follower.turn_angle", turn_angle,
               "must be in (0, pi/2] rad");
}

namespace {

// z of the path where it passes closest to p in x and y.
double heightOnPath(const Path3& path, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  double z = path.front().z();
  for (size_t i = 1; i < path.size(); ++i) {
    const Eigen::Vector3d a = path[i - 1], b = path[i];
    const Eigen::Vector2d ab = (b - a).head<2>();
    const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).head<2>().dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    const Eigen::Vector3d q = a + t * (b - a);
    const double d = (q - p).head<2>().squaredNorm();
    if (d < best) {
      best = d;
      z = q.z();
    }
  }
  return z;
}

}  // namespace

GroundTruth followReferencePath(const Episode& episode, const FollowerParams& params) {
  params.validate();
  Path3 targets = episode.reference_path;
  if (targets.empty() && !episode.goals.empty()) targets.push_back(episode.goals.front().position);
  const std::string where = "episode " + episode.episode_id;
  if (!episode.start.p_WB.allFinite() || !std::isfinite(episode.start.yaw)) {
    throw InvalidArgument(where + ": the start pose is not finite");
  }
  for (const auto& t : targets) {
    if (!t.allFinite()) throw InvalidArgument(where + ": a reference_path point is not finite");
  }
  Path3 surface{episode.start.p_WB};
  surface.insert(surface.end(), targets.begin(), targets.end());
  GroundTruth gt;
  Eigen::Vector3d p = episode.start.p_WB;
  double yaw = episode.start.yaw;
  gt.locations.push_back(p);
  const double half_turn = 0.5 * params.turn_angle + 1e-9;
  // Aimed within half a turn, a step brings the agent closer to a point farther than this.
  const double stop_within = params.forward_step / (2.0 * std::cos(0.5 * params.turn_angle));
  // Each step towards a point farther than one step gains at least forward_step (cos(half turn) - 1/2)
  // >= 0.2 forward_step, so the steps are bounded by the route's length.
  const double bound = 5.0 * pathLength(surface) / params.forward_step + 6.0 * static_cast<double>(surface.size()) + 10;
  for (size_t i = 0; i < targets.size(); ++i) {
    const bool last = i + 1 == targets.size();
    for (;;) {
      const Eigen::Vector2d d = (targets[i] - p).head<2>();
      const double distance = d.norm();
      if (distance <= (last ? stop_within : params.forward_step)) break;
      double error = wrapToPi(std::atan2(d.y(), d.x()) - yaw);
      while (std::fabs(error) > half_turn) {
        const double turn = error > 0 ? params.turn_angle : -params.turn_angle;
        yaw = wrapToPi(yaw + turn);
        error -= turn;
        gt.actions.push_back(static_cast<int>(turn > 0 ? Action::kTurnLeft : Action::kTurnRight));
      }
      p.head<2>() += params.forward_step * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
      p.z() = heightOnPath(surface, p);
      gt.locations.push_back(p);
      gt.actions.push_back(static_cast<int>(Action::kForward));
      ++gt.forward_steps;
      AONAV_DEMAND(gt.forward_steps <= bound, "the reference path follower does not converge");
    }
  }
  gt.actions.push_back(static_cast<int>(Action::kStop));
  return gt;
}

size_t countShortRoutes(const std::vector<Episode>& episodes) {
  size_t count = 0;
  for (const Episode& e : episodes) {
    if (!e.goals.empty() && e.geodesic_distance < 2.0 * e.goals.front().radius) ++count;
  }
  return count;
}

std::string shortRoutesWarning(const std::vector<Episode>& episodes) {
  const size_t count = countShortRoutes(episodes);
  if (count == 0) return "";
  double radius = 0;
  for (const Episode& e : episodes) {
    if (!e.goals.empty() && e.geodesic_distance < 2.0 * e.goals.front().radius) {
      radius = e.goals.front().radius;
      break;
    }
  }
  std::ostringstream out;
  out << count << " of " << episodes.size() << " routes are shorter than twice the goal radius (2 x " << radius
      << " m): success is within reach from the first half of the route; raise the minimum geodesic distance or "
         "lower the goal radius";
  return out.str();
}

std::string groundTruthFilename(const std::string& episodes_filename) {
  for (const char* const suffix : {".json.gz", ".json"}) {
    const std::string ending = suffix;
    if (episodes_filename.size() > ending.size() &&
        episodes_filename.compare(episodes_filename.size() - ending.size(), ending.size(), ending) == 0) {
      return episodes_filename.substr(0, episodes_filename.size() - ending.size()) + "_gt" + ending;
    }
  }
  return episodes_filename + "_gt.json.gz";
}

SceneFrame sceneFrameOf(const std::string& source, const MeshLoadParams& load) {
  if (parseBuiltinScene(source)) return {};
  return {load.scale, load.up == UpAxis::kY ? "y" : "z"};
}

std::string writeGeneratedSplit(EpisodeSet& set, const std::string& filename) {
  std::optional<InstructionVocabulary> vocabulary = InstructionVocabulary::fromSetJson(set.extra_json, filename);
  if (!vocabulary) {
    std::vector<std::string> instructions;
    for (const Episode& e : set.episodes) instructions.push_back(e.instruction);
    vocabulary = InstructionVocabulary::fromInstructions(instructions);
    nlohmann::json doc = set.extra_json.empty() ? nlohmann::json::object() : nlohmann::json::parse(set.extra_json);
    doc["instruction_vocab"] = nlohmann::json::parse(vocabulary->toJson());
    set.extra_json = doc.dump();
  }
  std::map<std::string, GroundTruth> gt;
  for (Episode& e : set.episodes) {
    e.instruction_tokens = vocabulary->tokens(e.instruction);
    gt[e.episode_id] = followReferencePath(e);
  }
  const std::string gt_file = groundTruthFilename(filename);
  writeEpisodes(set, filename);
  writeGroundTruth(gt, gt_file);
  return gt_file;
}

}  // namespace aonav::sim
