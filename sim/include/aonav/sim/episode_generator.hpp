// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {

struct EpisodeGenParams {
  int count = 10;               ///< episodes to generate, in [1, 100000]
  unsigned seed = 1;
  double min_geodesic = 4.0;    ///< (m), > 0
  double max_geodesic = 15.0;   ///< (m), >= min_geodesic; R2R-CE averages about 10 m
  double waypoint_spacing = 2.0;///< reference_path points at most this far apart (m), > 0
  double goal_radius = 3.0;     ///< success radius written to the goals (m), > 0 and finite; R2R-CE uses 3
  int max_attempts = 20000;     ///< sampling attempts before giving up, >= count

  /// @throws InvalidArgument naming the bad field ("episodes.<field>").
  void validate() const;
};

/// Samples start and goal on the scene's main floor with geodesic distance in range, the
/// shortest path (densified) as reference path, and an instruction written from the route.
/// @throws InvalidArgument when too few valid pairs are found within max_attempts.
std::vector<Episode> generateEpisodes(const Scene& scene, const EpisodeGenParams& params);

/// Habitat's discrete actions as VLN-CE configures them, for the ground truth of generated episodes.
struct FollowerParams {
  double forward_step = 0.25;            ///< MOVE_FORWARD (m), > 0
  double turn_angle = 15.0 * kPi / 180;  ///< TURN_LEFT / TURN_RIGHT (rad), in (0, pi/2]

  /// @throws InvalidArgument naming the bad field ("follower.<field>").
  void validate() const;
};

/// R2R-CE's ground truth of an episode: its reference path (from the start pose, each point in turn,
/// ending at the last) followed with Habitat's actions. Before each forward step the agent turns until
/// its heading is within half a turn of the next point; a point within one step counts as passed; the
/// agent stops at the last point when a step would not bring it closer (so it ends within
/// forward_step / (2 cos(turn_angle / 2)) of it, about 0.126 m). Locations: the start, then the position
/// after each forward step (one per MOVE_FORWARD, as in R2R-CE's files), z taken from the reference path
/// where it passes closest; actions: Habitat ids (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT)
/// ending in STOP. Replaying the actions from the start pose gives the locations exactly (in x and y).
/// Motion is planar and not checked against the mesh: the reference path is the navmesh's.
/// @throws InvalidArgument when params are invalid.
GroundTruth followReferencePath(const Episode& episode, const FollowerParams& params = {});

/// The episodes whose geodesic distance is shorter than twice their (first) goal's radius.
size_t countShortRoutes(const std::vector<Episode>& episodes);

/// "" when countShortRoutes is 0, else a warning naming how many routes are short for which radius.
std::string shortRoutesWarning(const std::vector<Episode>& episodes);

/// R2R-CE's name of a split's ground truth, beside it: DIR/NAME.json.gz -> DIR/NAME_gt.json.gz
/// (DIR/NAME.json -> DIR/NAME_gt.json; any other name gets "_gt.json.gz" appended).
std::string groundTruthFilename(const std::string& episodes_filename);

/// How a scene opened from `source` with `load` is loaded, as an episode file records it (issue 27):
/// builtin:K scenes are generated in metres, z up, whatever `load` says.
SceneFrame sceneFrameOf(const std::string& source, const MeshLoadParams& load);

/// Writes a generated split so that VLN-CE's loader takes it: every instruction's tokens from the
/// set's own `instruction_vocab` when it has one, else from a vocabulary built from the instructions
/// (then written as the set's instruction_vocab); the episodes to `filename`; and the ground truth of
/// followReferencePath for every episode to groundTruthFilename(filename). Returns that name.
/// @throws InvalidArgument when a file cannot be written or the set's vocabulary is malformed.
std::string writeGeneratedSplit(EpisodeSet& set, const std::string& filename);

/// Writes an instruction for a route: the labelled objects it passes, its turns and the rooms it
/// enters ("Walk past the sofa, turn left into the kitchen and stop by the fridge."), or generic
/// distances and turns when the scene has no labels.
std::string describeRoute(const Scene& scene, const Path3& route);

}  // namespace aonav::sim
