// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/environment.hpp"

#include <cmath>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "support/builtin_scenes.hpp"

namespace aonav::sim {
namespace {

using aonav::testing::builtinScene;

TEST(SimEnvironment, ResetStepAndTrajectoryFollowVlnCeSemantics) {
  const auto scene = builtinScene(1);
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
  const auto scene = builtinScene(2);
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
  SimEnvironment env(builtinScene(1), SimParams{});
  Episode e;
  e.episode_id = "off";
  e.start.p_WB = Eigen::Vector3d(-50, -50, 0);
  EXPECT_THROW(env.reset(e), InvalidArgument);
  SimParams bad;
  bad.view_size = 1;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

// The simulator takes an episode through common's seam: its id, scene, start pose and goals.
TEST(SimEnvironment, AnEpisodeStartsThroughTheEnvironmentSeam) {
  Episode e;
  e.episode_id = "7";
  e.scene_id = "builtin:1";
  e.start.p_WB = Eigen::Vector3d(1, 2, 0);
  e.start.yaw = 0.3;
  e.goals.push_back({Eigen::Vector3d(4, 5, 0), 3.0});
  e.goals.push_back({Eigen::Vector3d(6, 1, 0), 3.0});
  const EpisodeStart start = episodeStart(e);
  EXPECT_EQ(start.episode_id, "7");
  EXPECT_EQ(start.scene_id, "builtin:1");
  EXPECT_EQ(start.start.p_WB, e.start.p_WB);
  EXPECT_EQ(start.start.yaw, 0.3);
  ASSERT_EQ(start.goals.size(), 2u);
  EXPECT_EQ(start.goals[1], Eigen::Vector3d(6, 1, 0));
  // Reset through the interface and through the Episode overload place the agent alike.
  const auto scene = builtinScene(1);
  EpisodeGenParams gen;
  gen.count = 1;
  const Episode generated = generateEpisodes(*scene, gen).front();
  SimParams small;
  small.view_size = 32;
  SimEnvironment a(scene, small), b(scene, small);
  Environment& seam = a;
  const Observation via_seam = seam.reset(episodeStart(generated));
  const Observation via_episode = b.reset(generated);
  EXPECT_EQ(via_seam.agent.p_WB, via_episode.agent.p_WB);
  EXPECT_EQ(via_seam.agent.yaw, generated.start.yaw);
}


// Issue 24: a deferred step moves the agent exactly as step() does and carries the cameras of the
// new pose but no image; observe() then renders the very views step() would have returned, for the
// step and pose the agent stands at (after the end too, where the episode answers without a step).
TEST(SimEnvironment, ADeferredStepLeavesTheImagesToObserveAndTheyAreTheStepsOwn) {
  const auto scene = builtinScene(2);
  Episode episode;
  episode.episode_id = "deferred";
  episode.start.p_WB << scene->apartment()->rooms.front().area.center(), 0.0;
  episode.start.yaw = 0.7;
  SimParams params;
  params.view_size = 24;
  params.floor_camera_size = 16;
  params.render_semantic = true;
  params.max_steps = 9;
  SimEnvironment eager(scene, params), lazy(scene, params);
  eager.reset(episode);
  lazy.reset(episode);
  const std::vector<Action> actions = {Action::kTurnLeft, Action::kForward, Action::kForward, Action::kTurnRight,
                                       Action::kForward, Action::kTurnLeft, Action::kForward, Action::kStop,
                                       Action::kForward};
  for (size_t i = 0; i < actions.size(); ++i) {
    const StepResult full = eager.step(actions[i]);
    const StepResult deferred = lazy.stepDeferred(actions[i]);
    EXPECT_FALSE(full.images_deferred);
    EXPECT_TRUE(deferred.images_deferred);
    EXPECT_EQ(deferred.collided, full.collided) << i;
    EXPECT_EQ(deferred.done, full.done) << i;
    EXPECT_EQ(deferred.observation.step, full.observation.step) << i;
    EXPECT_EQ(deferred.observation.agent.p_WB, full.observation.agent.p_WB) << i;
    EXPECT_EQ(deferred.observation.agent.yaw, full.observation.agent.yaw) << i;
    const Observation seen = lazy.observe();
    EXPECT_EQ(seen.step, full.observation.step) << i;
    EXPECT_EQ(seen.agent.p_WB, full.observation.agent.p_WB) << i;
    for (const auto& [cameras, images, rendered] :
         {std::tuple{&deferred.observation.views, &seen.views, &full.observation.views},
          std::tuple{&deferred.observation.map_views, &seen.map_views, &full.observation.map_views}}) {
      ASSERT_EQ(cameras->size(), rendered->size()) << i;
      ASSERT_EQ(images->size(), rendered->size()) << i;
      for (size_t v = 0; v < rendered->size(); ++v) {
        const ObservationView& camera = (*cameras)[v];
        const ObservationView& expected = (*rendered)[v];
        EXPECT_TRUE(camera.rgb.empty() && camera.depth.empty() && camera.semantic.empty()) << i << ": no image";
        EXPECT_EQ(camera.direction, expected.direction);
        EXPECT_EQ(camera.X_WC.matrix(), expected.X_WC.matrix()) << i;
        EXPECT_EQ(camera.intrinsics.fx, expected.intrinsics.fx);
        EXPECT_EQ(camera.intrinsics.width, expected.intrinsics.width);
        EXPECT_EQ((*images)[v].depth.data, expected.depth.data) << i;
        EXPECT_EQ((*images)[v].rgb.data, expected.rgb.data) << i;
        EXPECT_EQ((*images)[v].semantic.data, expected.semantic.data) << i;
        EXPECT_EQ((*images)[v].X_WC.matrix(), expected.X_WC.matrix()) << i;
      }
    }
    EXPECT_FALSE(full.observation.views.front().depth.empty()) << "positive control: step() renders";
  }
  EXPECT_EQ(lazy.trajectory().steps, eager.trajectory().steps);
  EXPECT_EQ(lazy.trajectory().positions, eager.trajectory().positions);
}


// Issue 23: floor cameras add four depth-only map views tilted toward the floor; the four level
// views the proposer sees stay as they were. At 45 deg their bottom rows meet below the robot: the
// bottom-centre pixel of each sees the floor within a few cm of the foot point.
TEST(SimEnvironment, FloorCamerasAddFourDepthOnlyMapViewsAndLeaveTheLevelViewsAsTheyWere) {
  const auto scene = builtinScene(2);
  const Room& room = scene->apartment()->rooms.front();
  AgentPose agent;
  agent.p_WB << room.area.center(), 0.0;
  agent.p_WB = scene->onSurface(agent.p_WB);
  agent.yaw = 0.4;
  SimParams level;
  level.view_size = 32;
  level.floor_cameras = false;
  SimParams floor = level;
  floor.floor_cameras = true;
  floor.floor_camera_size = 48;
  const Observation a = renderObservation(*scene, agent, level);
  const Observation b = renderObservation(*scene, agent, floor);
  EXPECT_TRUE(a.map_views.empty());
  ASSERT_EQ(b.views.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(b.views[i].depth.data, a.views[i].depth.data) << "level views unchanged";
    EXPECT_EQ(b.views[i].rgb.data, a.views[i].rgb.data);
  }
  ASSERT_EQ(b.map_views.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const ObservationView& view = b.map_views[i];
    EXPECT_EQ(view.direction, kAllViews[i]);
    EXPECT_TRUE(view.rgb.empty() && view.semantic.empty()) << "depth only";
    ASSERT_EQ(view.depth.width, 48);
    EXPECT_TRUE(view.X_WC.isApprox(floorCameraPoseForView(agent, level.camera_height, kAllViews[i], kPi / 4), 1e-12));
    const CameraModel camera(view.intrinsics);
    for (const int u : {23, 24}) {
      const float d = view.depth.at(u, 47);
      ASSERT_TRUE(std::isfinite(d)) << viewName(view.direction);
      const Eigen::Vector3d p = view.X_WC * camera.unproject(u, 47, d);
      EXPECT_NEAR(p.z(), agent.p_WB.z(), 0.03) << viewName(view.direction) << ": the floor";
      EXPECT_LT((p - agent.p_WB).head<2>().norm(), 0.08) << viewName(view.direction) << ": right below the robot";
    }
  }
  for (const auto& [field, bad] : std::vector<std::pair<std::string, SimParams>>{
           {"sim.floor_camera_pitch_deg", [] { SimParams p; p.floor_camera_pitch = 0; return p; }()},
           {"sim.floor_camera_pitch_deg", [] { SimParams p; p.floor_camera_pitch = 1.6; return p; }()},
           {"sim.floor_camera_size", [] { SimParams p; p.floor_camera_size = 8; return p; }()}}) {
    try {
      bad.validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace aonav::sim
