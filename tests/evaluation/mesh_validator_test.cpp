// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/mesh_validator.hpp"

#include <random>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/evaluation/mesh_judge.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/sim/episode_generator.hpp"

namespace aonav::evaluation {
namespace {

const sim::Rgb kGrey{120, 120, 120};

// A 6 x 6 m room, floor top at z = 0, with a 0.6 m box at (1, 0) and a 0.8 x 0.8 m hole in the
// floor at (-1.2, 1.2).
std::shared_ptr<const sim::Scene> roomWithBoxAndHole() {
  sim::TriangleMesh mesh;
  const std::uint16_t floor = mesh.addObject({"floor", "", kGrey, {}});
  // The floor around the hole [-1.6, -0.8] x [0.8, 1.6], in four slabs.
  mesh.addBox({-3, -3, -0.1}, {3, 0.8, 0}, floor, kGrey);
  mesh.addBox({-3, 1.6, -0.1}, {3, 3, 0}, floor, kGrey);
  mesh.addBox({-3, 0.8, -0.1}, {-1.6, 1.6, 0}, floor, kGrey);
  mesh.addBox({-0.8, 0.8, -0.1}, {3, 1.6, 0}, floor, kGrey);
  const std::uint16_t wall = mesh.addObject({"wall", "", kGrey, {}});
  mesh.addBox({-3.1, -3.1, 0}, {-3, 3.1, 2.5}, wall, kGrey);
  mesh.addBox({3, -3.1, 0}, {3.1, 3.1, 2.5}, wall, kGrey);
  mesh.addBox({-3, -3.1, 0}, {3, -3, 2.5}, wall, kGrey);
  mesh.addBox({-3, 3, 0}, {3, 3.1, 2.5}, wall, kGrey);
  mesh.addBox({0.7, -0.3, 0}, {1.3, 0.3, 0.6}, mesh.addObject({"box", "", kGrey, {}}), kGrey);
  return std::make_shared<const sim::Scene>("room", std::move(mesh), sim::NavMeshParams{}, 1);
}

planning::ValidatorParams params() {
  planning::ValidatorParams p;
  p.robot.radius = 0.18;
  p.robot.ground_clearance = 0.1;
  p.robot.height = 1.5;
  return p;
}

sim::OracleRobot truthRobot(const planning::ValidatorParams& p) {
  sim::OracleRobot r = executive::groundTruthRobot(p.robot);
  r.floor_band = p.floor_band;
  return r;
}

TEST(MeshPathValidator, AgreesWithTheGroundTruthJudgeOnRandomPathsAndLocatesTheFirstHit) {
  const auto scene = roomWithBoxAndHole();
  const MeshPathValidator validator(scene, params());
  const sim::OracleRobot robot = truthRobot(params());
  int free = 0, collision = 0, unsupported = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> xy(-2.6, 2.6);
    std::uniform_int_distribution<int> points(2, 4);
    for (int k = 0; k < 40; ++k) {
      Path3 path;
      const int n = points(rng);
      for (int i = 0; i < n; ++i) path.emplace_back(xy(rng), xy(rng), 0.0);
      const planning::PathVerdict v = validator.validate(path);
      const bool unsafe = executive::trulyUnsafe(scene->oracle(), robot, params().floor_band, path);
      ASSERT_EQ(v.collision_free, !unsafe) << "seed " << seed << " path " << k;
      if (v.collision_free) {
        ++free;
        continue;
      }
      const size_t s = *v.firstBlocked();
      const planning::SegmentVerdict& seg = v.segments[s];
      ASSERT_TRUE(seg.first_hit.has_value());
      const Eigen::Vector3d a = path[s], b = path[s + 1];
      const double length = (b - a).norm();
      const double t = length > 0 ? (*seg.first_hit - a).norm() / length : 0.0;
      // The prefix up to the first hit (less the tolerance) is truly safe; a little past it is not.
      const double tol = 2.0 * params().first_hit_tolerance / std::max(length, 1e-9);
      if (t > tol) {
        Path3 prefix(path.begin(), path.begin() + static_cast<long>(s) + 1);
        prefix.push_back(a + (t - tol) * (b - a));
        EXPECT_FALSE(executive::trulyUnsafe(scene->oracle(), robot, params().floor_band, prefix))
            << "seed " << seed << " path " << k << ": the prefix before the first hit is safe";
      }
      const Eigen::Vector3d past = a + std::min(1.0, t + tol) * (b - a);
      if (seg.status == planning::SegmentStatus::kCollision) {
        ++collision;
        EXPECT_TRUE(scene->oracle().sweepCollides(a, past, robot)) << "seed " << seed << " path " << k;
      } else {
        ASSERT_EQ(seg.status, planning::SegmentStatus::kUnsupported);
        ++unsupported;
        EXPECT_TRUE(scene->oracle().firstUnsupported(a, past, robot.radius, params().floor_band).has_value())
            << "seed " << seed << " path " << k;
      }
    }
  }
  // Every outcome is exercised (the controls): free, collision with the box or a wall, the hole.
  EXPECT_GT(free, 20);
  EXPECT_GT(collision, 20);
  EXPECT_GT(unsupported, 5);
}

TEST(MeshPathValidator, StandsOnTheMeshFloorAndAssumesNothingAboutUnknownSpace) {
  const auto scene = roomWithBoxAndHole();
  const MeshPathValidator validator(scene, params());
  const auto floor = validator.floorHeight({2.0, 2.0, 0.12});
  ASSERT_TRUE(floor.has_value());
  EXPECT_NEAR(*floor, 0.0, 1e-9);
  EXPECT_FALSE(validator.floorHeight({-1.2, 1.2, 0.0}).has_value()) << "over the hole";
  EXPECT_TRUE(validator.isPointFree({2.0, 2.0, 0.0}));
  EXPECT_FALSE(validator.isPointFree({1.0, 0.0, 0.0})) << "inside the box";
  EXPECT_FALSE(validator.isPointFree({-0.9, 1.2, 0.0})) << "the centre within a radius of the hole";
  EXPECT_DOUBLE_EQ(validator.freeFraction({2.0, -2.0, 0.0}, {2.0, 2.0, 0.0}), 1.0);
  const double f = validator.freeFraction({-0.5, 0.0, 0.0}, {2.5, 0.0, 0.0});  // the box starts at 0.7
  EXPECT_NEAR(f * 3.0, 0.7 - 0.18 + 0.5, 0.02);
  // The unknown-space policy and the viewpoint mean nothing to the mesh: the same verdicts.
  const auto occupied = validator.withUnknown(planning::UnknownSpace::kOccupied);
  EXPECT_TRUE(occupied->isSegmentFree({2.0, -2.0, 0.0}, {2.0, 2.0, 0.0}));
  EXPECT_THROW(validator.validate({{std::nan(""), 0.0, 0.0}}), InvalidArgument);
  EXPECT_THROW(validator.validate({}), InvalidArgument);
  EXPECT_THROW(MeshPathValidator(nullptr, params()), InvalidArgument);
}

std::optional<std::string> none(const std::string&) { return std::nullopt; }

TEST(OracleArm, RunsOnlyWithTheMeshJudgeAndHasNoFalseAlarmNoMissAndNoContact) {
  const auto scene = sim::Scene::load("builtin:2");
  sim::EpisodeGenParams gen;
  gen.count = 2;
  gen.seed = 3;
  gen.min_geodesic = 3.0;
  gen.max_geodesic = 7.0;
  const std::vector<sim::Episode> episodes = sim::generateEpisodes(*scene, gen);
  const std::vector<std::string> common{"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=6"};
  auto with = [&](const std::string& mode) {
    std::vector<std::string> sets = common;
    sets.push_back("safety.mode=" + mode);
    return executive::loadConfig("", sets);
  };
  const executive::AonavConfig oracle = with("oracle"), repair = with("repair");
  // Never on the map's validator: without the mesh judge the arm is refused.
  EXPECT_THROW(executive::runEpisode(episodes[0], scene, oracle, none, ""), InvalidArgument);
  executive::EpisodeStats o, r;
  for (const sim::Episode& e : episodes) {
    const executive::EpisodeStats so = runJudgedEpisode(e, scene, oracle, none, "").stats;
    const executive::EpisodeStats sr = runJudgedEpisode(e, scene, repair, none, "").stats;
    o.candidates += so.candidates;
    o.decisions += so.decisions;
    o.false_positives += so.false_positives;
    o.false_negatives += so.false_negatives + so.unobserved_misses;
    o.true_positives += so.true_positives;
    o.contact_collisions += so.contact_collisions;
    o.repaired_truly_colliding += so.repaired_truly_colliding;
    r.false_positives += sr.false_positives;
  }
  ASSERT_GT(o.decisions, 0);
  ASSERT_GT(o.candidates, 0);
  EXPECT_EQ(o.false_positives, 0) << "the judge refuses no truly free candidate";
  EXPECT_EQ(o.false_negatives, 0);
  EXPECT_EQ(o.contact_collisions, 0);
  EXPECT_EQ(o.repaired_truly_colliding, 0) << "repairs re-checked by the mesh itself";
  EXPECT_GT(o.true_positives, 0) << "control: the low level's error model does propose colliding paths";
  EXPECT_GT(r.false_positives, 0) << "control: the map's validator does refuse truly free ones";
}

}  // namespace
}  // namespace aonav::evaluation
