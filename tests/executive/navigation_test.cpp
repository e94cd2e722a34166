// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/navigation.hpp"

#include <filesystem>
#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>

#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/resources.hpp"
#include "support/generated_episodes.hpp"

namespace aonav::executive {
namespace {

using testing::oneEpisode;

std::optional<std::string> none(const std::string&) { return std::nullopt; }

TEST(Navigation, EveryShippedTreeLoadsWithTheRegisteredNodes) {
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  const std::string* xml = resources::find("trees/navigate.xml");
  ASSERT_NE(xml, nullptr);
  factory.registerTreesFromText(*xml, "config/trees/navigate.xml");
  EXPECT_EQ(factory.mainTree(), "Navigate");
  auto bb = bt::Blackboard::create();
  const bt::Tree tree = factory.createTree(factory.mainTree(), bb);
  EXPECT_GT(tree.nodes().size(), 10u);
}

// At the decision cap the tree gives up safely: STOP where the robot is, so the episode ends with
// a stop (and VLN-CE's success counts it when the robot is near the goal).
TEST(Navigation, TheDecisionCapEndsTheEpisodeWithStop) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 4, 6.0, 9.0);
  const AonavConfig config = loadConfig("", {"sim.view_size=96", "executive.max_decisions=1"});
  const evaluation::EpisodeOutcome out = evaluation::runEpisode(episode, scene, config, none, "");
  EXPECT_EQ(out.stats.decisions, 1);
  EXPECT_EQ(out.stats.give_ups, 1);
  EXPECT_TRUE(out.trajectory.called_stop);
  EXPECT_EQ(out.tree_status, "SUCCESS");
}

// The observer hook: what judges a run sees every decision (after it is counted and recorded) and
// every executed action (with the poses before and after it); the runtime judges nothing itself.
class CountingObserver : public DecisionObserver {
 public:
  void onDecision(const StepProposal& proposal, NavigationContext& ctx) override {
    ++decisions;
    recorded_in_order = recorded_in_order && ctx.stats.decisions == decisions &&
                        static_cast<int>(ctx.decisions.size()) == decisions && ctx.decisions.back().decision == decisions &&
                        ctx.decisions.back().candidates.size() == proposal.candidates.size();
  }
  void onAction(Action action, const AgentPose& before, const AgentPose& after, NavigationContext& ctx) override {
    ++actions;
    stops += action == Action::kStop;
    before_is_current = before_is_current && ctx.actions == actions - 1 && before.p_WB == ctx.observation.agent.p_WB;
    moved += (after.p_WB - before.p_WB).norm();
  }
  int decisions = 0;
  int actions = 0;
  int stops = 0;
  double moved = 0.0;
  bool recorded_in_order = true;
  bool before_is_current = true;
};

TEST(Navigation, ObserversSeeEveryDecisionAndActionAndTheRuntimeJudgesNothing) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=96", "executive.max_decisions=3"});
  CountingObserver first, second;
  const evaluation::EpisodeOutcome out = evaluation::runEpisode(episode, scene, config, none, "", {&first, &second});
  ASSERT_GT(out.stats.decisions, 0);
  EXPECT_EQ(first.decisions, out.stats.decisions);
  EXPECT_EQ(second.decisions, out.stats.decisions);
  EXPECT_TRUE(first.recorded_in_order);
  // Every action the environment took, each once (an action after the episode's end adds no step).
  EXPECT_GE(first.actions, out.trajectory.steps);
  EXPECT_EQ(second.actions, first.actions);
  EXPECT_TRUE(first.before_is_current);
  if (out.trajectory.called_stop) {
    EXPECT_GE(first.stops, 1);
  }
  double path_length = 0.0;
  for (size_t i = 1; i < out.trajectory.positions.size(); ++i) {
    path_length += (out.trajectory.positions[i] - out.trajectory.positions[i - 1]).norm();
  }
  EXPECT_NEAR(first.moved, path_length, 1e-9);
  // Without a judge nothing is drawn (the runtime's stats hold no ground truth to assert on).
  EXPECT_GT(out.stats.candidates, 0);
  EXPECT_FALSE(out.first_choice_image.has_value());
}

// An episode's context on `robot`, started at its reset pose, with the components `settings` make.
struct EpisodeOn {
  EpisodeOn(Environment& robot, const std::vector<std::string>& settings, const std::string& episode_id)
      : config(loadConfig("", settings)),
        primary(makeComponents(config, none, nullptr, std::nullopt)),
        ctx(robot, config, primary, nullptr, {}) {
    EpisodeStart start;
    start.episode_id = episode_id;
    ctx.observation = robot.reset(start);
  }
  AonavConfig config;
  Components primary;
  NavigationContext ctx;
};

