// SPDX-License-Identifier: Apache-2.0
// Points and paths as JSON, as the records write them ([x, y, z] in W, m).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "aonav/common/frames.hpp"

namespace aonav::distill::internal {

inline nlohmann::json pointToJson(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

inline nlohmann::json pathToJson(const Path3& path) {
  nlohmann::json points = nlohmann::json::array();
  for (const Eigen::Vector3d& p : path) points.push_back(pointToJson(p));
  return points;
}

}  // namespace aonav::distill::internal
