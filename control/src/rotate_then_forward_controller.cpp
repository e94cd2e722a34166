// SPDX-License-Identifier: Apache-2.0
#include "aonav/control/rotate_then_forward_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "aonav/common/enum_names.hpp"
#include "aonav/common/errors.hpp"

namespace aonav::control {

namespace {
constexpr EnumName<ControllerMode> kModeNames[] = {{ControllerMode::kEtpnavCompatible, "etpnav"},
                                                   {ControllerMode::kReachedPose, "reached_pose"}};
}  // namespace

ControllerMode parseControllerMode(const std::string& name) {
  return parseName(kModeNames, name, "control.mode", "expected etpnav or reached_pose");
}

const char* toString(ControllerMode mode) { return nameOf(kModeNames, mode); }

void ControllerParams::validate() const {
  requireParam(std::isfinite(forward_step) && forward_step > 0.0 && forward_step <= 5.0,
               "control.forward_step", forward_step, "must be in (0, 5] m");
  requireParam(std::isfinite(turn_angle) && turn_angle > 0.0 && turn_angle <= kPi / 2,
               "control.turn_angle", turn_angle, "must be in (0, pi/2] rad");
  requireParam(std::isfinite(goal_tolerance) && goal_tolerance > 0.0 && goal_tolerance <= 5.0,
               "control.goal_tolerance", goal_tolerance, "must be in (0, 5] m");
  requireParam(max_forward_run >= 1 && max_forward_run <= 1000, "control.max_forward_run",
               max_forward_run, "must be in [1, 1000]");
  requireParam(max_actions >= 1 && max_actions <= 100000, "control.max_actions", max_actions,
               "must be in [1, 100000]");
}

AgentPose applyAction(const AgentPose& pose, Action action, const ControllerParams& params) {
  AgentPose next = pose;
  switch (action) {
    case Action::kForward:
      next.p_WB += params.forward_step * Eigen::Vector3d(std::cos(pose.yaw), std::sin(pose.yaw), 0);
      break;
    case Action::kTurnLeft: next.yaw = wrapToPi(pose.yaw + params.turn_angle); break;
    case Action::kTurnRight: next.yaw = wrapToPi(pose.yaw - params.turn_angle); break;
    case Action::kStop: break;
  }
  return next;
}

RotateThenForwardController::RotateThenForwardController(const ControllerParams& params)
    : params_(params) {
  params_.validate();
}

namespace {

// True when every coordinate is finite and within kMaxControlCoordinate: beyond it, steps of a
// quarter metre are lost in rounding and step counts overflow, so the plan would be a silent 0.
bool plannable(const Eigen::Vector3d& p) {
  return p.allFinite() && p.cwiseAbs().maxCoeff() <= kMaxControlCoordinate;
}

std::string describe(const Eigen::Vector3d& p) {
  std::ostringstream out;
  out << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return out.str();
}

}  // namespace

ControlPlan RotateThenForwardController::plan(const Path3& path, const AgentPose& start) const {
  if (path.empty()) throw InvalidArgument("path: no points");
  for (size_t i = 0; i < path.size(); ++i) {
    if (!plannable(path[i])) {
      throwInvalid("path[" + std::to_string(i) + "]", describe(path[i]),
                   "coordinates must be finite and within +-1e6 m (kMaxControlCoordinate)");
    }
  }
  if (!plannable(start.p_WB)) {
    throwInvalid("start pose", describe(start.p_WB),
                 "coordinates must be finite and within +-1e6 m (kMaxControlCoordinate)");
  }
  requireParam(std::isfinite(start.yaw), "start pose yaw", start.yaw, "must be finite");
  ControlPlan plan = params_.mode == ControllerMode::kEtpnavCompatible
                         ? planEtpnav(path, start)
                         : planReachedPose(path, start);
  if (params_.stop_at_end && !plan.truncated) {
    plan.actions.push_back(Action::kStop);
    plan.poses.push_back(plan.poses.empty() ? start : plan.poses.back());
  }
  const AgentPose& end = plan.poses.empty() ? start : plan.poses.back();
  plan.end_distance = (path.back() - end.p_WB).head<2>().norm();
  return plan;
}

namespace {

// Appends actions while respecting the cap; returns false once the cap is hit.
struct Emitter {
  const ControllerParams& params;
  ControlPlan& plan;
  AgentPose pose;