// Decisions left with nothing to follow (no candidate at all, or none usable) are the runtime's own
// count, with or without a judge: each episode's count is what its decision records say. Both
// sides of the count are exercised: the check arm holding unobserved space as an obstacle refuses
// every candidate of some decisions (counted), and under the shipped policy some decisions keep a
// usable candidate (not counted: a counter that counted every decision fails here).
TEST(Navigation, DecisionsWithoutAUsableCandidateAreCountedByTheRuntime) {
  const auto scene = sim::Scene::load("builtin:2");
  for (const std::string unknown : {"occupied", "blind_region"}) {
    const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=96", "executive.max_decisions=4",
                                               "safety.mode=check", "validator.unknown=" + unknown});
    int without_usable = 0, decisions = 0;
    for (unsigned seed = 1; seed <= 4; ++seed) {
      const evaluation::EpisodeOutcome out =
          evaluation::runEpisode(oneEpisode(*scene, seed, 3.0, 6.0), scene, config, none, "");
      int recorded = 0;
      for (const DecisionRecord& d : out.decisions) {
        recorded += std::none_of(d.candidates.begin(), d.candidates.end(), [](const ProposalCandidate& c) { return c.usable; });
      }
      EXPECT_EQ(out.stats.decisions_without_usable, recorded) << unknown << ", seed " << seed;
      without_usable += out.stats.decisions_without_usable;
      decisions += static_cast<int>(out.decisions.size());
    }
    if (unknown == "occupied") {
      EXPECT_GT(without_usable, 0) << "positive control: no decision was left without a usable candidate";
    } else {
      EXPECT_LT(without_usable, decisions) << "no decision kept a usable candidate: the count's other side is untested";
    }
  }
}

// A robot that is not the simulator: its pose, a step counter and the observation of both.
class PoseRobot : public Environment {
 public:
  AgentPose pose() const override { return pose_; }

 protected:
  Observation current() const {
    Observation o;
    o.agent = pose_;
    o.step = steps_;
    return o;
  }
  AgentPose pose_;
  int steps_ = 0;
};

// Forward moves 0.25 m along +x, except the second, which an obstacle stops (collided, no motion);
// it answers without a step once STOP has ended the episode.
class ScriptedRobot : public PoseRobot {
 public:
  Observation reset(const EpisodeStart& episode) override {
    started = episode.episode_id;
    pose_ = episode.start;
    return current();
  }
  StepResult step(Action action) override {
    StepResult r;
    if (!done_) {
      ++steps_;
      if (action == Action::kForward && steps_ != 2) pose_.p_WB.x() += 0.25;
      r.collided = action == Action::kForward && steps_ == 2;
      if (action == Action::kTurnLeft) pose_.yaw += 0.5;
      done_ = action == Action::kStop;
    }
    r.done = done_;
    r.observation = current();
    return r;
  }
  std::string started;

 private:
  bool done_ = false;
};

// The navigation context drives any implementation of common's Environment seam.
TEST(Navigation, TheContextDrivesAnEnvironmentThatIsNotTheSimulator) {
  const AonavConfig config = loadConfig("", {"llm.high.provider=heuristic"});
  Components primary = makeComponents(config, none, nullptr, std::nullopt);
  ScriptedRobot robot;
  CountingObserver observer;
  NavigationContext ctx(robot, config, primary, nullptr, {&observer});
  EpisodeStart start;
  start.episode_id = "r1";
  start.start.p_WB = Eigen::Vector3d(1, 2, 0);
  ctx.observation = robot.reset(start);
  EXPECT_EQ(robot.started, "r1");
  EXPECT_FALSE(ctx.act(Action::kForward).collided);
  EXPECT_TRUE(ctx.act(Action::kForward).collided);
  ctx.act(Action::kTurnLeft);
  EXPECT_FALSE(ctx.done);
  ctx.act(Action::kStop);
  EXPECT_TRUE(ctx.done);
  EXPECT_TRUE(ctx.stopped);
  ctx.act(Action::kForward);  // after the end: no step, nothing recorded for the trajectory
  EXPECT_EQ(ctx.actions, 5);
  EXPECT_EQ(ctx.yaws, (std::vector<double>{0.0, 0.0, 0.5, 0.5}));
  EXPECT_EQ(ctx.collided, (std::vector<bool>{false, true, false, false}));
  ASSERT_EQ(ctx.collision_positions.size(), 1u);
  EXPECT_TRUE(ctx.collision_positions[0].isApprox(Eigen::Vector3d(1.25, 2, 0)));
  EXPECT_TRUE(ctx.observation.agent.p_WB.isApprox(Eigen::Vector3d(1.25, 2, 0)));
  EXPECT_EQ(observer.actions, 5);
  EXPECT_EQ(observer.stops, 1);
  EXPECT_NEAR(observer.moved, 0.25, 1e-12);
  EXPECT_TRUE(observer.before_is_current);
}

