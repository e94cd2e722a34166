// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/execution_guard.hpp"

#include <algorithm>
#include <cmath>

#include "aonav/common/errors.hpp"

namespace aonav::planning {

void GuardParams::validate() const {
  requireParam(std::isfinite(forward_step) && forward_step > 0.0 && forward_step <= 5.0, "guard.forward_step",
               forward_step, "must be in (0, 5] m");
  requireParam(std::isfinite(turn_angle) && turn_angle > 0.0 && turn_angle <= kPi / 2, "guard.turn_angle",
               turn_angle, "must be in (0, pi/2] rad");
  requireParam(std::isfinite(padding) && padding >= 0.0 && padding <= 0.5, "guard.padding", padding,
               "must be in [0, 0.5] m");
}

ExecutionGuard::ExecutionGuard(const PathValidator& validator, const GuardParams& params)
    : params_(params), validator_(validator) {
  params_.validate();
  if (params_.padding > 0.0) {
    ValidatorParams p = validator.params();
    p.robot.padding = std::min(1.0, p.robot.padding + params_.padding);
    padded_ = validator.withParams(p);
  }
}

ExecutionGuard::~ExecutionGuard() = default;

GuardedAction ExecutionGuard::check(const AgentPose& from, Action action) const {
  const PathValidator& v = padded_ ? *padded_ : validator_;
  GuardedAction g;
  g.action = action;
  g.from = from;
  g.to = from;
  try {
    switch (action) {
      case Action::kStop:
        g.status = SegmentStatus::kFree;
        break;
      case Action::kTurnLeft:
      case Action::kTurnRight:
        g.to.yaw = wrapToPi(from.yaw + (action == Action::kTurnLeft ? 1.0 : -1.0) * params_.turn_angle);
        {
          // The robot standing where it is (its cylinder turning about its axis sweeps nothing new).
          const SegmentVerdict s = v.checkSegment(from.p_WB, from.p_WB);
          g.status = s.status;
          if (!g.proven()) g.first_hit = from.p_WB;
        }
        break;
      case Action::kForward: {
        Eigen::Vector3d next =
            from.p_WB + params_.forward_step * Eigen::Vector3d(std::cos(from.yaw), std::sin(from.yaw), 0.0);
        // The step keeps the robot's height unless the observed floor under the new pose says
        // otherwise (a ramp, a step): then it stands on that floor, as near its height as it can be.
        if (const auto floor = v.floorHeight(next)) next.z() = *floor;
        g.to.p_WB = next;
        const SegmentVerdict s = v.checkSegment(from.p_WB, next);
        g.status = s.status;
        g.first_hit = s.first_hit;
        break;
      }
    }
  } catch (const InvalidArgument&) {
    // A pose the map cannot judge (non-finite, far outside it) is not proven.
    g.status = SegmentStatus::kUnknown;
    g.first_hit.reset();
  }
  return g;
}

GuardResult ExecutionGuard::guard(const AgentPose& start, const std::vector<Action>& actions) const {
  GuardResult result;
  AgentPose pose = start;
  const double max_deviation = validator_.params().max_floor_deviation;
  for (size_t i = 0; i < actions.size(); ++i) {
    GuardedAction g = check(pose, actions[i]);
    // As for a path's points: a pose further above or below the start's floor is unsupported.
    if (g.proven() && std::fabs(g.to.p_WB.z() - start.p_WB.z()) > max_deviation) {
      g.status = SegmentStatus::kUnsupported;
      g.first_hit = g.to.p_WB;
    }
    ++result.checked;
    if (!g.proven()) {
      result.stop = g;
      result.stop_index = i;
      break;
    }
    pose = g.to;
    result.actions.push_back(actions[i]);
    result.poses.push_back(pose);
  }
  return result;
}

}  // namespace aonav::planning
