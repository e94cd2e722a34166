// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <nlohmann/json.hpp>

#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/evaluation/json_output.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::apps {

// Points, paths and answer text: evaluation's (its records write them too).
using evaluation::dumpAnswer;
using evaluation::toJson;

nlohmann::json toJson(const planning::PathVerdict& verdict);
nlohmann::json toJson(const planning::RepairResult& result);
/// The policy a verdict holds under (unknown_policy, blind_region, floor check, robot, and a
/// sentence saying what "free" proves): part of every JSON answer that reports safety.
nlohmann::json policyJson(const planning::ValidatorParams& params);
nlohmann::json toJson(const control::ControlPlan& plan);
nlohmann::json toJson(const perception::InsertStats& stats);

}  // namespace aonav::apps
