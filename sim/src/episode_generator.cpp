// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/episode_generator.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"

namespace aonav::sim {

void EpisodeGenParams::validate() const {
  requireParam(count >= 1 && count <= 100000, "episodes.count", count, "must be in [1, 100000]");
  requireParam(min_geodesic > 0, "episodes.min_geodesic", min_geodesic, "must be > 0 m");
  requireParam(max_geodesic >= min_geodesic, "episodes.max_geodesic", max_geodesic, "must be >= min_geodesic");
  requireParam(waypoint_spacing > 0, "episodes.waypoint_spacing", waypoint_spacing, "must be > 0 m");
  requireParam(goal_radius > 0, "episodes.goal_radius", goal_radius, "must be > 0 m");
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

std::string metres(double d) {
  std::ostringstream out;
  out << std::max(1L, std::lround(d));
  return out.str() + (std::lround(d) == 1 ? " metre" : " metres");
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

}  // namespace aonav::sim
