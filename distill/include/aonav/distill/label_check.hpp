// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::distill {

/// Other sampled locations whose views the label check adds (the nearest first, 1.3-3 m away).
inline constexpr std::size_t kAuditNeighbours = 6;
/// Rays of the label check's map are traced to this range at most (m).
inline constexpr double kAuditRange = 7.0;
/// Views from within this distance of a place already looked from are skipped (m).
inline constexpr double kAuditSpacing = 0.25;

/// The label-only check of the blind region (not part of `aonav run`'s policy). The run's validator
/// lets unobserved space through in the cameras' blind region around the agent's feet, so a label
/// it passes is not yet proven free there; a training target must be. One map is built from the
/// location's views (`start`), the four views rendered at every point after the first of every
/// usable label's path (the robot looking around where it would stand) and at up to
/// kAuditNeighbours of `locations` 1.3-3 m from `pose` (navigable poses whose views look at the
/// agent's feet from outside their blind region), rays to kAuditRange. Each usable candidate's path
/// (at least two points) must then pass the step's validator on that map with unknown space an
/// obstacle everywhere except in the cone from the camera to the robot's footprint at the agent
/// (floor check included).
///
/// Returns, per usable candidate id that fails, why ("not proven free in observed space (label
/// check): segment K STATUS at [x, y, z]"). Fails closed: an exception while rendering or
/// validating fails every usable candidate ("label check failed: ..."); nothing is thrown.
/// `scene` renders the views (sim params of `config`); `config.map` builds the map.
std::map<int, std::string> observedPathCheck(const sim::Scene& scene,
                                             const executive::AonavConfig& config,
                                             const Observation& start, const AgentPose& pose,
                                             const std::vector<AgentPose>& locations,
                                             const executive::StepProposal& step);

/// What a `safe` label (a training target in heatmaps_safe.npy) has passed, as the answers and the
/// export's index.json state it.
std::string labelGuarantee();

}  // namespace aonav::distill