// A view seen from 5 km away lies outside the 0.05 m map's addressable volume (+-1638 m): its
// insertion throws. The catch boundary lets the tree go on, so the map must refuse every later use:
// a retry or the fallback Propose would otherwise judge candidates on a map missing that
// observation (or, with several origins, holding part of it).
TEST(Navigation, AFailedMapInsertionPoisonsTheMapForTheRestOfTheEpisode) {
  ScriptedRobot robot;
  EpisodeOn episode(robot, {"llm.high.provider=heuristic"}, "far");
  NavigationContext& ctx = episode.ctx;
  ObservationView view;
  view.intrinsics = CameraIntrinsics::fromHfov(8, 8, M_PI / 2);
  view.depth = DepthImage(8, 8, 1, 2.0f);
  view.X_WC.translation() = Eigen::Vector3d(5000, 0, 1);
  ctx.observation.views = {view};
  ctx.startMapUpdate();
  EXPECT_ANY_THROW(ctx.awaitMap());
  EXPECT_FALSE(ctx.map_error.empty());
  for (int attempt = 0; attempt < 2; ++attempt) {
    try {
      ctx.awaitMap();
      ADD_FAILURE() << "the map of a failed insertion was handed out";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find("the map is incomplete"), std::string::npos) << e.what();
    }
  }
  ctx.observation.views.clear();
  ctx.observation.step = 1;
  EXPECT_ANY_THROW(ctx.updateMap());  // a later observation is not inserted into it either
}

// A Propose that returns FAILURE without throwing (here: no fallback components) drops the
// earlier decision's proposal, so a tree that ignores the FAILURE cannot follow a stale path.
TEST(Navigation, AFailingProposeNeverLeavesTheEarlierProposalBehind) {
  ScriptedRobot robot;
  EpisodeOn episode(robot, {"llm.high.provider=heuristic"}, "stale");
  NavigationContext& ctx = episode.ctx;
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  factory.registerTreesFromText(
      "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"T\">\n<Propose provider=\"fallback\"/>\n</BehaviorTree>\n</root>",
      "stale.xml");
  auto blackboard = bt::Blackboard::create();
  blackboard->set<NavigationContext*>("ctx", &ctx);
  blackboard->set<SharedProposal>("proposal", std::make_shared<const StepProposal>());
  bt::Tree tree = factory.createTree("T", blackboard);
  EXPECT_EQ(tree.tickOnce(), bt::NodeStatus::kFailure);
  EXPECT_EQ(blackboard->get<SharedProposal>("proposal").value_or(nullptr), nullptr);
}

// A robot that moves exactly as the controller's ideal model: FORWARD 0.25 m along its yaw, TURN
// 15 deg. It never reports a collision (its navmesh lets it through anything).
class IdealRobot : public PoseRobot {
 public:
  Observation reset(const EpisodeStart& episode) override {
    pose_ = episode.start;
    return current();
  }
  StepResult step(Action action) override {
    StepResult r;
    ++steps_;
    if (action == Action::kForward) pose_.p_WB += 0.25 * Eigen::Vector3d(std::cos(pose_.yaw), std::sin(pose_.yaw), 0);
    if (action == Action::kTurnLeft) pose_.yaw += 15.0 * kPi / 180.0;
    if (action == Action::kTurnRight) pose_.yaw -= 15.0 * kPi / 180.0;
    r.done = action == Action::kStop;
    r.observation = current();
    return r;
  }
};

// Issue 24: the ideal robot deferring its images (Environment::stepDeferred) and rendering them on
// request: one depth pixel holding the step it was rendered at, counted.
class DeferringRobot : public IdealRobot {
 public:
  StepResult step(Action action) override {
    StepResult r = stepDeferred(action);
    r.observation = observe();
    r.images_deferred = false;
    return r;
  }
  StepResult stepDeferred(Action action) override {
    StepResult r = IdealRobot::step(action);
    r.observation.views.resize(1);  // the camera, no image
    r.images_deferred = true;
    return r;
  }
  Observation observe() override {
    ++renders;
    Observation o = current();
    o.step += wrong_step;
    o.views.resize(1);
    o.views[0].depth = DepthImage(1, 1, 1, static_cast<float>(o.step));
    return o;
  }
  int renders = 0;
  int wrong_step = 0;  ///< a broken robot answers for another step
};

// Reads the images of the observation before each action (as a capturing judge does).
class ImageReader : public DecisionObserver {
 public:
  ImageReader() : DecisionObserver(/*images_before_action=*/true) {}
  void onDecision(const StepProposal&, NavigationContext&) override {}
  void onAction(Action, const AgentPose& before, const AgentPose&, NavigationContext& ctx) override {
    const Observation& o = ctx.observation;
    complete = complete && !ctx.images_pending && o.agent.yaw == before.yaw && !o.views.empty() &&
               !o.views[0].depth.empty() && o.views[0].depth.at(0, 0) == static_cast<float>(o.step);
    ++actions;
  }
  int actions = 0;
  bool complete = true;
};

