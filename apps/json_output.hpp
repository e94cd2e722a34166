// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/evaluation/json_output.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"

namespace aonav::apps {

// Points, paths, verdicts, repairs, the policy and answer text: evaluation's (its records and
// reports write them too).
using evaluation::dumpAnswer;
using evaluation::policyJson;
using evaluation::toJson;

/// Prints `answer` on stdout (dumpAnswer), then @throws InvalidArgument with `failure` when it is
/// not empty (a command that ran but must exit 2); returns 0.
int printAnswer(const nlohmann::json& answer, const std::string& failure = "");

nlohmann::json toJson(const control::ControlPlan& plan);
nlohmann::json toJson(const perception::InsertStats& stats);

}  // namespace aonav::apps
