// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <nlohmann/json.hpp>

#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::apps {

nlohmann::json toJson(const Eigen::Vector3d& p);
nlohmann::json toJson(const Path3& path);
nlohmann::json toJson(const planning::PathVerdict& verdict);
nlohmann::json toJson(const planning::RepairResult& result);
/// The policy a verdict holds under (unknown_policy, blind_region, floor check, robot, and a
/// sentence saying what "free" proves): part of every JSON answer that reports safety.
nlohmann::json policyJson(const planning::ValidatorParams& params);
nlohmann::json toJson(const control::ControlPlan& plan);
nlohmann::json toJson(const perception::InsertStats& stats);

/// `answer` as indented JSON text for stdout. nlohmann writes NaN and infinities as null, so a
/// number the answer cannot state would be silently lost: @throws std::runtime_error naming the
/// field (e.g. "final_pose[3]") of the first non-finite number instead.
std::string dumpAnswer(const nlohmann::json& answer);

}  // namespace aonav::apps
