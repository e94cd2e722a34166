// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/json_output.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

namespace aonav::evaluation {

namespace {
// The name of the first non-finite number under `value` ("final_pose[3]"), if any.
std::optional<std::string> firstNonFinite(const nlohmann::json& value, const std::string& name) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) return name.empty() ? "(top level)" : name;
  if (value.is_array()) {
    for (size_t i = 0; i < value.size(); ++i) {
      if (auto found = firstNonFinite(value[i], name + "[" + std::to_string(i) + "]")) return found;
    }
  } else if (value.is_object()) {
    for (const auto& [key, item] : value.items()) {
      if (auto found = firstNonFinite(item, name.empty() ? key : name + "." + key)) return found;
    }
  }
  return std::nullopt;
}
}  // namespace

std::string dumpAnswer(const nlohmann::json& answer) {
  if (const auto bad = firstNonFinite(answer, "")) {
    throw std::runtime_error("the answer's field " + *bad +
                             " is not a finite number (JSON would print it as null); nothing printed");
  }
  return answer.dump(2);
}

nlohmann::json toJson(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

nlohmann::json toJson(const Path3& path) {
  nlohmann::json points = nlohmann::json::array();
  for (const auto& p : path) points.push_back(toJson(p));
  return points;
}

}  // namespace aonav::evaluation