// The images of a TURN followed by another action are never asked for; whatever reads images gets
// those of the pose the robot stands at, asked once; an observer that reads them before an action
// gets them before the robot moves.
TEST(Navigation, ImagesAreAskedForOnlyWhenReadAndAreThoseOfThePoseTheRobotStandsAt) {
  DeferringRobot robot;
  EpisodeOn episode(robot, {"llm.high.provider=heuristic"}, "lazy");
  NavigationContext& ctx = episode.ctx;
  const double turned = 15.0 * kPi / 180.0 + 15.0 * kPi / 180.0;
  ctx.act(Action::kTurnLeft);
  ctx.act(Action::kTurnLeft);
  EXPECT_EQ(robot.renders, 0) << "no image of the turns was read";
  EXPECT_TRUE(ctx.images_pending);
  EXPECT_TRUE(ctx.observation.views.at(0).depth.empty()) << "the cameras only, never an earlier pose's images";
  EXPECT_EQ(ctx.observation.agent.yaw, turned);
  const Observation& seen = ctx.observed();
  EXPECT_EQ(robot.renders, 1);
  EXPECT_FALSE(ctx.images_pending);
  EXPECT_EQ(seen.step, 2);
  EXPECT_EQ(seen.agent.yaw, turned);
  EXPECT_EQ(seen.views.at(0).depth.at(0, 0), 2.0f) << "the images of step 2";
  ctx.observed();
  EXPECT_EQ(robot.renders, 1) << "asked once per step";

  DeferringRobot watched;
  ImageReader reader;
  EpisodeOn with_reader(watched, {"llm.high.provider=heuristic"}, "watched");
  NavigationContext ctx2(watched, with_reader.config, with_reader.primary, nullptr, {&reader});
  ctx2.observation = watched.observe();  // the start's, with its images
  for (const Action a : {Action::kTurnLeft, Action::kTurnLeft, Action::kForward}) ctx2.act(a);
  EXPECT_EQ(reader.actions, 3);
  EXPECT_TRUE(reader.complete) << "the observer read the images of the pose before each action";
  EXPECT_EQ(watched.renders, 3) << "the reset's and those before the second and third actions";
}

// Fail closed: images that do not belong to the observation's step are refused (the run aborts),
// never taken as the current ones.
TEST(NavigationDeathTest, ImagesOfAnotherStepAreNeverTakenForTheCurrentOnes) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        DeferringRobot robot;
        EpisodeOn episode(robot, {"llm.high.provider=heuristic"}, "broken");
        episode.ctx.act(Action::kTurnLeft);
        robot.wrong_step = 1;  // it answers as if it had taken one more step
        episode.ctx.observed();
      },
      "observe");
}

// An observed room: floor and ceiling points (z = -0.01 and 2.01) every 2 cm over [-1, 4] x [-1, 1]
// and its four walls, seen from three places 1.25 m up, and, when `post`, a 5 cm post at x = 2,
// y = 0 up to 1 m.
void observeRoom(perception::OccupancyMapBuilder& map, bool post, double post_x = 2.0) {
  std::vector<Eigen::Vector3f> points;
  for (double x = -1.0; x <= 4.0; x += 0.02) {
    for (double y = -1.0; y <= 1.0; y += 0.02) {
      points.emplace_back(x, y, -0.01f);
      points.emplace_back(x, y, 2.01f);  // a ceiling, so that the air up to it is observed too
    }
  }
  // Walls, so that rays leave every origin level too (depth views cover every direction within
  // their frustums; a point cloud only the directions of its points).
  for (double z = 0.0; z <= 2.0; z += 0.02) {
    for (double x = -1.0; x <= 4.0; x += 0.02) {
      points.emplace_back(x, -1.0f, z);
      points.emplace_back(x, 1.0f, z);
    }
    for (double y = -1.0; y <= 1.0; y += 0.02) {
      points.emplace_back(-1.0f, y, z);
      points.emplace_back(4.0f, y, z);
    }
  }
  if (post) {
    for (double x = post_x - 0.02; x <= post_x + 0.02; x += 0.01) {
      for (double z = 0.0; z <= 1.0; z += 0.02) points.emplace_back(x, 0.0f, z);
    }
  }
  for (const Eigen::Vector3d& origin : {Eigen::Vector3d(0, 0, 1.25), Eigen::Vector3d(3, 0, 1.25), Eigen::Vector3d(1.5, 0.8, 1.25)}) {
    map.insertPointCloud(points, origin);
  }
}

// A proposal whose chosen candidate (id 1, usable) runs straight along +x from the origin to `x`.
SharedProposal straightAheadTo(double x) {
  ProposalCandidate chosen;
  chosen.id = 1;
  chosen.usable = true;
  chosen.path = {{0, 0, 0}, {x, 0, 0}};
  auto proposal = std::make_shared<StepProposal>();
  proposal->candidates = {chosen};
  proposal->choice.candidate = 1;
  return proposal;
}

// Ticks the tree of the one node `leaf` (its XML element) on `ctx` until it is not RUNNING (at most
// 100 ticks), with `proposal` on the default key "proposal" of `blackboard` (which holds what the
// tree wrote when it returns) and the context's current proposal, as a Propose would leave them.
bt::NodeStatus tickLeaf(NavigationContext& ctx, const std::string& leaf, const SharedProposal& proposal,
                        const bt::Blackboard::Ptr& blackboard) {
  ctx.current_proposal = proposal.get();
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  factory.registerTreesFromText(
      "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"T\">\n" + leaf + "\n</BehaviorTree>\n</root>", "leaf.xml");
  blackboard->set<NavigationContext*>("ctx", &ctx);
  blackboard->set<SharedProposal>("proposal", proposal);
  bt::Tree tree = factory.createTree("T", blackboard);
  ctx.tree = &tree;
  bt::NodeStatus status = bt::NodeStatus::kRunning;
  for (int tick = 0; tick < 100 && status == bt::NodeStatus::kRunning; ++tick) status = tree.tickOnce();
  ctx.tree = nullptr;
  return status;
}