  bool emit(Action a, int count) {
    for (int i = 0; i < count; ++i) {
      if (static_cast<int>(plan.actions.size()) >= params.max_actions) {
        plan.truncated = true;
        return false;
      }
      pose = applyAction(pose, a, params);
      plan.actions.push_back(a);
      plan.poses.push_back(pose);
    }
    return true;
  }
  bool turn(int steps) { return emit(steps >= 0 ? Action::kTurnLeft : Action::kTurnRight, std::abs(steps)); }
};

// Runs (a turn plus forward steps) spent on one target before the plan gives up on it.
constexpr int kMaxRunsPerTarget = 1000;

// Turn steps (positive = left) that bring `yaw` closest to `heading`.
int turnSteps(double yaw, double heading, double turn_angle) {
  return static_cast<int>(std::lround(wrapToPi(heading - yaw) / turn_angle));
}

}  // namespace

ControlPlan RotateThenForwardController::planEtpnav(const Path3& path,
                                                    const AgentPose& start) const {
  ControlPlan plan;
  Emitter out{params_, plan, start};
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d d = (path[i + 1] - path[i]).head<2>();
    const double distance = d.norm();
    if (distance < 1e-9) continue;
    // Their rule: the turn wrapped to [0, 2pi), rounded; above pi it becomes a right turn.
    double turn = std::fmod(std::atan2(d.y(), d.x()) - out.pose.yaw, 2.0 * kPi);
    if (turn < 0.0) turn += 2.0 * kPi;
    const int steps = static_cast<int>(std::lround(turn / params_.turn_angle));
    const int full = static_cast<int>(std::lround(2.0 * kPi / params_.turn_angle));
    if (turn > kPi) {
      if (!out.turn(-(full - steps))) break;
    } else if (!out.turn(steps)) {
      break;
    }
    // At most max_actions steps are ever emitted: clamp before converting to int.
    const double forward = std::min(std::floor(distance / params_.forward_step),
                                    static_cast<double>(params_.max_actions) + 1.0);
    if (!out.emit(Action::kForward, static_cast<int>(forward))) {
      break;
    }
  }
  return plan;
}

ControlPlan RotateThenForwardController::planReachedPose(const Path3& path,
                                                         const AgentPose& start) const {
  ControlPlan plan;
  Emitter out{params_, plan, start};
  const double step = params_.forward_step;
  const double angle = params_.turn_angle;
  const int headings = static_cast<int>(std::lround(2.0 * kPi / angle));
  auto distanceAfter = [&](const AgentPose& p, int turn, int forward, const Eigen::Vector2d& goal) {
    const double yaw = p.yaw + turn * angle;
    const Eigen::Vector2d q =
        p.p_WB.head<2>() + forward * step * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    return (goal - q).norm();
  };
  for (size_t target = 1; target < path.size(); ++target) {
    const Eigen::Vector2d goal = path[target].head<2>();
    const bool last = target + 1 == path.size();
    const double tolerance = last ? params_.goal_tolerance : 0.5 * step;
    int iteration = 0;
    for (; iteration < kMaxRunsPerTarget && !plan.truncated; ++iteration) {
      const double d = (goal - out.pose.p_WB.head<2>()).norm();
      if (d <= tolerance) break;
      // One run: the best turn plus up to max_forward_run steps, scored by the distance left.
      const int aim = turnSteps(out.pose.yaw, std::atan2(goal.y() - out.pose.p_WB.y(),
                                                         goal.x() - out.pose.p_WB.x()),
                                angle);
      const int max_run = static_cast<int>(
          std::min(static_cast<double>(params_.max_forward_run), std::ceil(d / step) + 1.0));
      int best_turn = 0, best_forward = 0;
      double best = d;
      for (int t = aim - 1; t <= aim + 1; ++t) {
        for (int k = 1; k <= max_run; ++k) {
          const double left = distanceAfter(out.pose, t, k, goal);
          if (left < best - 1e-9) {
            best = left;
            best_turn = t;
            best_forward = k;
          }
        }
      }
      if (best_forward > 0 && (best <= tolerance || best < d - 0.25 * step || !last)) {
        if (!out.turn(best_turn) || !out.emit(Action::kForward, best_forward)) break;
        continue;
      }
      if (!last) break;
      // Close to the goal but a single run overshoots: try two single steps at two headings.
      int t1_best = 0, t2_best = 0;
      double two_best = d;
      for (int t1 = -headings / 2; t1 < headings / 2; ++t1) {
        const AgentPose mid = applyAction({out.pose.p_WB, out.pose.yaw + t1 * angle},
                                          Action::kForward, params_);
        for (int t2 = -headings / 2; t2 < headings / 2; ++t2) {
          const double left = distanceAfter(mid, t2, 1, goal);
          if (left < two_best - 1e-9) {
            two_best = left;
            t1_best = t1;
            t2_best = t2;
          }
        }
      }
      if (two_best >= d - 1e-9) break;
      if (!out.turn(t1_best) || !out.emit(Action::kForward, 1) || !out.turn(t2_best) ||
          !out.emit(Action::kForward, 1)) {
        break;
      }
    }
    // Runs left over for this target: the plan stops short of the path, and says so.
    if (iteration == kMaxRunsPerTarget && (goal - out.pose.p_WB.head<2>()).norm() > tolerance) {
      plan.truncated = true;
    }
    if (plan.truncated) break;
  }
  return plan;
}

}  // namespace aonav::control
