// SPDX-License-Identifier: Apache-2.0
#include "aonav/control/rotate_then_forward_controller.hpp"

#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

namespace aonav::control {
namespace {

// Executes actions on the ideal kinematic model independently of the controller's own poses.
AgentPose execute(const AgentPose& start, const std::vector<Action>& actions) {
  AgentPose pose = start;
  const double step = 0.25, angle = 15.0 * kPi / 180.0;
  for (Action a : actions) {
    if (a == Action::kForward) {
      pose.p_WB += step * Eigen::Vector3d(std::cos(pose.yaw), std::sin(pose.yaw), 0);
    } else if (a == Action::kTurnLeft) {
      pose.yaw += angle;
    } else if (a == Action::kTurnRight) {
      pose.yaw -= angle;
    }
  }
  return pose;
}

Path3 randomPath(std::mt19937& rng, AgentPose& start) {
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> length(0.3, 3.0);
  std::uniform_int_distribution<int> count(2, 6);
  start.p_WB = Eigen::Vector3d::Zero();
  start.yaw = angle(rng);
  Path3 path{start.p_WB};
  const int n = count(rng);
  for (int i = 0; i < n; ++i) {
    const double th = angle(rng);
    path.push_back(path.back() + length(rng) * Eigen::Vector3d(std::cos(th), std::sin(th), 0));
  }
  return path;
}

TEST(RotateThenForwardController, OursEndsNearThePathEndAndBeatsEtpnavOnAverage) {
  std::mt19937 rng(2024);
  ControllerParams ours;
  ControllerParams compat;
  compat.mode = ControllerMode::kEtpnavCompatible;
  const RotateThenForwardController a(ours), b(compat);
  double sum_ours = 0, sum_compat = 0;
  const int trials = 500;
  for (int i = 0; i < trials; ++i) {
    AgentPose start;
    const Path3 path = randomPath(rng, start);
    const ControlPlan pa = a.plan(path, start);
    const ControlPlan pb = b.plan(path, start);
    ASSERT_FALSE(pa.truncated);
    const double ea = (execute(start, pa.actions).p_WB - path.back()).head<2>().norm();
    const double eb = (execute(start, pb.actions).p_WB - path.back()).head<2>().norm();
    EXPECT_LE(ea, 0.125) << "trial " << i;
    sum_ours += ea;
    sum_compat += eb;
    ASSERT_EQ(pa.poses.size(), pa.actions.size());
    EXPECT_TRUE(pa.poses.back().p_WB.isApprox(execute(start, pa.actions).p_WB, 1e-9));
  }
  EXPECT_LT(sum_ours / trials, sum_compat / trials);
  EXPECT_LT(sum_ours / trials, 0.5 * sum_compat / trials) << "ours should be far better";
}

TEST(RotateThenForwardController, EtpnavModeFollowsTheirRule) {
  ControllerParams p;
  p.mode = ControllerMode::kEtpnavCompatible;
  const RotateThenForwardController c(p);
  AgentPose start;  // facing +x
  // 100 degrees left then 0.6 m: round(100/15) = 7 left turns, floor(0.6/0.25) = 2 forwards.
  const double th = 100.0 * kPi / 180.0;
  const Path3 path{{0, 0, 0}, {0.6 * std::cos(th), 0.6 * std::sin(th), 0}};
  const ControlPlan plan = c.plan(path, start);
  ASSERT_EQ(plan.actions.size(), 9u);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(plan.actions[i], Action::kTurnLeft);
  EXPECT_EQ(plan.actions[7], Action::kForward);
  // 200 degrees becomes a right turn of 160 degrees (round(160/15) = 11).
  const double back = 200.0 * kPi / 180.0;
  const ControlPlan right = c.plan({{0, 0, 0}, {std::cos(back), std::sin(back), 0}}, start);
  EXPECT_EQ(right.actions[0], Action::kTurnRight);
  EXPECT_EQ(std::count(right.actions.begin(), right.actions.end(), Action::kTurnRight), 11);
}

TEST(RotateThenForwardController, StopAndActionCap) {
  ControllerParams p;
  p.stop_at_end = true;
  const AgentPose start;
  const ControlPlan plan = RotateThenForwardController(p).plan({{0, 0, 0}, {1, 0, 0}}, start);
  ASSERT_EQ(plan.actions.size(), 5u);
  EXPECT_EQ(plan.actions.back(), Action::kStop);
  p.max_actions = 3;
  const ControlPlan capped = RotateThenForwardController(p).plan({{0, 0, 0}, {5, 0, 0}}, start);
  EXPECT_TRUE(capped.truncated);
  EXPECT_EQ(capped.actions.size(), 3u);
  p.forward_step = -1;
  EXPECT_THROW(RotateThenForwardController{p}, InvalidArgument);
}

// The message plan() throws, or "" when it plans.
std::string refusalOf(const Path3& path, const AgentPose& start, ControllerMode mode = ControllerMode::kReachedPose) {
  ControllerParams p;
  p.mode = mode;
  try {
    RotateThenForwardController(p).plan(path, start);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(RotateThenForwardController, RefusesNonFiniteOrAbsurdPointsByIndex) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const ControllerMode mode : {ControllerMode::kReachedPose, ControllerMode::kEtpnavCompatible}) {
    for (const Eigen::Vector3d& bad : {Eigen::Vector3d(nan, 0, 0), Eigen::Vector3d(0, inf, 0),
                                       Eigen::Vector3d(1e100, 0, 0), Eigen::Vector3d(0, 0, -2e6)}) {
      const std::string message = refusalOf({{0, 0, 0}, {1, 0, 0}, bad}, AgentPose{}, mode);
      EXPECT_NE(message.find("path[2]"), std::string::npos) << toString(mode) << ": " << message;
    }
    AgentPose start;
    start.p_WB = Eigen::Vector3d(nan, 0, 0);
    EXPECT_NE(refusalOf({{0, 0, 0}, {1, 0, 0}}, start, mode).find("start pose"), std::string::npos);
    start.p_WB = Eigen::Vector3d::Zero();
    start.yaw = nan;
    EXPECT_NE(refusalOf({{0, 0, 0}, {1, 0, 0}}, start, mode).find("start pose yaw"), std::string::npos);
  }
  // The bound itself is plannable (and truncated: 1e6 m is 4e6 steps).
  EXPECT_EQ(refusalOf({{0, 0, 0}, {kMaxControlCoordinate, 0, 0}}, AgentPose{}), "");
}

TEST(RotateThenForwardController, ATargetItCannotReachInItsRunsIsReportedTruncated) {
  // One step per run and 1000 runs per target: a 300 m segment (1200 steps) cannot be finished
  // although max_actions allows it. The plan must say it stopped short.
  ControllerParams p;
  p.max_forward_run = 1;
  p.max_actions = 100000;
  for (const ControllerMode mode : {ControllerMode::kReachedPose}) {
    p.mode = mode;
    const ControlPlan plan = RotateThenForwardController(p).plan({{0, 0, 0}, {300, 0, 0}}, AgentPose{});
    const AgentPose end = execute(AgentPose{}, plan.actions);
    const double left = (Eigen::Vector2d(300, 0) - end.p_WB.head<2>()).norm();
    EXPECT_GT(left, p.goal_tolerance);
    EXPECT_TRUE(plan.truncated) << plan.actions.size() << " actions, " << left << " m left";
    EXPECT_NEAR(plan.end_distance, left, 1e-6);
  }
}

TEST(RotateThenForwardController, EndDistanceIsMeasuredFromTheReachedPose) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    AgentPose start;
    const Path3 path = randomPath(rng, start);
    for (const ControllerMode mode : {ControllerMode::kReachedPose, ControllerMode::kEtpnavCompatible}) {
      ControllerParams p;
      p.mode = mode;
      const ControlPlan plan = RotateThenForwardController(p).plan(path, start);
      const AgentPose end = execute(start, plan.actions);
      EXPECT_NEAR(plan.end_distance, (path.back() - end.p_WB).head<2>().norm(), 1e-9);
      if (mode == ControllerMode::kReachedPose && !plan.truncated) {
        EXPECT_LE(plan.end_distance, p.goal_tolerance + 1e-9);
      }
    }
  }
}

TEST(RotateThenForwardController, AHugeStepCountNeverOverflows) {
  // 1e6 m in steps of 1e-6 m is 1e12 steps: more than an int holds. The cap binds instead.
  ControllerParams p;
  p.forward_step = 1e-6;
  p.goal_tolerance = 1e-6;
  for (const ControllerMode mode : {ControllerMode::kReachedPose, ControllerMode::kEtpnavCompatible}) {
    p.mode = mode;
    const ControlPlan plan = RotateThenForwardController(p).plan({{0, 0, 0}, {1e6, 0, 0}}, AgentPose{});
    EXPECT_TRUE(plan.truncated) << toString(mode);
    EXPECT_EQ(static_cast<int>(plan.actions.size()), p.max_actions) << toString(mode);
  }
}

}  // namespace
}  // namespace aonav::control
