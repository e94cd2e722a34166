// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "aonav/common/errors.hpp"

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
  const double l = episode.geodesic_distance > 0 ? episode.geodesic_distance
                                                 : geodesic(trajectory.positions.front(), goal);
  m.spl = m.success * l / std::max(l, m.path_length);
  const Path3 p = dropRepeats(trajectory.positions);
  const Path3 r = dropRepeats(reference);
  m.ndtw = r.empty() ? 0.0 : std::exp(-dtw(p, r) / (static_cast<double>(r.size()) * success_distance));
  m.sdtw = m.success * m.ndtw;
  m.collisions = trajectory.collisions;
  m.collision_rate = p.empty() ? 0.0 : static_cast<double>(trajectory.collisions) / static_cast<double>(p.size());
  m.steps = trajectory.steps;
  return m;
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

}  // namespace aonav::sim
