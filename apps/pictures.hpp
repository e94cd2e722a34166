// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <map>
#include <string>
#include <vector>

#include "aonav/executive/navigation.hpp"
#include "aonav/perception/top_down_image.hpp"

namespace aonav::apps {

/// How one arm's trajectory is drawn: distinct colours (Okabe and Ito's colour-blind-safe set) and
/// line styles, widest first so that the thinner ones stay visible where the arms overlap.
perception::Overlay armTrajectoryStyle(const std::string& arm);

/// The crop of one scene's pictures: the union of the trajectories, reference paths, starts and
/// goal circles of `outcomes`, plus `margin` (m). Every picture of a scene shares it and one scale.
Eigen::AlignedBox2d sceneExtent(const std::vector<const executive::EpisodeOutcome*>& outcomes, double margin);

/// The scale of a scene's pictures (px/m): its crop's longer side at about 1200 px, within [20, 100].
double scenePixelsPerMetre(const Eigen::AlignedBox2d& extent);

/// Writes `folder`/episode_ID.png and .svg for every episode of `outcomes` (each arm's trajectory
/// and collisions, the reference path, start, goal and goal radius, on the last arm's final map
/// drawn without its floor layer, one crop and scale per scene, a legend and the full instruction),
/// and episode_ID_ARM_first_choice.png (the PathAgent's first chosen view, the choice marked).
/// Returns the files written. @throws InvalidArgument naming a file that cannot be written.
std::vector<std::string> writeComparePictures(const std::vector<std::string>& arms,
                                              const std::map<std::string, std::vector<executive::EpisodeOutcome>>& outcomes,
                                              const std::string& folder);

}  // namespace aonav::apps
