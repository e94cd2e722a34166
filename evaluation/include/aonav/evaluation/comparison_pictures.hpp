// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <map>
#include <string>
#include <vector>

#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/perception/top_down_image.hpp"

namespace aonav::evaluation {

/// How one arm's trajectory is drawn: distinct colours (Okabe and Ito's colour-blind-safe set) and
/// line styles, widest first so that the thinner ones stay visible where the arms overlap.
perception::Overlay armTrajectoryStyle(const std::string& arm);

/// The map slice an outcome's picture shows: 0.1-1.5 m above the floor under its start (where the
/// robot stood, snapped to the navmesh), so the floor layer is left out.
perception::TopDownOptions sliceOf(const EpisodeOutcome& outcome);

/// The crop of one scene's pictures: the union of what was observed of the scene (each map's
/// occupied voxels in its slice, perception::occupiedExtent), the trajectories, reference paths,
/// starts and goal centres of `outcomes`, plus `margin` (m), moved outwards onto the maps' voxel
/// grid. A goal's success circle does not widen it: the circle is cut at the picture's edge.
/// Every picture of a scene shares it and one scale.
Eigen::AlignedBox2d sceneExtent(const std::vector<const EpisodeOutcome*>& outcomes, double margin);

/// The scale of a scene's pictures (px/m): its crop's longer side at most about 1200 px, within
/// [20, 100] px/m, and a whole number of pixels per voxel of `voxel_size` (m), so that every voxel
/// is drawn the same size (at a fractional scale voxels alternate between sizes, a moire).
double scenePixelsPerMetre(const Eigen::AlignedBox2d& extent, double voxel_size);

/// A picture's title: the episode, its scene by file name only (no folder) and its instruction,
/// and what the map shows (`map_arm`'s OctoMap; the obstacle gaps pictureOptions fills drawn dark,
/// free space outside its free bounds grey).
std::string episodeTitle(const sim::Episode& episode, const std::string& map_arm);

/// True when no position of `trajectory` lies farther than 5 cm (in x and y) from its first: the
/// robot never left the start (its trajectory would not show).
bool didNotMove(const sim::Trajectory& trajectory);

/// What an episode's picture draws, in drawing order: the reference path; each arm's trajectory
/// (`order`: widest first); its navmesh collisions (X), mesh contacts (a diamond where each
/// executed FORWARD that touched the mesh ended, not the touching point), its end (an
/// octagon where it called STOP, else a square) and, when it did not move, a ring around the start
/// (rings and glyphs sized by the arm's width, so that arms ending together stay apart); the start;
/// each goal and its success circle. Legend entries explain each glyph present. `outcomes` holds
/// the episode's outcome per arm (arms without one are skipped); `extent` is the picture's crop
/// (a goal circle reaching past it says so in the legend).
std::vector<perception::Overlay> episodeOverlays(const sim::Episode& episode, const std::vector<std::string>& order,
                                                 const std::map<std::string, const EpisodeOutcome*>& outcomes,
                                                 const Eigen::AlignedBox2d& extent);

/// The options of an episode's picture drawn on `map_outcome`'s map (the `map_arm` arm's): its
/// slice (sliceOf), episodeTitle, the scene's crop `extent` at scenePixelsPerMetre, free space
/// kept inside the map's occupied extent (the scene's bounds as observed: beyond the outermost
/// surface seen, free voxels are rays that left through a window or a gap in the scan) and
/// obstacle holes of up to two voxels filled (the moire of the ray grid on furniture).
perception::TopDownOptions pictureOptions(const EpisodeOutcome& map_outcome, const std::string& map_arm,
                                          const Eigen::AlignedBox2d& extent);

/// Writes `folder`/episode_ID.png and .svg for every episode of `outcomes` (episodeOverlays on the
/// last arm's final map with pictureOptions, one crop and scale per scene), and episode_ID_ARM_first_choice.png (the PathAgent's first
/// chosen view, the choice marked). Returns the files written.
/// @throws InvalidArgument naming a file that cannot be written.
std::vector<std::string> writeComparePictures(const std::vector<std::string>& arms,
                                              const std::map<std::string, std::vector<EpisodeOutcome>>& outcomes,
                                              const std::string& folder);

}  // namespace aonav::evaluation
