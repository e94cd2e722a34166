// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/execution_guard.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/geometry.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"

namespace aonav::planning {
namespace {

constexpr double kRes = 0.05;

// An observed room: floor voxels (top face at z = 0) over [-1, 4] x [-2, 2], observed free air up to
// 1.7 m, and optional thin posts (one 5 x 5 cm voxel column each, 1 m high).
std::shared_ptr<octomap::OcTree> observedRoom(const std::vector<Eigen::Vector2d>& posts) {
  auto tree = std::make_shared<octomap::OcTree>(kRes);
  for (double x = -1.0 + kRes / 2; x < 4.0; x += kRes) {
    for (double y = -2.0 + kRes / 2; y < 2.0; y += kRes) {
      tree->updateNode(octomap::point3d(static_cast<float>(x), static_cast<float>(y), -0.025f), true);
      for (double z = kRes / 2; z < 1.7; z += kRes) {
        tree->updateNode(octomap::point3d(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)), false);
      }
    }
  }
  for (const Eigen::Vector2d& p : posts) {
    for (double z = kRes / 2; z < 1.0; z += kRes) {
      // Several hits so that the post's voxels stay occupied whatever the free updates did.
      for (int k = 0; k < 4; ++k) {
        tree->updateNode(octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(z)), true);
      }
    }
  }
  tree->updateInnerOccupancy();
  return tree;
}

// The centre of the voxel holding (x, y).
Eigen::Vector2d voxelCentre(const Eigen::Vector2d& p) {
  return {(std::floor(p.x() / kRes) + 0.5) * kRes, (std::floor(p.y() / kRes) + 0.5) * kRes};
}

ValidatorParams observedParams() {
  ValidatorParams p;
  p.unknown = UnknownSpace::kOccupied;  // the whole room is observed
  return p;
}

// Where the rotate-then-forward controller's real motion strays furthest from the straight path
// a -> b: the foot point of the executed trajectory with the largest lateral offset.
struct Deviation {
  Eigen::Vector2d at;
  double offset = 0.0;  // signed, left of a -> b positive
};

Deviation largestDeviation(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const control::ControlPlan& plan,
                           const AgentPose& start) {
  const Eigen::Vector2d u = (b - a).normalized();
  const Eigen::Vector2d n(-u.y(), u.x());
  Deviation best;
  Eigen::Vector2d prev = start.p_WB.head<2>();
  for (const AgentPose& pose : plan.poses) {
    const Eigen::Vector2d q = pose.p_WB.head<2>();
    for (int k = 0; k <= 10; ++k) {
      const Eigen::Vector2d s = prev + (q - prev) * (k / 10.0);
      const double along = (s - a).dot(u);
      if (along < 0.3 || along > (b - a).norm() - 0.3) continue;  // away from the ends
      const double off = (s - a).dot(n);
      if (std::fabs(off) > std::fabs(best.offset)) best = {s, off};
    }
    prev = q;
  }
  return best;
}

// The guard stops a path the validator passes when the controller's quantised motion (15 deg turns,
// 0.25 m steps, intermediate waypoints accepted within 12.5 cm) would bring the footprint into a
// thin post beside the path. Over 40 seeded paths, the post is put where the controller really
// strays: outside the path's swept volume, inside the executed one. Positive control: some executed
// FORWARD must truly enter the post's voxel (else the seed is not counted); the guard must stop at
// or before the first such FORWARD, every action it lets through must be free, and without the post
// the same plan is proven whole.
TEST(ExecutionGuard, StopsBeforeTheControllersDeviationReachesAPost) {
  const control::ControllerParams cp;  // reached_pose, VLN-CE steps
  const control::RotateThenForwardController controller(cp);
  GuardParams gp;
  gp.forward_step = cp.forward_step;
  gp.turn_angle = cp.turn_angle;
  const auto empty_map = observedRoom({});
  const OctreePathValidator empty_validator(empty_map, observedParams());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> heading(-0.6, 0.6);
  std::uniform_real_distribution<double> length(1.5, 2.8);
  std::uniform_real_distribution<double> yaw0(-kPi, kPi);
  int usable = 0;
  int stopped = 0;
  for (int seed = 0; seed < 40; ++seed) {
    const Eigen::Vector2d a(0.0, 0.0);
    const double h = heading(rng);
    // A three-point path: an intermediate waypoint the controller accepts within half a step.
    const double l = length(rng);
    const Eigen::Vector2d mid = a + 0.5 * l * Eigen::Vector2d(std::cos(h), std::sin(h));
    const Eigen::Vector2d b = a + l * Eigen::Vector2d(std::cos(h), std::sin(h));
    const Path3 path{{a.x(), a.y(), 0.0}, {mid.x(), mid.y(), 0.0}, {b.x(), b.y(), 0.0}};
    const AgentPose start{{a.x(), a.y(), 0.0}, yaw0(rng)};
    const control::ControlPlan plan = controller.plan(path, start);
    const Deviation d = largestDeviation(a, b, plan, start);
    // A post voxel on the deviation's side, its nearest face just outside the path's checked volume.
    const Eigen::Vector2d u = (b - a).normalized();
    const Eigen::Vector2d n(-u.y(), u.x());
    const double side = d.offset >= 0 ? 1.0 : -1.0;
    const Eigen::Vector2d foot = a + u * (d.at - a).dot(u);
    Eigen::Vector2d post = voxelCentre(foot + n * side * (0.1 + 0.012 + std::sqrt(0.5) * kRes));
    const double post_distance = segmentRectangleDistance(a, b, post.array() - kRes / 2, post.array() + kRes / 2);
    if (post_distance <= 0.1 + 2e-3) continue;  // the post must not touch the path itself
    const auto map = observedRoom({post});
    const OctreePathValidator validator(map, observedParams());
    ASSERT_TRUE(validator.validate(path).collision_free) << "seed " << seed << ": the path itself must pass";
    // Positive control: the first executed FORWARD whose footprint truly enters the post's square.
    std::optional<size_t> first_contact;
    AgentPose pose = start;
    for (size_t i = 0; i < plan.actions.size() && !first_contact; ++i) {
      const AgentPose next = plan.poses[i];
      if (plan.actions[i] == Action::kForward &&
          segmentRectangleDistance(pose.p_WB.head<2>(), next.p_WB.head<2>(), post.array() - kRes / 2,
                                   post.array() + kRes / 2) < 0.1) {
        first_contact = i;
      }
      pose = next;
    }
    if (!first_contact) continue;
    ++usable;
    const ExecutionGuard guard(validator, gp);
    const GuardResult r = guard.guard(start, plan.actions);
    ASSERT_TRUE(r.stop_index.has_value()) << "seed " << seed << ": the guard let the plan into the post";
    EXPECT_LE(*r.stop_index, *first_contact) << "seed " << seed;
    ++stopped;
    AgentPose p = start;
    for (size_t i = 0; i < r.actions.size(); ++i) {
      if (r.actions[i] == Action::kForward) {
        EXPECT_TRUE(validator.isSegmentFree(p.p_WB, r.poses[i].p_WB)) << "seed " << seed << " action " << i;
      }
      p = r.poses[i];
    }
    // Negative control: the same plan in the room without the post is proven whole.
    const GuardResult whole = ExecutionGuard(empty_validator, gp).guard(start, plan.actions);
    EXPECT_FALSE(whole.stop_index.has_value()) << "seed " << seed;
    EXPECT_EQ(whole.actions.size(), plan.actions.size());
  }
  EXPECT_GE(usable, 10) << "too few seeds where the controller strays into the post: the test proves little";
  EXPECT_EQ(stopped, usable);
}

