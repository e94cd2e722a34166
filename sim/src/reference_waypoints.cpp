// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/reference_waypoints.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "aonav/common/errors.hpp"

namespace aonav::sim {

namespace {
constexpr int kDrawsPerPoint = 200;
}  // namespace

void LabelLocationParams::validate() const {
  requireParam(count >= 1 && count <= 1000000, "--locations", count, "must be in [1, 1000000]");
  requireParam(std::isfinite(min_spacing) && min_spacing >= 0.0 && min_spacing <= 10.0, "--min-spacing", min_spacing,
               "must be in [0, 10] m");
  requireParam(headings >= 1 && headings <= 12, "--headings", headings, "must be in [1, 12]");
}

std::vector<AgentPose> sampleLabelLocations(const Scene& scene, const LabelLocationParams& params) {
  params.validate();
  std::mt19937 rng(static_cast<std::mt19937::result_type>(params.seed));
  std::uniform_real_distribution<double> first_yaw(-kPi, kPi);
  const int points = (params.count + params.headings - 1) / params.headings;
  std::vector<Eigen::Vector3d> kept;
  std::vector<AgentPose> out;
  for (int i = 0; i < points; ++i) {
    bool placed = false;
    for (int draw = 0; draw < kDrawsPerPoint && !placed; ++draw) {
      const Eigen::Vector3d p = scene.randomNavigablePoint(rng);
      const bool spaced = std::all_of(kept.begin(), kept.end(), [&](const Eigen::Vector3d& q) {
        return (p - q).head<2>().norm() >= params.min_spacing;
      });
      if (!spaced) continue;
      kept.push_back(p);
      placed = true;
      const double yaw0 = first_yaw(rng);
      for (int h = 0; h < params.headings && static_cast<int>(out.size()) < params.count; ++h) {
        AgentPose pose;
        pose.p_WB = p;
        pose.yaw = wrapToPi(yaw0 + 2.0 * kPi * h / params.headings);
        out.push_back(pose);
      }
    }
    if (!placed) {
      throw InvalidArgument("--locations " + std::to_string(params.count) + ": scene " + scene.id() + " has room for " +
                            std::to_string(kept.size()) + " points " + std::to_string(params.min_spacing) +
                            " m apart (" + std::to_string(kDrawsPerPoint) +
                            " draws found no further one); ask for fewer locations, more --headings or a smaller "
                            "--min-spacing");
    }
  }
  return out;
}

std::vector<int> freeLengthPeaks(const std::vector<double>& free_length, const ReferenceWaypointParams& params) {
  const int n = static_cast<int>(free_length.size());
  if (n == 0) return {};
  const auto at = [&](int i) { return free_length[static_cast<size_t>(((i % n) + n) % n)]; };
  std::vector<bool> peak(static_cast<size_t>(n), false);
  for (int i = 0; i < n; ++i) {
    if (at(i) < params.min_distance) continue;
    bool best = true;
    for (int j = -params.window; j <= params.window && best; ++j) best = at(i + j) <= at(i) + params.tolerance;
    peak[static_cast<size_t>(i)] = best;
  }
  std::vector<int> out;
  if (std::all_of(peak.begin(), peak.end(), [](bool b) { return b; })) {
    // One run all round (open floor): equal parts from heading 0.
    const int parts = (n + params.max_run - 1) / params.max_run;
    for (int p = 0; p < parts; ++p) out.push_back((p * n / parts + ((p + 1) * n / parts - 1)) / 2);
    return out;
  }
  // Start the scan just after a non-peak heading so that no run is cut by the wrap.
  int start = 0;
  while (peak[static_cast<size_t>(start)]) ++start;
  for (int k = 1; k <= n; ++k) {
    const int i = (start + k) % n;
    if (!peak[static_cast<size_t>(i)]) continue;
    int length = 0;
    while (peak[static_cast<size_t>((i + length) % n)]) ++length;
    const int parts = (length + params.max_run - 1) / params.max_run;
    for (int p = 0; p < parts; ++p) {
      const int lo = p * length / parts, hi = (p + 1) * length / parts - 1;
      out.push_back((i + (lo + hi) / 2) % n);
    }
    k += length - 1;
  }
  return out;
}

std::vector<Eigen::Vector3d> referenceWaypoints(const Scene& scene, const AgentPose& agent,
                                                const ReferenceWaypointParams& params) {
  const int n = params.headings;
  std::vector<double> free_length(static_cast<size_t>(n));
  std::vector<Eigen::Vector3d> ends(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double yaw = agent.yaw - 2.0 * kPi * k / n;  // heading k, clockwise (ETPNav's bins)
    const Eigen::Vector3d goal = agent.p_WB + params.max_distance * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
    const MoveResult move = scene.navmesh().tryStep(agent.p_WB, goal, /*allow_sliding=*/false);
    ends[static_cast<size_t>(k)] = move.position;
    free_length[static_cast<size_t>(k)] = (move.position - agent.p_WB).head<2>().norm();
  }
  std::vector<Eigen::Vector3d> out;
  for (int k : freeLengthPeaks(free_length, params)) {
    Eigen::Vector3d end = scene.onSurface(ends[static_cast<size_t>(k)]);
    if (params.robot) {
      const Eigen::Vector3d dir = (end - agent.p_WB).normalized();
      double length = (end - agent.p_WB).head<2>().norm();
      while (length >= params.min_distance && scene.oracle().sweepCollides(agent.p_WB, end, *params.robot)) {
        length -= 0.05;
        end = scene.onSurface(agent.p_WB + dir * length);
      }
      if (length < params.min_distance) continue;
    }
    out.push_back(end);
  }
  return out;
}

}  // namespace aonav::sim
