// SPDX-License-Identifier: Apache-2.0
#include "json_output.hpp"

#include <iostream>
#include <string>

#include "aonav/common/errors.hpp"

namespace aonav::apps {

int printAnswer(const nlohmann::json& answer, const std::string& failure) {
  std::cout << dumpAnswer(answer) << "\n";
  if (!failure.empty()) throw InvalidArgument(failure);
  return 0;
}

nlohmann::json toJson(const control::ControlPlan& plan) {
  nlohmann::json names = nlohmann::json::array();
  nlohmann::json ids = nlohmann::json::array();
  for (const auto a : plan.actions) {
    names.push_back(control::toString(a));
    ids.push_back(static_cast<int>(a));
  }
  nlohmann::json out = {{"actions", names}, {"action_ids", ids}, {"truncated", plan.truncated},
                        {"end_distance_m", plan.end_distance}};
  if (!plan.poses.empty()) {
    const AgentPose& p = plan.poses.back();
    out["final_pose"] = {p.p_WB.x(), p.p_WB.y(), p.p_WB.z(), p.yaw};
  }
  return out;
}

nlohmann::json toJson(const perception::InsertStats& s) {
  return {{"pixels", s.depth.pixels},
          {"hits", s.depth.hits},
          {"beyond_max_range", s.depth.beyond_max_range},
          {"positive_infinity", s.depth.positive_infinity},
          {"zero", s.depth.zero},
          {"nan", s.depth.nan},
          {"negative", s.depth.negative},
          {"below_min_range", s.depth.below_min_range},
          {"out_of_map", s.depth.out_of_map},
          {"rays", s.rays},
          {"occupied_updates", s.occupied_updates},
          {"free_updates", s.free_updates},
          {"skipped_clamped", s.skipped_clamped},
          {"seconds", s.seconds}};
}

}  // namespace aonav::apps
