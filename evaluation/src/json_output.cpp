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

nlohmann::json toJson(const planning::PathVerdict& verdict) {
  nlohmann::json segments = nlohmann::json::array();
  for (const auto& s : verdict.segments) {
    segments.push_back({{"index", s.index},
                        {"status", planning::toString(s.status)},
                        {"first_hit", s.first_hit ? toJson(*s.first_hit) : nlohmann::json()}});
  }
  const auto first = verdict.firstBlocked();
  return {{"collision_free", verdict.collision_free},
          {"segments", segments},
          {"first_blocked_segment", first ? nlohmann::json(*first) : nlohmann::json()},
          {"check_ms", verdict.check_seconds * 1e3}};
}

nlohmann::json policyJson(const planning::ValidatorParams& p) {
  nlohmann::json blind = nullptr;
  nlohmann::json viewpoint = nullptr;
  if (p.viewpoint) {
    viewpoint = {{"foot", toJson(p.viewpoint->foot)},
                 {"yaw", p.viewpoint->yaw ? nlohmann::json(*p.viewpoint->yaw) : nlohmann::json()},
                 {"source", "given"}};
  }
  const planning::UnknownSpace effective = planning::effectiveUnknown(p);
  if (effective == planning::UnknownSpace::kBlindRegion) {
    blind = {{"camera_height_m", p.camera_height},
             {"camera_vfov_deg", p.camera_vfov_deg},
             {"camera_steepest_deg", p.camera_steepest_deg ? nlohmann::json(*p.camera_steepest_deg) : nlohmann::json()},
             {"shape", p.viewpoint->yaw ? "four views' pyramid" : "inscribed cone (heading unknown)"},
             {"scope", p.blind_scope == planning::BlindScope::kOwnColumn ? "own column" : "region"}};
  }
  nlohmann::json out = {{"unknown_policy", planning::toString(effective)},
                        {"requested_unknown_policy", planning::toString(p.unknown)},
                        {"viewpoint", viewpoint},
                        {"blind_region", blind},
                        {"floor_check", p.floor_check},
                        {"floor_band_m", p.floor_band},
                        {"support_rule", planning::describeSupportRule(p)},
                        {"robot", {{"radius", p.robot.radius}, {"height", p.robot.height},
                                   {"ground_clearance", p.robot.ground_clearance}, {"padding", p.robot.padding}}},
                        {"proven", planning::describePolicy(p)}};
  if (effective != p.unknown) {
    out["policy_note"] = "blind_region needs the cameras' viewpoint (--viewpoint \"x y z yaw\"); without it unknown "
                         "space is an obstacle everywhere, as under occupied";
  }
  return out;
}

nlohmann::json toJson(const planning::RepairResult& r) {
  nlohmann::json spans = nlohmann::json::array();
  for (const auto& s : r.spans) {
    spans.push_back({{"first_segment", s.first_segment},
                     {"last_segment", s.last_segment},
                     {"solved", s.solved},
                     {"goal_moved", s.goal_moved},
                     {"time_capped", s.time_capped},
                     {"approached", s.approached},
                     {"approach_gain_m", s.approach_gain_m},
                     {"planning_ms", s.planning_ms},
                     {"added_length_m", s.added_length_m}});
  }
  nlohmann::json out = {{"status", planning::toString(r.status)},
                        {"points", toJson(r.points)},
                        {"repaired_segments", r.repaired_segments},
                        {"added_length_m", r.added_length_m},
                        {"planning_ms", r.planning_ms},
                        {"spans", spans},
                        {"output_verdict", toJson(r.verdict)}};
  if (r.status == planning::RepairStatus::kFailed) {
    out["failure_outcome"] = r.failure_outcome;
    out["message"] = r.message;
  }
  return out;
}

}  // namespace aonav::evaluation
