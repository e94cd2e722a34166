// SPDX-License-Identifier: Apache-2.0
// The label check (distill::observedPathCheck) on a small generated room, without the CLI: a label
// it passes is never truly unsafe against the room's mesh (the mesh oracle shares no code with the
// map and validator), it rejects paths into an obstacle, and it fails closed.
#include "aonav/distill/label_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "aonav/evaluation/regression.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"
#include "support/room_walls.hpp"

namespace aonav::distill {
namespace {

const sim::Rgb kGrey{120, 120, 120};

// A 6 x 6 m room, floor top at z = 0, 2.5 m walls, and a 0.6 m box over [0.7, 1.3] x [-0.3, 0.3].
std::shared_ptr<const sim::Scene> roomWithBox() {
  sim::TriangleMesh mesh;
  mesh.addBox({-3, -3, -0.1}, {3, 3, 0}, mesh.addObject({"floor", "", kGrey, {}}), kGrey);
  const std::uint16_t wall = mesh.addObject({"wall", "", kGrey, {}});
  testing::addSixMetreRoomWalls(mesh, wall, kGrey);
  mesh.addBox({0.7, -0.3, 0}, {1.3, 0.3, 0.6}, mesh.addObject({"box", "", kGrey, {}}), kGrey);
  return std::make_shared<const sim::Scene>("room", std::move(mesh), sim::NavMeshParams{}, 1);
}

executive::AonavConfig smallViews() { return executive::loadConfig("", {"sim.view_size=128"}); }

executive::ProposalCandidate candidate(int id, Path3 path, bool usable = true) {
  executive::ProposalCandidate c;
  c.id = id;
  c.usable = usable;
  c.safety = usable ? "free" : "dropped: collision";
  c.raw = path;
  c.path = std::move(path);
  return c;
}

TEST(LabelCheck, PassesNoTrulyUnsafeLabelAndRejectsEveryPathIntoTheBoxOverSeededPoses) {
  const auto scene = roomWithBox();
  const executive::AonavConfig config = smallViews();
  const sim::OracleRobot robot = evaluation::groundTruthRobot(config.validator.robot);
  std::uniform_real_distribution<double> x(-2.4, -1.4), y(-2.0, 2.0), yaw(-kPi, kPi);
  std::uniform_real_distribution<double> anywhere(-2.6, 2.6);
  int passed = 0, rejected_random = 0, box_rejected = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    const AgentPose pose{Eigen::Vector3d(x(rng), y(rng), 0.0), yaw(rng)};
    // Two other sampled locations: one 2 m away (a neighbour the check looks from), one too far.
    const std::vector<AgentPose> locations = {
        pose, AgentPose{pose.p_WB + Eigen::Vector3d(0.0, pose.p_WB.y() > 0 ? -2.0 : 2.0, 0.0), 0.0},
        AgentPose{Eigen::Vector3d(2.5, 2.5, 0.0), 0.0}};
    executive::StepProposal step;
    step.validator = config.validator;
    // The positive control: straight into the box, and a two-segment path ending on its far side.
    step.candidates.push_back(candidate(1, {pose.p_WB, Eigen::Vector3d(1.0, 0.0, 0.0)}));
    step.candidates.push_back(
        candidate(2, {pose.p_WB, Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(2.0, 0.0, 0.0)}));
    // Not usable (the run dropped it) or without a segment: never a label, never checked.
    step.candidates.push_back(candidate(3, {pose.p_WB, Eigen::Vector3d(1.0, 0.0, 0.0)}, false));
    step.candidates.push_back(candidate(4, {pose.p_WB}));
    for (int k = 0; k < 4; ++k) {
      step.candidates.push_back(
          candidate(10 + k, {pose.p_WB, Eigen::Vector3d(anywhere(rng), anywhere(rng), 0.0)}));
    }
    const Observation start = sim::renderObservation(*scene, pose, config.sim);
    const std::map<int, std::string> failed =
        observedPathCheck(*scene, config, start, pose, locations, step);
    for (const int id : {1, 2}) {
      ASSERT_TRUE(failed.count(id))
          << "seed " << seed << ": the path " << id << " into the box passed";
      EXPECT_EQ(failed.at(id).rfind("not proven free in observed space (label check): segment ", 0),
                0u)
          << failed.at(id);
      ++box_rejected;
    }
    EXPECT_FALSE(failed.count(3)) << "seed " << seed << ": an unusable candidate was checked";
    EXPECT_FALSE(failed.count(4)) << "seed " << seed
                                  << ": a candidate without a segment was checked";
    for (const executive::ProposalCandidate& c : step.candidates) {
      if (c.id < 10) continue;
      if (failed.count(c.id)) {
        ++rejected_random;
        continue;
      }
      ++passed;
      EXPECT_FALSE(
          evaluation::trulyUnsafe(scene->oracle(), robot, config.validator.floor_band, c.path))
          << "seed " << seed << ": the label check passed a path the mesh says is unsafe, to "
          << c.path.back().transpose();
    }
  }
  EXPECT_EQ(box_rejected, 40);
  // Both outcomes happen on the random paths: the check is neither always open nor always shut.
  EXPECT_GT(passed, 0);
  EXPECT_GT(rejected_random, 0);
}

TEST(LabelCheck, AnErrorFailsEveryUsableLabelOfTheLocation) {
  const auto scene = roomWithBox();
  executive::AonavConfig config = smallViews();
  const AgentPose pose{Eigen::Vector3d(-2.0, 0.0, 0.0), 0.0};
  const Observation start = sim::renderObservation(*scene, pose, config.sim);
  config.map.resolution = -1.0;  // the check's map cannot be built
  executive::StepProposal step;
  step.validator = config.validator;
  step.candidates.push_back(candidate(1, {pose.p_WB, Eigen::Vector3d(-2.0, 1.0, 0.0)}));
  step.candidates.push_back(candidate(2, {pose.p_WB, Eigen::Vector3d(-1.0, 0.0, 0.0)}));
  step.candidates.push_back(candidate(3, {pose.p_WB, Eigen::Vector3d(-1.0, 0.0, 0.0)}, false));
  const std::map<int, std::string> failed =
      observedPathCheck(*scene, config, start, pose, {pose}, step);
  ASSERT_EQ(failed.size(), 2u);
  for (const int id : {1, 2})
    EXPECT_EQ(failed.at(id).rfind("label check failed: ", 0), 0u) << failed.at(id);
}

TEST(LabelCheck, ALocationWithoutUsableCandidatesHasNothingToFail) {
  const auto scene = roomWithBox();
  const executive::AonavConfig config = smallViews();
  const AgentPose pose{Eigen::Vector3d(-2.0, 0.0, 0.0), 0.0};
  executive::StepProposal step;
  step.candidates.push_back(candidate(1, {pose.p_WB, Eigen::Vector3d(1.0, 0.0, 0.0)}, false));
  EXPECT_TRUE(observedPathCheck(*scene, config, Observation{}, pose, {pose}, step).empty());
}

}  // namespace
}  // namespace aonav::distill
