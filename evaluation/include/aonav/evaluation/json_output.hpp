// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "aonav/common/frames.hpp"

namespace aonav::evaluation {

nlohmann::json toJson(const Eigen::Vector3d& p);
nlohmann::json toJson(const Path3& path);

/// `answer` as indented JSON text (stdout, summary.json). nlohmann writes NaN and infinities as
/// null, so a number the answer cannot state would be silently lost: @throws std::runtime_error
/// naming the field (e.g. "final_pose[3]") of the first non-finite number instead.
std::string dumpAnswer(const nlohmann::json& answer);

}  // namespace aonav::evaluation
