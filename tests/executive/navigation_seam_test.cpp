// SPDX-License-Identifier: Apache-2.0
// A whole episode of the runtime on common's Environment seam, in a binary that does not link the
// simulator (aonav_executive_seam_tests links aonav::executive alone): the shipped navigation
// tree, the proposal step (heuristic models), the validator on the live map, the execution guard
// and the controller, against a scripted room that renders its own depth.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/environment.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/navigation.hpp"

namespace aonav::executive {
namespace {

// An empty box room, x in [-1, 6], y in [-2, 2], floor at z = 0 and ceiling at 2.5 m, that renders
// planar depth by intersecting each pixel's ray with its six faces (no simulator code). The robot
// moves as the controller's ideal model: FORWARD `forward_step` along its yaw, TURN `turn_angle`.
// It records every action it is sent.
class ScriptedRoom final : public Environment {
 public:
  explicit ScriptedRoom(const AgentParams& params) : params_(params) {}

  Observation reset(const EpisodeStart& episode) override {
    started = episode.episode_id;
    pose_ = episode.start;
    steps_ = 0;
    done_ = false;
    return current();
  }
  StepResult step(Action action) override {
    actions.push_back(action);
    StepResult r;
    if (!done_) {
      ++steps_;
      if (action == Action::kForward) {
        pose_.p_WB += params_.forward_step * Eigen::Vector3d(std::cos(pose_.yaw), std::sin(pose_.yaw), 0.0);
      }
      if (action == Action::kTurnLeft) pose_.yaw = wrapToPi(pose_.yaw + params_.turn_angle);
      if (action == Action::kTurnRight) pose_.yaw = wrapToPi(pose_.yaw - params_.turn_angle);
      done_ = action == Action::kStop || steps_ >= params_.max_steps;
      poses.push_back(pose_);
    }
    r.done = done_;
    r.observation = current();
    return r;
  }
  AgentPose pose() const override { return pose_; }

  std::string started;
  std::vector<Action> actions;  ///< every action sent, in order
  std::vector<AgentPose> poses; ///< the pose after each action that was a step

 private:
  // Planar depth of the room's faces seen by a camera at X_WC (OpenCV axes).
  DepthImage depthOf(const CameraModel& camera, const Eigen::Isometry3d& X_WC) const {
    const CameraIntrinsics& k = camera.intrinsics();
    const Eigen::Vector3d lower(-1.0, -2.0, 0.0), upper(6.0, 2.0, 2.5);
    DepthImage depth(k.width, k.height, 1, std::numeric_limits<float>::infinity());
    for (int v = 0; v < k.height; ++v) {
      for (int u = 0; u < k.width; ++u) {
        // The point at planar depth 1: the ray's parameter along it is the planar depth.
        const Eigen::Vector3d d_W = X_WC.linear() * camera.unproject(u, v, 1.0);
        const Eigen::Vector3d o_W = X_WC.translation();
        double t = std::numeric_limits<double>::infinity();
        for (int i = 0; i < 3; ++i) {
          if (d_W[i] > 1e-12) t = std::min(t, (upper[i] - o_W[i]) / d_W[i]);
          if (d_W[i] < -1e-12) t = std::min(t, (lower[i] - o_W[i]) / d_W[i]);
        }
        depth.at(u, v) = static_cast<float>(t);
      }
    }
    return depth;
  }
  Observation current() const {
    Observation o;
    o.agent = pose_;
    o.step = steps_;
    const CameraIntrinsics level = CameraIntrinsics::fromHfov(params_.view_size, params_.view_size, params_.hfov);
    for (ViewDirection view : kAllViews) {
      ObservationView v;
      v.direction = view;
      v.intrinsics = level;
      v.X_WC = cameraPoseForView(pose_, params_.camera_height, view);
      v.depth = depthOf(CameraModel(level), v.X_WC);
      v.rgb = RgbImage(level.width, level.height, 3, 128);
      o.views.push_back(std::move(v));
    }
    if (params_.floor_cameras) {
      const CameraIntrinsics floor =
          CameraIntrinsics::fromHfov(params_.floor_camera_size, params_.floor_camera_size, params_.hfov);
      for (ViewDirection view : kAllViews) {
        ObservationView v;
        v.direction = view;
        v.intrinsics = floor;
        v.X_WC = floorCameraPoseForView(pose_, params_.camera_height, view, params_.floor_camera_pitch);
        v.depth = depthOf(CameraModel(floor), v.X_WC);
        o.map_views.push_back(std::move(v));
      }
    }
    return o;
  }

