// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "aonav/common/frames.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::evaluation {

nlohmann::json toJson(const Eigen::Vector3d& p);
nlohmann::json toJson(const Path3& path);
nlohmann::json toJson(const planning::PathVerdict& verdict);
nlohmann::json toJson(const planning::RepairResult& result);
/// The policy a verdict holds under (unknown_policy, blind_region, floor check, robot, and a
/// sentence saying what "free" proves): part of every JSON answer that reports safety.
nlohmann::json policyJson(const planning::ValidatorParams& params);

/// `answer` as indented JSON text (stdout, summary.json). nlohmann writes NaN and infinities as
/// null, so a number the answer cannot state would be silently lost: @throws std::runtime_error
/// naming the field (e.g. "final_pose[3]") of the first non-finite number instead.
std::string dumpAnswer(const nlohmann::json& answer);

}  // namespace aonav::evaluation
