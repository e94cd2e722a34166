// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/action.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::planning {

/// Parameters of the execution guard: the robot's real steps and the guard's own margin.
struct GuardParams {
  double forward_step = 0.25;              ///< FORWARD length (m), in (0, 5]; VLN-CE 0.25
  double turn_angle = 15.0 * kPi / 180.0;  ///< TURN angle (rad), in (0, pi/2]; VLN-CE 15 deg
  double padding = 0.0;                    ///< radius and height added to the validator's (m), in [0, 0.5]

  /// @throws InvalidArgument naming the bad field ("guard.<field>").
  void validate() const;
};

/// The guard's verdict on one action.
struct GuardedAction {
  Action action = Action::kStop;
  AgentPose from;                        ///< where the robot stands before it
  AgentPose to;                          ///< where it will stand after it (foot on the observed floor)
  /// Blocked until proven: kFree only when the validator proved the motion.
  SegmentStatus status = SegmentStatus::kCollision;
  std::optional<Eigen::Vector3d> first_hit;  ///< for a FORWARD that is not free
  bool proven() const { return status == SegmentStatus::kFree; }
};

/// The guard's verdict on a plan of actions.
struct GuardResult {
  std::vector<Action> actions;   ///< the proven prefix: what may be executed
  std::vector<AgentPose> poses;  ///< the pose after each proven action
  size_t checked = 0;            ///< actions the guard judged (the proven ones and the one it stopped at)
  /// The first action the guard could not prove (it and every later one were dropped); nullopt
  /// when the whole plan is proven.
  std::optional<GuardedAction> stop;
  std::optional<size_t> stop_index;  ///< its index in the plan
};

/// Proves the motion the robot will really execute, action by action, before it runs: each FORWARD
/// is the straight sweep of the robot's footprint from the pose it really stands at to the pose the
/// step reaches (forward_step along its yaw), each TURN the robot standing in place (a vertical
/// cylinder turning about its axis sweeps no new space), STOP always. The foot of every reached pose
/// is put on the observed floor under it (PathValidator::floorHeight, within the floor band of the
/// pose before; the pose's own height where the column holds no observed floor). The checks are the
/// validator's own (one notion of "safe": collisions, unknown-space policy and viewpoint, floor
/// support) with `padding` added. Anything the validator cannot judge (a point it refuses) is not
/// proven.
///
/// Used by the executive's FollowPath (one action at a time, from the pose the environment
/// reports), by `aonav actions --map` and by the Python adapter (a whole plan, poses advanced by
/// the ideal kinematic model). Thread-safe if the validator is.
class ExecutionGuard {
 public:
  /// Borrows `validator` (must outlive the guard). @throws InvalidArgument for bad params.
  ExecutionGuard(const PathValidator& validator, const GuardParams& params);
  ~ExecutionGuard();

  /// The verdict on `action` taken from `from`.
  GuardedAction check(const AgentPose& from, Action action) const;

  /// The plan `actions` from `start`: the prefix before the first action that is not proven. A
  /// reached pose further than ValidatorParams::max_floor_deviation above or below the start's foot
  /// is unsupported, as a path's point is.
  GuardResult guard(const AgentPose& start, const std::vector<Action>& actions) const;

  const GuardParams& params() const { return params_; }

 private:
  GuardParams params_;
  const PathValidator& validator_;
  std::unique_ptr<PathValidator> padded_;  ///< the validator with the guard's padding, when it has one
};

}  // namespace aonav::planning
