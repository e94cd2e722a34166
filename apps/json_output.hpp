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

}  // namespace aonav::apps