// A TURN is proven only where the robot stands free; STOP always; a pose the map cannot judge never.
TEST(ExecutionGuard, TurnsAreCheckedInPlaceAndUnjudgeablePosesStop) {
  const auto map = observedRoom({Eigen::Vector2d(1.025, 0.025)});
  const OctreePathValidator validator(map, observedParams());
  const ExecutionGuard guard(validator, GuardParams{});
  EXPECT_TRUE(guard.check({{0.0, 0.0, 0.0}, 0.0}, Action::kTurnLeft).proven());
  EXPECT_FALSE(guard.check({{1.0, 0.0, 0.0}, 0.0}, Action::kTurnLeft).proven()) << "standing in the post";
  EXPECT_TRUE(guard.check({{1.0, 0.0, 0.0}, 0.0}, Action::kStop).proven());
  EXPECT_FALSE(guard.check({{std::nan(""), 0.0, 0.0}, 0.0}, Action::kForward).proven());
  EXPECT_FALSE(guard.check({{500.0, 0.0, 0.0}, 0.0}, Action::kForward).proven()) << "far outside the map";
  // Three FORWARDs from 0.4 m before the post's face at x = 1.0 (the body's edge 0.3 m before it):
  // the second would enter it.
  const GuardResult r = guard.guard({{0.6, 0.0, 0.0}, 0.0}, {Action::kForward, Action::kForward, Action::kForward});
  ASSERT_TRUE(r.stop_index.has_value());
  EXPECT_EQ(*r.stop_index, 1u);
  EXPECT_EQ(r.actions.size(), 1u);
  EXPECT_EQ(r.checked, 2u);
  EXPECT_EQ(r.stop->status, SegmentStatus::kCollision);
}

// The reached poses stand on the observed floor, not at the start's height.
TEST(ExecutionGuard, ReachedPosesStandOnTheObservedFloor) {
  const auto map = observedRoom({});
  const OctreePathValidator validator(map, observedParams());
  const ExecutionGuard guard(validator, GuardParams{});
  const GuardResult r = guard.guard({{0.0, 0.0, 0.04}, 0.0}, {Action::kForward, Action::kForward});
  ASSERT_FALSE(r.stop_index.has_value());
  for (const AgentPose& p : r.poses) EXPECT_NEAR(p.p_WB.z(), 0.0, 1e-6);
}

// A reached pose further above or below the start's floor than max_floor_deviation is unsupported,
// as a path's point is (here the start is given 4 cm above the floor and the step lands on it).
TEST(ExecutionGuard, APoseOffTheStartsFloorIsUnsupported) {
  const auto map = observedRoom({});
  ValidatorParams p = observedParams();
  p.max_floor_deviation = 0.01;
  const OctreePathValidator validator(map, p);
  const GuardResult r = ExecutionGuard(validator, GuardParams{}).guard({{0.0, 0.0, 0.04}, 0.0}, {Action::kForward});
  ASSERT_TRUE(r.stop.has_value());
  EXPECT_EQ(r.stop->status, SegmentStatus::kUnsupported);
  const GuardResult shipped =
      ExecutionGuard(OctreePathValidator(map, observedParams()), GuardParams{}).guard({{0.0, 0.0, 0.04}, 0.0}, {Action::kForward});
  EXPECT_FALSE(shipped.stop.has_value()) << "within the shipped 0.2 m";
}

}  // namespace
}  // namespace aonav::planning
