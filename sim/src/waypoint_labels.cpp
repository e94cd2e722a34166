// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/waypoint_labels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <xtensor/xadapt.hpp>
#include <xtensor/xnpy.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim {

namespace {

constexpr double kTwoPi = 2.0 * kPi;
constexpr double kSigmaAngle = 1.0;     // bins (ETPNav: sigma=(1, 2))
constexpr double kSigmaDistance = 2.0;  // bins
constexpr int kProbeSteps = 12;         // ETPNav: range(12) moves of FORWARD_STEP_SIZE 0.25 m

// scipy.ndimage.gaussian_filter's kernel radius: int(truncate * sigma + 0.5) with truncate 4.
int kernelRadius(double sigma) { return static_cast<int>(4.0 * sigma + 0.5); }

template <typename T>
void writeNpyOf(const std::string& file, const std::vector<T>& data, const std::vector<size_t>& shape) {
  size_t size = 1;
  for (size_t s : shape) size *= s;
  if (size != data.size()) {
    throw InvalidArgument(file + ": " + std::to_string(data.size()) + " values do not fill the array's shape (" +
                          std::to_string(size) + " values)");
  }
  const auto array = xt::adapt(data.data(), data.size(), xt::no_ownership(), shape);
  writeFileAtomic(file, xt::dump_npy(array));
}

}  // namespace

PolarPoint toPolar(const AgentPose& agent, const Eigen::Vector3d& p) {
  if (!agent.p_WB.allFinite() || !std::isfinite(agent.yaw) || !p.allFinite()) {
    throw InvalidArgument("waypoint label: a non-finite agent pose or waypoint");
  }
  const Eigen::Vector2d d = (p - agent.p_WB).head<2>();
  PolarPoint q;
  q.distance = d.norm();
  // Clockwise from the heading: the negated counter-clockwise angle, in [0, 2 pi).
  double angle = -(std::atan2(d.y(), d.x()) - agent.yaw);
  angle = std::fmod(angle, kTwoPi);
  if (angle < 0.0) angle += kTwoPi;
  if (angle >= kTwoPi) angle = 0.0;
  q.angle = q.distance > 0.0 ? angle : 0.0;
  return q;
}

Eigen::Vector3d fromPolar(const AgentPose& agent, const PolarPoint& q, double z) {
  const double world = agent.yaw - q.angle;  // clockwise angle back to a counter-clockwise yaw
  return {agent.p_WB.x() + q.distance * std::cos(world), agent.p_WB.y() + q.distance * std::sin(world), z};
}

