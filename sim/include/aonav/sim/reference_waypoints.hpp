// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// Label locations and the simulator's reference waypoints (issue 16): the analogue, on a navmesh,
/// of the Matterport3D navigation graph that ETPNav's waypoint predictor is trained against.

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {

/// Where to label.
struct LabelLocationParams {
  int count = 1000;          ///< locations (points x headings), in [1, 1000000]
  double min_spacing = 0.5;  ///< (m) horizontal distance between any two points, in [0, 10]
  int headings = 2;          ///< agent headings per point, evenly spaced from a random one, in [1, 12]
  std::uint64_t seed = 0;
  /// @throws InvalidArgument naming the option (--locations, --min-spacing, --headings).
  void validate() const;
};

/// `params.count` poses: points drawn uniformly over the area of the navmesh's main island
/// (Scene::randomNavigablePoint), kept only when at least min_spacing from every point kept so far
/// (rejection; 200 draws per point at most), each with `headings` yaws. The same for the same scene,
/// parameters and seed. The last point may carry fewer headings so that exactly `count` come back.
/// @throws InvalidArgument when the navmesh has no room for so many points at that spacing.
std::vector<AgentPose> sampleLabelLocations(const Scene& scene, const LabelLocationParams& params);

/// The reference waypoints of a pose, from the navmesh alone (no model, no map).
struct ReferenceWaypointParams {
  int headings = 120;          ///< probe directions (ETPNav's heading bins)
  double max_distance = 3.0;   ///< (m) probe length; farther space is "open"
  double min_distance = 1.0;   ///< (m) shorter free segments (corners, dead ends) give no waypoint
  int window = 5;              ///< bins (15 degrees): a waypoint is a free-length maximum over +-window
  int max_run = 30;            ///< bins (90 degrees): a longer run of maxima (open space) is split
  /// When set, each waypoint is pulled back along its heading in 0.05 m steps until the robot's
  /// straight sweep from the agent touches no mesh triangle (MeshCollisionOracle); one that gets
  /// under min_distance is left out. The navmesh is eroded by its agent radius only, so its
  /// boundary touches a robot of that radius.
  std::optional<OracleRobot> robot;
  double tolerance = 0.05;     ///< (m) lengths this close count as equal (a navmesh cell; Detour's ends vary)
};

/// Reachable points at the ends of straight free segments that open up: for each heading (clockwise
/// from the agent's, as ETPNav's bins), the straight navmesh move without sliding (NavMesh::tryStep)
/// of max_distance; its free length over the headings peaks where a doorway, a corridor or open floor
/// lets the agent go farthest. Each circular run of headings whose free length is the largest within
/// +-window bins (up to `tolerance`) (and at least min_distance) gives the waypoint at the run's middle heading (runs
/// longer than max_run are split into equal parts of at most max_run, one waypoint each), at the end
/// of that heading's free segment, moved onto the mesh surface (and pulled back, see `robot`). Like MP3D graph nodes they are
/// reachable in a straight line on the navmesh.
std::vector<Eigen::Vector3d> referenceWaypoints(const Scene& scene, const AgentPose& agent,
                                                const ReferenceWaypointParams& params = {});

/// The maxima runs referenceWaypoints uses, on a circular profile of free lengths: for each
/// waypoint, the heading index it is taken at. Exposed for tests.
std::vector<int> freeLengthPeaks(const std::vector<double>& free_length, const ReferenceWaypointParams& params);

}  // namespace aonav::sim
