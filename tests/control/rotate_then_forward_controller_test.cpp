// SPDX-License-Identifier: Apache-2.0
#include "aonav/control/rotate_then_forward_controller.hpp"

#include <random>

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

}  // namespace
}  // namespace aonav::control