int angleIndex(double angle, int angles) {
  const double bin = kTwoPi / angles;
  double a = std::fmod(angle, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  int index = static_cast<int>(std::floor(a / bin + 0.5));  // nearest bin (ETPNav get_viewIndex15)
  return index >= angles ? 0 : index;
}

int distanceIndex(double distance) {
  if (!std::isfinite(distance)) return -1;
  const int steps = static_cast<int>(std::floor(distance / kLabelBin));
  if (steps < 1 || steps > kLabelDistances) return -1;
  return steps - 1;
}

int obstacleIndex(const std::optional<double>& obstacle_distance) {
  if (!obstacle_distance) return -1;
  const int steps = static_cast<int>(std::floor(*obstacle_distance / kLabelBin));
  return steps > kLabelDistances - 1 ? -1 : std::max(0, steps);
}

std::vector<std::optional<double>> forwardProbe(const NavMesh& navmesh, const AgentPose& agent, int angles) {
  std::vector<std::optional<double>> out(static_cast<size_t>(angles));
  for (int k = 0; k < angles; ++k) {
    const double yaw = agent.yaw - k * kTwoPi / angles;  // heading k, clockwise
    const Eigen::Vector3d step(kLabelBin * std::cos(yaw), kLabelBin * std::sin(yaw), 0.0);
    Eigen::Vector3d at = agent.p_WB;
    for (int i = 0; i < kProbeSteps; ++i) {
      const MoveResult move = navmesh.tryStep(at, at + step, /*allow_sliding=*/false);
      at = move.position;
      if (move.collided) {
        out[static_cast<size_t>(k)] = (at - agent.p_WB).head<2>().norm();
        break;
      }
    }
  }
  return out;
}

WaypointHeatmap buildHeatmap(const std::vector<PolarPoint>& waypoints,
                             const std::vector<std::optional<double>>& obstacle_distances) {
  if (obstacle_distances.size() != static_cast<size_t>(kLabelAngles)) {
    throw InvalidArgument("waypoint heatmap: " + std::to_string(obstacle_distances.size()) +
                          " forward-probe headings, expected " + std::to_string(kLabelAngles));
  }
  WaypointHeatmap out;
  const size_t cells = static_cast<size_t>(kLabelAngles * kLabelDistances);
  out.target.assign(cells, 0.0F);
  out.obstacle.assign(cells, 0);
  // The farthest waypoint of each heading bin (ETPNav keeps one per sector, the farther).
  std::vector<std::optional<PolarPoint>> per_bin(static_cast<size_t>(kLabelAngles));
  for (const PolarPoint& w : waypoints) {
    if (!std::isfinite(w.angle) || !std::isfinite(w.distance) || distanceIndex(w.distance) < 0) continue;
    auto& slot = per_bin[static_cast<size_t>(angleIndex(w.angle))];
    if (!slot || w.distance > slot->distance) slot = w;
  }
  const int ra = kernelRadius(kSigmaAngle);
  const int rd = kernelRadius(kSigmaDistance);
  cv::Mat onehot = cv::Mat::zeros(kLabelAngles, kLabelDistances, CV_64F);
  for (int a = 0; a < kLabelAngles; ++a) {
    const auto& w = per_bin[static_cast<size_t>(a)];
    if (!w) continue;
    out.used.push_back(*w);
    onehot.at<double>(a, distanceIndex(w->distance)) = 1.0;
  }
  for (int a = 0; a < kLabelAngles; ++a) {
    const int blocked_from = obstacleIndex(obstacle_distances[static_cast<size_t>(a)]);
    if (blocked_from < 0) continue;
    for (int d = blocked_from; d < kLabelDistances; ++d) out.obstacle[static_cast<size_t>(a * kLabelDistances + d)] = 1;
  }
  if (out.used.empty()) {
    out.dropped = "no waypoint between 0.25 and 3.25 m";
    return out;
  }
  // Headings wrap (scipy mode='wrap'); distances see zeros beyond both ends (ETPNav pads 10 zeros).
  cv::Mat wrapped, padded, smooth;
  cv::copyMakeBorder(onehot, wrapped, ra, ra, 0, 0, cv::BORDER_WRAP);
  cv::copyMakeBorder(wrapped, padded, 0, 0, rd, rd, cv::BORDER_CONSTANT, cv::Scalar(0.0));
  const cv::Mat ka = cv::getGaussianKernel(2 * ra + 1, kSigmaAngle, CV_64F);
  const cv::Mat kd = cv::getGaussianKernel(2 * rd + 1, kSigmaDistance, CV_64F);
  cv::sepFilter2D(padded, smooth, CV_64F, kd, ka, cv::Point(-1, -1), 0.0, cv::BORDER_CONSTANT);
  const cv::Mat core = smooth(cv::Rect(rd, ra, kLabelDistances, kLabelAngles));
  double max = 0.0;
  cv::minMaxLoc(core, nullptr, &max);
  float masked_max = 0.0F;
  for (int a = 0; a < kLabelAngles; ++a) {
    for (int d = 0; d < kLabelDistances; ++d) {
      const size_t i = static_cast<size_t>(a * kLabelDistances + d);
      const float v = out.obstacle[i] ? 0.0F : static_cast<float>(kLabelPeak * core.at<double>(a, d) / max);
      out.target[i] = v;
      masked_max = std::max(masked_max, v);
    }
  }
  if (masked_max < kLabelKeepFraction * kLabelPeak) out.dropped = "peak below 7.5 after masking";
  return out;
}

std::optional<SetDistance> setDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  if (a.empty() || b.empty()) return std::nullopt;
  const auto nearest = [](const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& set) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q : set) best = std::min(best, (p - q).head<2>().norm());
    return best;
  };
  double sum_ab = 0.0, sum_ba = 0.0, max_ab = 0.0, max_ba = 0.0;
  for (const auto& p : a) {
    const double d = nearest(p, b);
    sum_ab += d;
    max_ab = std::max(max_ab, d);
  }
  for (const auto& q : b) {
    const double d = nearest(q, a);
    sum_ba += d;
    max_ba = std::max(max_ba, d);
  }
  SetDistance out;
  out.chamfer = 0.5 * sum_ab / static_cast<double>(a.size()) + 0.5 * sum_ba / static_cast<double>(b.size());
  out.hausdorff = std::max(max_ab, max_ba);
  return out;
}

void writeNpy(const std::string& file, const std::vector<float>& data, const std::vector<size_t>& shape) {
  writeNpyOf(file, data, shape);
}

void writeNpy(const std::string& file, const std::vector<std::uint8_t>& data, const std::vector<size_t>& shape) {
  writeNpyOf(file, data, shape);
}

}  // namespace aonav::sim
