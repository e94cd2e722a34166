// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// Waypoint labels in the form ETPNav's waypoint predictor trains on (issue 16): a heatmap over
/// 120 headings x 12 distance bins per location, built as ETPNav's data preparation builds it from
/// the MP3D navigation graph (gen_training_data: one-hot cell per neighbour, a Gaussian of sigma
/// (1, 2) cells, wrapped over the headings, peak-normalised to 10, zeroed from the forward probe's
/// first blocked bin on), plus the waypoint metrics of ETPNav's evaluation (Chamfer, Hausdorff).
///
/// Polar convention (ETPNav's heading index): the angle of a waypoint is measured clockwise (to the
/// agent's right) from the agent's heading, in [0, 2 pi); the distance is horizontal (m).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"
#include "aonav/sim/nav_mesh.hpp"

namespace aonav::sim {

inline constexpr int kLabelAngles = 120;      ///< 3 degree heading bins
inline constexpr int kLabelDistances = 12;    ///< 0.25 m distance bins
inline constexpr double kLabelBin = 0.25;     ///< (m)
inline constexpr float kLabelPeak = 10.0F;    ///< ETPNav's gau_peak
/// A location is dropped when its masked heatmap peaks below this fraction of kLabelPeak (ETPNav).
inline constexpr double kLabelKeepFraction = 0.75;

/// A waypoint relative to the agent: angle clockwise from its heading in [0, 2 pi), horizontal
/// distance (m).
struct PolarPoint {
  double angle = 0.0;
  double distance = 0.0;
};

/// `p` relative to `agent` (only x, y are used). @throws InvalidArgument for a non-finite input.
PolarPoint toPolar(const AgentPose& agent, const Eigen::Vector3d& p);
/// The world point at `q` from `agent`, at height `z`.
Eigen::Vector3d fromPolar(const AgentPose& agent, const PolarPoint& q, double z);

/// ETPNav's heading bin of `angle` (rad): the nearest of `angles` bins, so bin 0 covers
/// [-half a bin, +half a bin) and the last half bin wraps to 0.
int angleIndex(double angle, int angles = kLabelAngles);
/// ETPNav's distance bin (get_distanceIndex12): floor(d / 0.25) - 1 for d in [0.25, 3.25), so bin
/// j covers [0.25 (j + 1), 0.25 (j + 2)); -1 (no bin) for nearer or farther waypoints.
int distanceIndex(double distance);
/// ETPNav's obstacle bin (get_obstacle_distanceIndex12): floor(d / 0.25) for the distance the
/// forward probe travelled before its collision; -1 (nothing blocked) when it is over 11 or the
/// probe never collided (nullopt).
int obstacleIndex(const std::optional<double>& obstacle_distance);

/// The forward probe of ETPNav's get_obstacle_info for each of `angles` headings (clockwise from the
/// agent's heading): 12 straight moves of 0.25 m along the navmesh without sliding; the horizontal
/// distance travelled when a move collided (Habitat's rule, NavMesh::tryStep), nullopt when all 12
/// went through.
std::vector<std::optional<double>> forwardProbe(const NavMesh& navmesh, const AgentPose& agent,
                                                int angles = kLabelAngles);

/// A location's training target.
struct WaypointHeatmap {
  std::vector<float> target;           ///< kLabelAngles x kLabelDistances, row-major (heading major)
  std::vector<std::uint8_t> obstacle;  ///< same shape, 1 where the forward probe is blocked
  std::vector<PolarPoint> used;        ///< the waypoints in the map: the farthest one per heading bin
  std::string dropped;                 ///< why ETPNav would leave the location out ("" = kept)
  float at(int angle, int distance) const { return target[static_cast<size_t>(angle * kLabelDistances + distance)]; }
};

/// The heatmap of `waypoints` (polar, from the agent) with the forward probe's `obstacle_distances`
/// (kLabelAngles entries, as forwardProbe returns): a one-hot cell per waypoint whose distance has a
/// bin (the farthest waypoint of a heading bin only), smoothed by a sampled Gaussian of sigma 1 bin
/// over headings (wrapping) and 2 bins over distances (zero beyond the ends), truncated at 4 sigma
/// (scipy's gaussian_filter, here OpenCV's kernel), divided by its maximum and scaled to 10; then
/// every cell from the heading's obstacleIndex on is zeroed. Dropped ("no waypoint between 0.25 and
/// 3.25 m", "peak below 7.5 after masking") as ETPNav drops such locations; the maps are still
/// filled. @throws InvalidArgument when `obstacle_distances` has not kLabelAngles entries.
WaypointHeatmap buildHeatmap(const std::vector<PolarPoint>& waypoints,
                             const std::vector<std::optional<double>>& obstacle_distances);

/// ETPNav's waypoint metrics between two point sets (horizontal distances, m).
struct SetDistance {
  double chamfer = 0.0;    ///< 1/2 mean over a of the nearest b + 1/2 mean over b of the nearest a
  double hausdorff = 0.0;  ///< the larger of the two largest nearest distances
};
/// nullopt when either set is empty (the distances are undefined).
std::optional<SetDistance> setDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b);

/// Writes a NumPy .npy file through xtensor (xt::dump_npy): little-endian float32 or uint8
/// arrays of the given shape (C order). @throws InvalidArgument naming the file when the size does
/// not match the shape or the file cannot be written.
void writeNpy(const std::string& file, const std::vector<float>& data, const std::vector<size_t>& shape);
void writeNpy(const std::string& file, const std::vector<std::uint8_t>& data, const std::vector<size_t>& shape);

}  // namespace aonav::sim
