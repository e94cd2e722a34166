// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::distill {

/// Labels location `index` of `poses` (waypoint distillation, issue 16): renders its four views,
/// builds its map, runs one proposal step (safety.mode of `config`; the PathAgent's choice is not
/// used), runs the label check (observedPathCheck) against the other poses, takes the navmesh's
/// reference waypoints (pulled back until the robot's straight move is collision-free) and returns
/// the location's record (locationRecord) with "scene_id" and how the scene was loaded ("scale",
/// "up"). `source` is what the records name as the scene, `scene_id` what sim.up auto is decided
/// by.
///
/// The offline proposer (llm.low.provider heuristic) is seeded per location (proposer seed +
/// index, a fresh proposer each time), so a location's labels do not depend on which run, resume or
/// shard labels it; otherwise `parts.low` answers (a model's answers are kept by its cassette).
/// @throws what the proposal step throws (the label check itself fails closed and never throws).
nlohmann::json labelLocation(const sim::Scene& scene, const std::string& source,
                             const std::string& scene_id, const std::vector<AgentPose>& poses,
                             std::size_t index, const executive::AonavConfig& config,
                             const executive::Components& parts, const std::string& instruction);

}  // namespace aonav::distill
