// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/common/trajectory.hpp"
#include "aonav/sim/episode.hpp"

namespace aonav::sim {

/// What the agent did in one episode (common's: the runtime records it too).
using aonav::Trajectory;

/// VLN-CE's episode metrics (Krantz et al. 2020; Ilharco et al. 2019 for nDTW/SDTW).
struct EpisodeMetrics {
  double navigation_error = 0;  ///< NE: geodesic distance final position -> goal (m)
  /// SR as VLN-CE's online evaluation: STOP called and NE < goal radius (3 m).
  double success = 0;
  /// SR as the offline scripts compute it: NE <= radius, without the STOP check.
  double success_without_stop = 0;
  double oracle_success = 0;    ///< OSR: NE < radius at any step
  double spl = 0;               ///< success * l / max(l, p); l geodesic start->goal, p path length
  /// exp(-DTW(P, R) / (|R| * 3.0)), 3D Euclidean; repeats dropped from P only, R as given (VLN-CE)
  double ndtw = 0;
  double sdtw = 0;              ///< success * nDTW
  double path_length = 0;       ///< sum of Euclidean steps (m)
  double collisions = 0;        ///< count (a mean over episodes when averaged)
  double collision_rate = 0;    ///< collisions per distinct position (ETPNav / AO-Planner)
  double steps = 0;             ///< low-level actions (a mean when averaged)
};

/// Geodesic distance function (e.g. NavMesh::geodesicDistance); +inf when unreachable.
using GeodesicFn = std::function<double(const Eigen::Vector3d&, const Eigen::Vector3d&)>;

/// Consecutive duplicate positions removed (as nDTW requires).
Path3 dropRepeats(const Path3& positions);
/// Dynamic time warping cost with 3D Euclidean point distance.
double dtw(const Path3& a, const Path3& b);

/// Metrics of one episode. `reference` is the path nDTW compares against (the ground-truth
/// `locations` when available, else the episode's reference_path).
EpisodeMetrics computeMetrics(const Episode& episode, const Trajectory& trajectory,
                              const Path3& reference, const GeodesicFn& geodesic,
                              double success_distance = 3.0);

/// Straight-line distance (m): the distance of scene-free metrics (no mesh, no geodesic).
double euclideanDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// The metrics of an episode that has no prediction, scored as a failure as the VLN-CE
/// leaderboard does: SR, SR without STOP, OSR, SPL, nDTW and SDTW 0; NE the distance from the
/// start to the goal (`start_to_goal`, m: the error of an agent that never left; 0 would reward a
/// missing episode); path length, steps and collisions 0 (nothing was done).
EpisodeMetrics missingPredictionMetrics(double start_to_goal);

/// VLN-CE's step limit (habitat ENVIRONMENT.MAX_EPISODE_STEPS = 500): the episode is over after
/// `max_steps` actions. A longer trajectory is cut to its first `max_steps` actions (positions
/// 0..max_steps), its STOP, which came later, is dropped (SR 0), and its collisions are those of
/// the kept actions (from collision_steps). Shorter trajectories are returned unchanged.
/// @throws InvalidArgument when max_steps < 1.
Trajectory capSteps(const Trajectory& trajectory, int max_steps);

/// True when `scene` (a --scene argument: a mesh path or builtin:K) is the scene of `scene_id`:
/// builtin ids equal, or the mesh's file name equal to the scene_id's ("x/abc.glb" for
/// "mp3d/abc/abc.glb"), the rule `run` uses.
bool sceneMatches(const std::string& scene_id, const std::string& scene);
/// @throws InvalidArgument naming the episode, its scene_id and `scene` when they do not match.
void requireSceneMatches(const Episode& episode, const std::string& scene);

/// Means over episodes.
EpisodeMetrics averageMetrics(const std::vector<EpisodeMetrics>& all);

/// Largest predictions file readPredictions reads (bytes): 256 MiB, some 15 times R2R-CE val_unseen
/// at 100 steps per episode.
inline constexpr std::uint64_t kMaxPredictionsBytes = 256ull << 20;

/// Parses VLN-CE predictions {episode_id: [{"position": [x, y, z], "heading": h, "stop": bool,
/// "collided": bool}, ...]} (Habitat frame, y up; converted to W). Every episode needs at least
/// one step; "position" is required, three finite numbers; "heading" (rad), "stop" and "collided"
/// are optional but must have their types when given; other keys are ignored. steps = steps - 1
/// (the first step is the start pose). "collided" is habitat's previous_step_collided after that
/// step's action: collisions counts the steps where it is true (habitat's Collisions measure).
/// An episode id given twice, or a key repeated in one step, is refused (JSON would keep the last).
/// @throws InvalidArgument naming `source`, the episode, the step, the field and the value.
std::map<std::string, Trajectory> parsePredictions(const std::string& text, const std::string& source);

/// Reads a predictions file (at most kMaxPredictionsBytes). @throws InvalidArgument naming it.
std::map<std::string, Trajectory> readPredictions(const std::string& filename);

}  // namespace aonav::sim