// Issue 22, items 1 and 7: FollowPath proves every action on the live map from the pose the robot
// really has, stops before the first it cannot prove (here a post the chosen path runs into), and
// FAILS, so that the tree re-observes: a guarded stop is never reported as a finished path. In the
// same room without the post it follows the path to its end and succeeds (negative control); in the
// off arm there is no guard, and it runs into the post.
TEST(Navigation, FollowPathStopsBeforeAnUnprovenActionAndFails) {
  for (const std::string arm : {"repair", "repair-no-post", "off"}) {
    const bool post = arm != "repair-no-post";
    IdealRobot robot;
    EpisodeOn episode(robot, {"llm.high.provider=heuristic", std::string("safety.mode=") + (arm == "off" ? "off" : "repair")},
                      "guard");
    NavigationContext& ctx = episode.ctx;
    observeRoom(ctx.map, post);
    const bt::NodeStatus status = tickLeaf(ctx, "<FollowPath/>", straightAheadTo(3.0), bt::Blackboard::create());
    const double x = ctx.observation.agent.p_WB.x();
    if (arm == "repair") {
      EXPECT_EQ(status, bt::NodeStatus::kFailure) << "a guarded stop is a FAILURE";
      EXPECT_EQ(ctx.stats.guard_stops, 1);
      EXPECT_EQ(ctx.stats.guarded_steps, ctx.actions + 1) << "every action was guarded, the refused one too";
      // The body (radius 0.1, plus the contact margin) stops short of the post's face at x = 1.975.
      EXPECT_LE(x + 0.1, 1.975);
      EXPECT_GE(x, 1.975 - 0.1 - 0.25 - 0.05) << "it went as far as the map proves";
    } else if (arm == "repair-no-post") {
      EXPECT_EQ(status, bt::NodeStatus::kSuccess);
      EXPECT_EQ(ctx.stats.guard_stops, 0);
      EXPECT_GT(ctx.stats.guarded_steps, 10);
      EXPECT_NEAR(x, 3.0, 0.125);
    } else {
      EXPECT_EQ(status, bt::NodeStatus::kSuccess);
      EXPECT_EQ(ctx.stats.guarded_steps, 0) << "the off arm runs raw paths unguarded";
      EXPECT_NEAR(x, 3.0, 0.125) << "and so through the post";
    }
  }
}

// safety.provisional: a provisional path is followed while the guard proves each action, as any
// other; where the guard stops it after the robot advanced, the horizon is reached and FollowPath
// SUCCEEDS (the tree decides again from there, no recovery), its decision's record saying so. Stopped
// before any FORWARD (the post right ahead), the path gave nothing: FAILURE, as for any path.
TEST(Navigation, AProvisionalPathEndsWhereTheGuardStopsItAndFailsOnlyWhenItGaveNothing) {
  for (const double post_x : {2.0, 0.3}) {
    IdealRobot robot;
    EpisodeOn episode(robot, {"llm.high.provider=heuristic", "safety.mode=repair", "safety.provisional=true"},
                      "horizon");
    NavigationContext& ctx = episode.ctx;
    observeRoom(ctx.map, true, post_x);
    auto proposal = std::make_shared<StepProposal>(*straightAheadTo(3.0));
    proposal->candidates[0].safety = "provisional";
    proposal->candidates[0].provisional = true;
    ctx.decisions.emplace_back();
    ctx.decisions.back().choice = 1;
    const bt::NodeStatus status = tickLeaf(ctx, "<FollowPath/>", proposal, bt::Blackboard::create());
    const double x = ctx.observation.agent.p_WB.x();
    EXPECT_EQ(ctx.stats.guard_stops, 1) << post_x;
    EXPECT_LE(x + 0.1, post_x - 0.025) << "the guard stops it short of the post";
    EXPECT_EQ(ctx.decisions.back().follow, "guard_stop");
    EXPECT_EQ(ctx.decisions.back().followed, ctx.actions);
    if (post_x == 2.0) {
      EXPECT_EQ(status, bt::NodeStatus::kSuccess) << "the horizon reached";
      EXPECT_EQ(ctx.stats.provisional_horizons, 1);
      EXPECT_GT(x, 1.0) << "it went as far as the map proves";
    } else {
      EXPECT_EQ(status, bt::NodeStatus::kFailure) << "nothing gained";
      EXPECT_EQ(ctx.stats.provisional_horizons, 0);
      EXPECT_NEAR(x, 0.0, 1e-9);
    }
  }
  // Turns are no advance: a path that turns (15 degrees) before its first FORWARD, which the post
  // right ahead blocks, gave nothing.
  {
    IdealRobot robot;
    EpisodeOn episode(robot, {"llm.high.provider=heuristic", "safety.mode=repair", "safety.provisional=true"},
                      "turn");
    NavigationContext& ctx = episode.ctx;
    observeRoom(ctx.map, true, 0.3);
    auto proposal = std::make_shared<StepProposal>(*straightAheadTo(3.0));
    proposal->candidates[0].path = {{0, 0, 0}, {3.0, 0.8, 0}};
    proposal->candidates[0].safety = "provisional";
    proposal->candidates[0].provisional = true;
    ctx.decisions.emplace_back();
    EXPECT_EQ(tickLeaf(ctx, "<FollowPath/>", proposal, bt::Blackboard::create()), bt::NodeStatus::kFailure);
    EXPECT_GE(ctx.actions, 1) << "control: it turned first";
    EXPECT_EQ(ctx.decisions.back().follow, "guard_stop");
    EXPECT_EQ(ctx.decisions.back().followed, ctx.actions);
    EXPECT_NEAR(ctx.observation.agent.p_WB.x(), 0.0, 1e-9);
    EXPECT_EQ(ctx.stats.provisional_horizons, 0);
  }
  // Control: followed to its end, the record says completed.
  IdealRobot robot;
  EpisodeOn episode(robot, {"llm.high.provider=heuristic", "safety.mode=repair", "safety.provisional=true"}, "end");
  observeRoom(episode.ctx.map, false);
  episode.ctx.decisions.emplace_back();
  EXPECT_EQ(tickLeaf(episode.ctx, "<FollowPath/>", straightAheadTo(1.0), bt::Blackboard::create()),
            bt::NodeStatus::kSuccess);
  EXPECT_EQ(episode.ctx.decisions.back().follow, "completed");
  EXPECT_EQ(episode.ctx.decisions.back().followed, episode.ctx.actions);
  EXPECT_GT(episode.ctx.actions, 2);
}