  AgentParams params_;
  AgentPose pose_;
  int steps_ = 0;
  bool done_ = false;
};

std::optional<std::string> noSecrets(const std::string&) { return std::nullopt; }

// "Walk straight ahead": the heuristic PathAgent takes the longest usable candidate of the front
// view, the guard proves each of its actions on the map, the controller's plan is executed action
// for action, and the next decision (one per clause) stops. Every one of these is asserted, so the
// test fails when the episode does not run through the tree, the step, the validator and the
// controller.
TEST(NavigationOnTheSeam, AWholeEpisodeRunsOnAScriptedEnvironmentWithoutTheSimulator) {
  const AonavConfig config =
      loadConfig("", {"llm.low.provider=heuristic", "llm.high.provider=heuristic", "sim.view_size=96"});
  ASSERT_EQ(config.tree_source, "builtin");
  ScriptedRoom room(config.sim);
  EpisodeStart start;
  start.episode_id = "seam-1";
  start.start.p_WB = Eigen::Vector3d(0.0, 0.0, 0.0);
  start.start.yaw = 0.0;
  start.goals = {Eigen::Vector3d(4.0, 0.0, 0.0)};
  const std::string log = (std::filesystem::temp_directory_path() / "aonav_seam_transitions.log").string();
  std::filesystem::remove(log);
  EpisodeHooks hooks;
  hooks.transition_log = log;

  const NavigationOutcome out = runEpisode(room, start, "Walk straight ahead.", config, noSecrets, hooks);

  EXPECT_EQ(room.started, "seam-1");
  EXPECT_EQ(out.tree_status, "SUCCESS");
  // Two decisions: the front path, then STOP.
  ASSERT_EQ(out.decisions.size(), 2u);
  EXPECT_EQ(out.stats.decisions, 2);
  const DecisionRecord& first = out.decisions[0];
  EXPECT_EQ(first.provider, "primary");
  EXPECT_TRUE(first.agent.p_WB.isApprox(start.start.p_WB));
  ASSERT_GT(first.choice, 0) << "the first decision follows a path";
  const ProposalCandidate* chosen = nullptr;
  for (const ProposalCandidate& c : first.candidates) {
    if (c.id == first.choice) chosen = &c;
  }
  ASSERT_NE(chosen, nullptr);
  EXPECT_TRUE(chosen->usable);
  EXPECT_EQ(chosen->view, ViewDirection::kFront);
  // Offered by the safety layer: free, or repaired (the heuristic proposer's error model hugs
  // walls and cuts corners; the live map judged it).
  EXPECT_TRUE(chosen->safety == "free" || chosen->safety == "repaired") << chosen->safety;
  EXPECT_GE(chosen->path.size(), 2u);
  EXPECT_GT(out.stats.candidates, 0);
  EXPECT_GT(out.stats.usable_candidates, 0);
  EXPECT_EQ(out.decisions[1].choice, -1) << "one decision per clause, then STOP";

  // The actions: the controller's plan of the chosen path from the start, every one proven by the
  // guard, then STOP. The room moves as the controller's ideal model, so the poses are the plan's.
  const control::ControlPlan plan = control::RotateThenForwardController(config.control).plan(chosen->path, start.start);
  ASSERT_GE(plan.actions.size(), 2u);
  std::vector<Action> expected = plan.actions;
  expected.push_back(Action::kStop);
  EXPECT_EQ(room.actions, expected);
  EXPECT_EQ(out.stats.guarded_steps, static_cast<int>(plan.actions.size()));
  EXPECT_EQ(out.stats.guard_stops, 0);
  ASSERT_EQ(room.poses.size(), expected.size());
  for (size_t i = 0; i < plan.poses.size(); ++i) {
    EXPECT_TRUE(room.poses[i].p_WB.isApprox(plan.poses[i].p_WB, 1e-9)) << "after action " << i;
    EXPECT_NEAR(room.poses[i].yaw, plan.poses[i].yaw, 1e-9) << "after action " << i;
  }
  EXPECT_GT(room.pose().p_WB.x(), 0.5) << "it walked ahead";
  EXPECT_LT((Eigen::Vector2d(room.pose().p_WB.x(), room.pose().p_WB.y()) -
             Eigen::Vector2d(chosen->path.back().x(), chosen->path.back().y())).norm(),
            config.control.goal_tolerance + 1e-9)
      << "to the chosen path's end";

  // The runtime's record of what happened: one position per step (the start first), STOP.
  EXPECT_EQ(out.trajectory.steps, static_cast<int>(expected.size()));
  EXPECT_TRUE(out.trajectory.called_stop);
  EXPECT_EQ(out.trajectory.collisions, 0);
  ASSERT_EQ(out.trajectory.positions.size(), room.poses.size() + 1);
  EXPECT_TRUE(out.trajectory.positions.front().isApprox(start.start.p_WB));
  for (size_t i = 0; i < room.poses.size(); ++i) EXPECT_EQ(out.trajectory.positions[i + 1], room.poses[i].p_WB);
  EXPECT_EQ(out.yaws.size(), out.trajectory.positions.size());
  EXPECT_EQ(out.collided.size(), out.trajectory.positions.size());
  ASSERT_NE(out.map, nullptr);
  EXPECT_GT(out.map->size(), 0u) << "the map was built from the room's depth";

  // The transition log, between the episode's markers.
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text.rfind("=== episode seam-1 arm repair begins ===\n", 0), 0u) << text.substr(0, 200);
  const std::string end = "=== episode seam-1 arm repair ends: SUCCESS, " + std::to_string(expected.size()) +
                          " steps, 2 decisions, STOP ===\n";
  ASSERT_GE(text.size(), end.size());
  EXPECT_EQ(text.substr(text.size() - end.size()), end);
  // The shipped tree's nodes by their names in config/trees/navigate.xml.
  for (const char* transition : {"update_map IDLE -> SUCCESS", "propose_llm IDLE -> SUCCESS",
                                 "follow_path RUNNING -> SUCCESS", "call_stop IDLE -> SUCCESS"}) {
    EXPECT_NE(text.find(transition), std::string::npos) << transition;
  }
  std::filesystem::remove(log);
}

// Without a scene's knowledge (a robot has none) the components that need it are refused, naming
// the setting; the others build.
TEST(NavigationOnTheSeam, WithoutASceneOnlyTheOracleAndTheSemanticSegmenterAreRefused) {
  EXPECT_NO_THROW(makeComponents(loadConfig("", {"llm.high.provider=heuristic"}), noSecrets, nullptr, std::nullopt));
  for (const std::string set : {"llm.high.provider=oracle", "affordance.segmenter=semantic"}) {
    try {
      makeComponents(loadConfig("", {set}), noSecrets, nullptr, std::nullopt);
      ADD_FAILURE() << set << " built without a scene";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("needs the scene"), std::string::npos) << e.what();
    }
  }
  SceneKnowledge knowledge;
  knowledge.scene_id = "robot-room";
  knowledge.geodesic = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); };
  EXPECT_NO_THROW(makeComponents(loadConfig("", {"llm.high.provider=oracle"}), noSecrets, &knowledge, Eigen::Vector3d(1, 0, 0)));
  try {
    makeComponents(loadConfig("", {"affordance.segmenter=semantic"}), noSecrets, &knowledge, std::nullopt);
    ADD_FAILURE() << "a semantic segmenter without floor labels was built";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("scene robot-room has no objects labelled floor"), std::string::npos) << e.what();
  }
  knowledge.floor_labels = {3};
  EXPECT_NO_THROW(makeComponents(loadConfig("", {"affordance.segmenter=semantic"}), noSecrets, &knowledge, std::nullopt));
}

}  // namespace
}  // namespace aonav::executive
