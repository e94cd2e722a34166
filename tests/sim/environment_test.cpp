// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/environment.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/episode_generator.hpp"

namespace aonav::sim {
namespace {

std::shared_ptr<const Scene> builtin(unsigned k) {
  return Scene::load("builtin:" + std::to_string(k));
}

TEST(SimEnvironment, ResetStepAndTrajectoryFollowVlnCeSemantics) {
  const auto scene = builtin(1);
  EpisodeGenParams gen;
  gen.count = 2;
  const auto episodes = generateEpisodes(*scene, gen);
  SimParams params;
  params.view_size = 32;
  SimEnvironment env(scene, params);
  const Observation first = env.reset(episodes[0]);
  ASSERT_EQ(first.views.size(), 4u);
  EXPECT_EQ(first.views[1].direction, ViewDirection::kLeft);
  EXPECT_EQ(first.views[0].depth.width, 32);
  EXPECT_TRUE(first.agent.p_WB.isApprox(env.pose().p_WB));
  const double yaw0 = env.pose().yaw;
  env.step(Action::kTurnLeft);
  EXPECT_NEAR(wrapToPi(env.pose().yaw - yaw0), 15.0 * kPi / 180, 1e-9);
  env.step(Action::kTurnRight);
  EXPECT_NEAR(wrapToPi(env.pose().yaw - yaw0), 0.0, 1e-9);
  const StepResult stop = env.step(Action::kStop);
  EXPECT_TRUE(stop.done);
  EXPECT_TRUE(env.trajectory().called_stop);
  EXPECT_EQ(env.trajectory().steps, 3);
  EXPECT_EQ(env.trajectory().positions.size(), 4u);
}

TEST(SimEnvironment, WalkingIntoAWallCollidesAndTheStepLimitEndsTheEpisode) {
  const auto scene = builtin(2);
  SimParams params;
  params.view_size = 16;
  params.max_steps = 80;
  SimEnvironment env(scene, params);
  Episode e;
  e.episode_id = "wall";
  const Room& room = scene->apartment()->rooms.front();
  e.start.p_WB << room.area.center(), 0.0;
  e.start.yaw = -kPi / 2;  // towards the outer wall at y = 0 (row 0 rooms start at y = 0)
  e.goals.push_back({e.start.p_WB, 3.0});
  env.reset(e);
  bool collided = false;
  StepResult r;
  for (int i = 0; i < 80; ++i) {
    r = env.step(Action::kForward);
    collided = collided || r.collided;
  }
  EXPECT_TRUE(collided) << "40 forward steps cannot stay inside a room of 5 m";
  EXPECT_TRUE(r.done);
  EXPECT_GT(env.trajectory().collisions, 0);
  EXPECT_GT(env.pose().p_WB.y(), 0.05) << "the navmesh keeps the agent off the wall";
}

TEST(SimEnvironment, RejectsAStartOffTheNavmesh) {
  SimEnvironment env(builtin(1), SimParams{});
  Episode e;
  e.episode_id = "off";
  e.start.p_WB = Eigen::Vector3d(-50, -50, 0);
  EXPECT_THROW(env.reset(e), InvalidArgument);
  SimParams bad;
  bad.view_size = 1;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

TEST(EpisodeGenerator, EpisodesAreReachableInRangeAndDescribed) {
  const auto scene = builtin(3);
  EpisodeGenParams gen;
  gen.count = 8;
  gen.seed = 5;
  const auto episodes = generateEpisodes(*scene, gen);
  ASSERT_EQ(episodes.size(), 8u);
  int with_objects = 0;
  for (const Episode& e : episodes) {
    EXPECT_GE(e.geodesic_distance, gen.min_geodesic);
    EXPECT_LE(e.geodesic_distance, gen.max_geodesic);
    EXPECT_NEAR(scene->navmesh().geodesicDistance(e.start.p_WB, e.goals[0].position), e.geodesic_distance, 0.05);
    for (size_t i = 1; i < e.reference_path.size(); ++i) {
      EXPECT_LE((e.reference_path[i] - e.reference_path[i - 1]).norm(), gen.waypoint_spacing + 1e-9);
    }
    EXPECT_FALSE(e.instruction.empty());
    EXPECT_EQ(e.instruction.back(), '.');
    with_objects += e.instruction.find(" the ") != std::string::npos;
  }
  EXPECT_GE(with_objects, 4) << "labelled scenes name objects and rooms";
  // Same seed, same episodes.
  const auto again = generateEpisodes(*scene, gen);
  EXPECT_TRUE(again[3].start.p_WB.isApprox(episodes[3].start.p_WB));
  EXPECT_EQ(again[3].instruction, episodes[3].instruction);
}

TEST(EpisodeGenerator, DescribesTurnsAndObjects) {
  const auto scene = builtin(3);
  // A route with a clear left turn.
  const Path3 route{{1, 1, 0}, {4, 1, 0}, {4, 4, 0}};
  const std::string text = describeRoute(*scene, route);
  EXPECT_NE(text.find("turn left"), std::string::npos) << text;
  const Path3 right{{4, 4, 0}, {4, 1, 0}, {7, 1, 0}};
  EXPECT_NE(describeRoute(*scene, right).find("turn left"), std::string::npos);
  const Path3 rturn{{1, 1, 0}, {4, 1, 0}, {4, -2, 0}};
  EXPECT_NE(describeRoute(*scene, rturn).find("turn right"), std::string::npos);
}

}  // namespace
}  // namespace aonav::sim