// FollowPath reads the proposal on its port: wired to a key no node writes, it fails closed (no
// action, no guard) with an error naming the node, the port and the key, although a proposal it
// could follow lies on the default key; wired to that key, the same setup moves (positive control).
TEST(NavigationPorts, FollowPathWiredToAKeyNobodyWritesFailsClosedNamingNodePortAndKey) {
  for (const std::string key : {"nobody", "proposal"}) {
    IdealRobot robot;
    EpisodeOn episode(robot, {"llm.high.provider=heuristic"}, "wiring");
    NavigationContext& ctx = episode.ctx;
    observeRoom(ctx.map, false);
    const auto blackboard = bt::Blackboard::create();
    const bt::NodeStatus status =
        tickLeaf(ctx, "<FollowPath name=\"go\" proposal=\"{" + key + "}\"/>", straightAheadTo(1.0), blackboard);
    if (key == "proposal") {
      EXPECT_EQ(status, bt::NodeStatus::kSuccess);
      EXPECT_GT(ctx.actions, 0);
      EXPECT_TRUE(blackboard->has("guard")) << "the guard's verdict is on FollowPath's default output key";
      EXPECT_TRUE(blackboard->get<planning::GuardedAction>("guard")->proven());
      continue;
    }
    EXPECT_EQ(status, bt::NodeStatus::kFailure);
    EXPECT_EQ(ctx.actions, 0) << "no motion";
    EXPECT_EQ(ctx.stats.guarded_steps, 0);
    EXPECT_FALSE(blackboard->has("guard"));
    const std::string error = blackboard->get<std::string>(bt::kLastErrorKey).value_or("");
    for (const char* needle : {"\"go\"", "(FollowPath)", "port proposal", "\"nobody\"", "unset"}) {
      EXPECT_NE(error.find(needle), std::string::npos) << needle << ": " << error;
    }
  }
}

