// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/common/action.hpp"
#include "aonav/common/frames.hpp"

namespace aonav::control {

using aonav::Action;
using aonav::toString;

enum class ControllerMode {
  /// ETPNav / AO-Planner: per pair of path points, turn by the pair's heading rounded to the
  /// action angle, then floor(distance / step) forward steps; no re-aiming, errors accumulate.
  kEtpnavCompatible,
  /// Ours: every target is aimed at from the pose the quantised actions will really reach,
  /// re-aiming after at most max_forward_run steps, and the final point is approached until
  /// within goal_tolerance (a two-move search covers the last few centimetres).
  kReachedPose,
};

/// Parses "etpnav" | "reached_pose". @throws InvalidArgument.
ControllerMode parseControllerMode(const std::string& name);
const char* toString(ControllerMode mode);

struct ControllerParams {
  double forward_step = 0.25;               ///< FORWARD length (m), in (0, 5]; VLN-CE 0.25
  double turn_angle = 15.0 * kPi / 180.0;   ///< TURN angle (rad), in (0, pi/2]; VLN-CE 15 deg
  ControllerMode mode = ControllerMode::kReachedPose;
  double goal_tolerance = 0.125;            ///< final-point tolerance (m), in (0, 5]
  int max_forward_run = 4;                  ///< forward steps before re-aiming, in [1, 1000]
  int max_actions = 500;                    ///< hard cap on emitted actions, in [1, 100000]
  bool stop_at_end = false;                 ///< append STOP after the last point

  /// @throws InvalidArgument naming the bad field ("control.<field>").
  void validate() const;
};

/// Largest coordinate magnitude (m) of a path point or start pose the controller plans for:
/// 1000 km, far beyond any building, yet small enough that 0.25 m steps stay exact in double.
inline constexpr double kMaxControlCoordinate = 1e6;

/// Actions and the poses an ideal kinematic model reaches after each of them.
struct ControlPlan {
  std::vector<Action> actions;
  std::vector<AgentPose> poses;  ///< poses[i] is the pose after actions[i]
  /// The plan stops short of the path's end because a cap was reached: max_actions, or the
  /// per-target limit of 1000 runs.
  bool truncated = false;
  /// Planar distance (m) from the pose after the last action (the start when there is none) to
  /// the path's last point.
  double end_distance = 0.0;
};

/// The pose after one action on an ideal kinematic model (no collisions, exact steps).
AgentPose applyAction(const AgentPose& pose, Action action, const ControllerParams& params);

/// Converts a 3D path of foot points into VLN-CE actions (rotate, then go forward).
/// Thread-safe (stateless).
class RotateThenForwardController {
 public:
  explicit RotateThenForwardController(const ControllerParams& params);
  /// Plans actions from `start` along `path` (path[0] is normally the start's foot point).
  /// @throws InvalidArgument naming the point ("path[i]") or "start pose" when a coordinate is
  /// not finite or beyond kMaxControlCoordinate, or the yaw is not finite, and for an empty path.
  ControlPlan plan(const Path3& path, const AgentPose& start) const;
  const ControllerParams& params() const { return params_; }

 private:
  ControlPlan planEtpnav(const Path3& path, const AgentPose& start) const;
  ControlPlan planReachedPose(const Path3& path, const AgentPose& start) const;
  ControllerParams params_;
};

}  // namespace aonav::control