// Review of 2ef6ab8: with one key per node, a recovery that clears only its own key (another key,
// or a SubTree's scope) left the decision's proposal on the key FollowPath reads, and FollowPath
// followed it from the turned pose, unvalidated. Only the context's current proposal is followed: after
// the recovery nothing moves the robot forward, on either key wiring; without the recovery it follows.
TEST(NavigationPorts, AProposalARecoveryDroppedIsNeverFollowedFromAnotherKey) {
  for (const std::string wiring : {"same-key", "other-key", "no-recovery"}) {
    IdealRobot robot;
    EpisodeOn episode(robot, {"llm.high.provider=heuristic"}, "stale-key");
    NavigationContext& ctx = episode.ctx;
    observeRoom(ctx.map, false);
    const std::string recovery = wiring == "no-recovery" ? ""
                                 : wiring == "same-key"  ? "<TurnAndReobserve degrees=\"15\"/>"
                                                         : "<TurnAndReobserve degrees=\"15\" proposal=\"{other}\"/>";
    const auto blackboard = bt::Blackboard::create();
    const bt::NodeStatus status =
        tickLeaf(ctx, "<Sequence>" + recovery + "<FollowPath/></Sequence>", straightAheadTo(1.0), blackboard);
    if (wiring == "no-recovery") {
      EXPECT_EQ(status, bt::NodeStatus::kSuccess);
      EXPECT_GT(robot.pose().p_WB.x(), 0.5) << "the current proposal is followed";
      continue;
    }
    EXPECT_EQ(status, bt::NodeStatus::kFailure) << wiring;
    EXPECT_NEAR(robot.pose().p_WB.x(), 0.0, 1e-9) << wiring << ": no FORWARD after the recovery";
    EXPECT_EQ(ctx.stats.guarded_steps, 0) << wiring;
  }
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

std::string treeFile(const std::string& name, const std::string& body) {
  const std::string file = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(file) << "<root BTCPP_format=\"4\" main_tree_to_execute=\"Navigate\">\n<BehaviorTree ID=\"Navigate\">\n"
                      << body << "\n</BehaviorTree>\n</root>\n";
  return file;
}

// A typo in provider="..." used to run the primary model silently.
TEST(Navigation, AnUnknownProposeProviderIsALoadTimeErrorNamingFileLineNodeAndValidValues) {
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  factory.registerTreesFromText(
      "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"T\">\n<Sequence>\n<Propose name=\"ask\" provider=\"fallbak\"/>\n"
      "</Sequence>\n</BehaviorTree>\n</root>",
      "my_tree.xml");
  try {
    factory.createTree("T");
    ADD_FAILURE() << "the typo was accepted";
  } catch (const bt::TreeError& e) {
    const std::string what = e.what();
    for (const char* needle : {"my_tree.xml", "line 4", "\"ask\"", "fallbak", "primary, fallback"}) {
      EXPECT_NE(what.find(needle), std::string::npos) << needle << ": " << what;
    }
  }
  bt::BehaviorTreeFactory ok;
  registerNavigationNodes(ok);
  ok.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><Propose provider="primary"/>
      <Propose provider="fallback"/><Propose provider="{chosen}"/><Propose/></Sequence></BehaviorTree></root>)", "ok.xml");
  EXPECT_NO_THROW(ok.createTree("T"));
}

TEST(Navigation, ARunawayTreeEndsTheEpisodeWithAnErrorNamingTheKey) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 4, 3.0, 6.0);
  const std::string tree = treeFile("aonav_runaway.xml", R"(<Sequence><UpdateMap/>
    <RetryUntilSuccessful num_attempts="-1"><AlwaysFailure/></RetryUntilSuccessful></Sequence>)");
  const AonavConfig config = loadConfig("", {"sim.view_size=64", "executive.tree=" + tree, "executive.max_ticks_per_step=2000"});
  try {
    evaluation::runEpisode(episode, scene, config, none, "");
    ADD_FAILURE() << "the runaway tree ended normally";
  } catch (const bt::TreeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("executive.max_ticks_per_step"), std::string::npos) << what;
    EXPECT_NE(what.find("aonav_runaway.xml"), std::string::npos) << what;
    EXPECT_NE(what.find("more than 2000 node ticks"), std::string::npos) << what;
  }
}

// Steps renew the budget: the shipped tree runs a whole episode on a budget far below its total ticks.
TEST(Navigation, TheShippedTreeNeedsFewTicksPerStep) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"sim.view_size=64", "executive.max_decisions=3", "executive.max_ticks_per_step=100"});
  const evaluation::EpisodeOutcome out = evaluation::runEpisode(episode, scene, config, none, "");
  EXPECT_GT(out.trajectory.steps, 5);
  EXPECT_NE(out.tree_status, "RUNNING");
}

// A tree that proposes again and again without acting or checking the cap: each decision is a step,
// but past executive.max_decisions the episode ends (it used to run 100000 decisions).
TEST(Navigation, ATreeThatKeepsProposingEndsAtTheDecisionCap) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 4, 3.0, 6.0);
  const std::string tree = treeFile("aonav_proposer.xml", R"(<KeepRunningUntilFailure><Sequence><UpdateMap/>
    <Propose/></Sequence></KeepRunningUntilFailure>)");
  const AonavConfig config = loadConfig("", {"sim.view_size=64", "executive.tree=" + tree, "executive.max_decisions=3"});
  const auto t0 = std::chrono::steady_clock::now();
  const evaluation::EpisodeOutcome out = evaluation::runEpisode(episode, scene, config, none, "");
  EXPECT_EQ(out.stats.decisions, 4) << "cut one decision after the cap";
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
}

TEST(Navigation, MisspeltOrOutOfRangePortsOfTheNavigationNodesAreLoadTimeErrors) {
  auto message = [](const std::string& node) {
    bt::BehaviorTreeFactory factory;
    registerNavigationNodes(factory);
    try {
      factory.registerTreesFromText("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\">" + node + "</BehaviorTree></root>", "t.xml");
      factory.createTree("T");
    } catch (const bt::TreeError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"(<Propose provder="fallback"/>)").find("provder"), std::string::npos);
  EXPECT_NE(message(R"(<CheckProgress window="0"/>)").find("window = 0"), std::string::npos);
  EXPECT_NE(message(R"(<CheckProgress min_distance="-1"/>)").find("min_distance"), std::string::npos);
  EXPECT_NE(message(R"(<TurnAndReobserve degrees="1e300"/>)").find("degrees"), std::string::npos);
  EXPECT_NE(message(R"(<GiveUp now="yes"/>)").find("\"now\""), std::string::npos);
  EXPECT_EQ(message(R"(<Sequence><CheckProgress window="4" min_distance="0.5"/><TurnAndReobserve degrees="180"/></Sequence>)"), "");
}

// The tree is built when the configuration is loaded: `aonav config --print` and every command
// refuse a bad tree before an episode starts.
TEST(Navigation, TheConfiguredTreeIsCheckedWhenTheConfigurationIsLoaded) {
  const std::string tree = treeFile("aonav_typo_tree.xml", R"(<Propose provider="fallbak"/>)");
  try {
    loadConfig("", {"executive.tree=" + tree});
    ADD_FAILURE() << "loaded";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("aonav_typo_tree.xml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fallbak"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadConfig("", {"executive.max_tree_nodes=5"}), InvalidArgument) << "the shipped tree has 25 nodes";
}

// The shipped tree with every data port remapped to other keys (proposal -> {p2}, guard -> {g2})
// runs the same episode: the same decisions, actions and transitions (times aside) as with the
// ports' default keys.
std::string withoutTimes(const std::string& file) {
  std::ifstream in(file);
  std::string line, out;
  while (std::getline(in, line)) {
    const size_t cut = line.find("]: ");
    out += (line.rfind('[', 0) == 0 && cut != std::string::npos ? line.substr(cut + 3) : line) + "\n";
  }
  return out;
}

TEST(NavigationPorts, ATreeThatRenamesThePortKeysRunsTheSameEpisode) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig shipped = loadConfig(
      "", {"llm.high.provider=oracle", "sim.view_size=96", "executive.max_decisions=4", "repair.time_budget=10"});
  AonavConfig renamed = shipped;
  for (const std::string node : {"<Propose ", "<StopChosen ", "<HasSafeCandidate ", "<FollowPath ", "<TurnAndReobserve "}) {
    const std::string wired = node + (node == "<FollowPath " ? "guard=\"{g2}\" " : "") + "proposal=\"{p2}\" ";
    for (size_t at = renamed.tree_xml.find(node); at != std::string::npos; at = renamed.tree_xml.find(node, at + wired.size())) {
      renamed.tree_xml.replace(at, node.size(), wired);
    }
  }
  renamed.tree_source = "renamed.xml";
  size_t remapped = 0;
  for (size_t at = renamed.tree_xml.find("\"{p2}\""); at != std::string::npos; at = renamed.tree_xml.find("\"{p2}\"", at + 1)) {
    ++remapped;
  }
  ASSERT_EQ(remapped, 7u) << "both Proposes, StopChosen, HasSafeCandidate, FollowPath, both recoveries:\n" << renamed.tree_xml;
  const std::string log = (std::filesystem::temp_directory_path() / "aonav_ports_shipped.log").string();
  const std::string renamed_log = (std::filesystem::temp_directory_path() / "aonav_ports_renamed.log").string();
  std::filesystem::remove(log);
  std::filesystem::remove(renamed_log);
  const evaluation::EpisodeOutcome a = evaluation::runEpisode(episode, scene, shipped, none, log);
  const evaluation::EpisodeOutcome b = evaluation::runEpisode(episode, scene, renamed, none, renamed_log);
  ASSERT_GT(a.stats.decisions, 0);
  ASSERT_GT(a.stats.guarded_steps, 0) << "the episode follows paths, so the proposal reaches FollowPath";
  EXPECT_EQ(b.tree_status, a.tree_status);
  EXPECT_EQ(b.stats.decisions, a.stats.decisions);
  EXPECT_EQ(b.stats.guarded_steps, a.stats.guarded_steps);
  EXPECT_EQ(b.stats.guard_stops, a.stats.guard_stops);
  EXPECT_EQ(b.stats.recoveries, a.stats.recoveries);
  EXPECT_EQ(b.trajectory.steps, a.trajectory.steps);
  EXPECT_EQ(b.trajectory.called_stop, a.trajectory.called_stop);
  EXPECT_EQ(b.trajectory.positions, a.trajectory.positions);
  ASSERT_EQ(b.decisions.size(), a.decisions.size());
  for (size_t i = 0; i < a.decisions.size(); ++i) {
    EXPECT_EQ(b.decisions[i].choice, a.decisions[i].choice) << "decision " << i + 1;
    EXPECT_EQ(b.decisions[i].provider, a.decisions[i].provider);
    EXPECT_EQ(b.decisions[i].step, a.decisions[i].step);
    EXPECT_EQ(b.decisions[i].candidates.size(), a.decisions[i].candidates.size());
  }
  const std::string shipped_lines = withoutTimes(log);
  EXPECT_NE(shipped_lines.find("follow_path"), std::string::npos);
  EXPECT_EQ(withoutTimes(renamed_log), shipped_lines);
}

}  // namespace
}  // namespace aonav::executive
