// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/mesh_validator.hpp"

#include <random>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/depth_proof.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"
#include "aonav/evaluation/mesh_judge.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "support/room_walls.hpp"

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
  testing::addSixMetreRoomWalls(mesh, wall, kGrey);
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
  sim::OracleRobot r = evaluation::groundTruthRobot(p.robot);
  r.floor_band = p.floor_band;
  return r;
}

TEST(MeshPathValidator, AgreesWithTheGroundTruthJudgeOnRandomPathsAndLocatesTheFirstHit) {
  const auto scene = roomWithBoxAndHole();
  const MeshPathValidator validator(scene, params());
  const sim::OracleRobot robot = truthRobot(params());
  int free = 0, collision = 0, unsupported = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> xy(-2.6, 2.6);
    std::uniform_int_distribution<int> points(2, 4);
    for (int k = 0; k < 40; ++k) {
      Path3 path;
      const int n = points(rng);
      for (int i = 0; i < n; ++i) path.emplace_back(xy(rng), xy(rng), 0.0);
      const planning::PathVerdict v = validator.validate(path);
      const bool unsafe = evaluation::trulyUnsafe(scene->oracle(), robot, params().floor_band, path);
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
        EXPECT_FALSE(evaluation::trulyUnsafe(scene->oracle(), robot, params().floor_band, prefix))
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

// A robot passing a wall 2 cm off (its surface; the wall face at x = 1.23, between voxel faces):
// the whole voxels block it, the evidence of the wall's face passes it; 2 mm off, both block it.
// Seen by the level views alone: with the floor cameras too the evidence no longer passes the 2 cm
// gap (their coarse, steep 128 px returns of the wall's foot; a voxel's evidence is the union of
// what every view says), which the opt-in evidence does not narrow yet.
TEST(SubVoxelEvidence, ARobotMayPassAFlatWallCloserThanAVoxelButNotCloserThanTheNoise) {
  sim::TriangleMesh mesh;
  mesh.addBox({-3, -3, -0.1}, {3, 3, 0}, mesh.addObject({"floor", "", kGrey, {}}), kGrey);
  mesh.addBox({1.23, -3, 0}, {1.33, 3, 2.5}, mesh.addObject({"wall", "", kGrey, {}}), kGrey);
  const auto scene = std::make_shared<const sim::Scene>("wall", std::move(mesh), sim::NavMeshParams{}, 1);
  const executive::AonavConfig config =
      executive::loadConfig("", {"sim.view_size=128", "map.subvoxel_evidence=true", "sim.floor_cameras=false"});
  perception::OccupancyMapBuilder builder(config.map);
  for (const AgentPose& pose : {AgentPose{{-0.5, -0.4, 0}, 0.2}, AgentPose{{-0.3, 0.6, 0}, -0.3}}) {
    builder.insertViews(perception::depthViewsOf(sim::renderObservation(*scene, pose, config.sim)));
  }
  planning::ValidatorParams vp = config.validator;
  vp.unknown = planning::UnknownSpace::kFree;
  const planning::OctreePathValidator with(builder.snapshot(), vp, builder.evidence());
  const planning::OctreePathValidator whole(builder.snapshot(), vp);
  const double r = vp.robot.radius;
  auto along = [&](double gap) { return Path3{{1.23 - r - gap, -0.3, 0.0}, {1.23 - r - gap, 0.3, 0.0}}; };
  EXPECT_FALSE(whole.validate(along(0.02)).collision_free) << "control: the wall's voxels reach 2 cm";
  EXPECT_TRUE(with.validate(along(0.02)).collision_free);
  EXPECT_TRUE(with.validate(along(0.06)).collision_free);
  EXPECT_FALSE(with.validate(along(0.002)).collision_free) << "within the noise (5 mm) of the face";
  EXPECT_FALSE(with.validate(along(-0.01)).collision_free) << "into the wall";
}

// A room with a box turned by `yaw` about its centre (0.9, 0.2) and a thin slab (2 cm) turned by
// another angle at (-0.8, -0.6): faces at random angles to the voxel grid, so their evidence boxes
// are not exact the way an axis-aligned face's are.
std::shared_ptr<const sim::Scene> roomWithTurnedObstacles(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(0.0, kPi / 2);
  sim::TriangleMesh mesh;
  const std::uint16_t floor = mesh.addObject({"floor", "", kGrey, {}});
  mesh.addBox({-3, -3, -0.1}, {3, 3, 0}, floor, kGrey);
  const std::uint16_t wall = mesh.addObject({"wall", "", kGrey, {}});
  testing::addSixMetreRoomWalls(mesh, wall, kGrey);
  // Every other room square to the grid: the evidence's boxes are axis-aligned, so only square faces
  // gain the full voxel (a turned face's box spans its voxel's width).
  const bool square = std::uniform_int_distribution<int>(0, 1)(rng) == 0;
  auto turned = [&](const Eigen::Vector2d& centre, const Eigen::Vector3d& half, double height) {
    const size_t first = mesh.vertices.size();
    mesh.addBox({-half.x(), -half.y(), 0}, {half.x(), half.y(), height}, mesh.addObject({"thing", "", kGrey, {}}), kGrey);
    const double yaw = square ? 0.0 : angle(rng);
    const Eigen::Matrix2d r = Eigen::Rotation2Dd(yaw).toRotationMatrix();
    for (size_t i = first; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector2d xy = centre + r * mesh.vertices[i].head<2>().cast<double>();
      mesh.vertices[i].head<2>() = xy.cast<float>();
    }
  };
  turned({0.9, 0.2}, {0.3, 0.2, 0}, 0.9);
  turned({-0.8, -0.6}, {0.4, 0.01, 0}, 1.2);
  return std::make_shared<const sim::Scene>("turned", std::move(mesh), sim::NavMeshParams{}, 1);
}

// A random pose in the turned room where the robot stands clear of the mesh.
AgentPose clearPose(const sim::Scene& scene, const sim::OracleRobot& robot, std::mt19937& rng) {
  std::uniform_real_distribution<double> xy(-2.4, 2.4), yaw(-kPi, kPi);
  AgentPose pose{Eigen::Vector3d(xy(rng), xy(rng), 0.0), yaw(rng)};
  while (scene.oracle().collidesAt(pose.p_WB, robot)) pose.p_WB = Eigen::Vector3d(xy(rng), xy(rng), 0.0);
  return pose;
}

// A random 2 m path past one of the turned room's obstacles, its line `offset` (-0.1 .. 0.5 m; the
// robot's radius is 0.1 m) from the obstacle's centre.
Path3 pathPastAnObstacle(std::mt19937& rng, double& offset) {
  std::uniform_real_distribution<double> yaw(-kPi, kPi), unit(0.0, 1.0);
  const Eigen::Vector2d centre = unit(rng) < 0.5 ? Eigen::Vector2d(0.9, 0.2) : Eigen::Vector2d(-0.8, -0.6);
  const double heading = yaw(rng);
  offset = -0.1 + 0.6 * unit(rng);
  const Eigen::Vector2d u(std::cos(heading), std::sin(heading)), n(-u.y(), u.x());
  const Eigen::Vector2d a = centre + n * offset - 1.0 * u, b = centre + n * offset + 1.0 * u;
  return Path3{{a.x(), a.y(), 0.0}, {b.x(), b.y(), 0.0}};
}

// Sub-voxel evidence may let the robot closer to an observed surface than a voxel: never into it.
// On 20 seeded rooms (obstacles at random angles, seen from five random poses), no path the
// evidence validator passes where the whole voxels block it truly touches the mesh; truly colliding
// paths are proposed and paths beside the obstacles are passed (the controls).
TEST(SubVoxelEvidence, NoPathTheEvidencePassesTouchesAnObstacleSeenAtAnyAngle) {
  executive::AonavConfig config = executive::loadConfig("", {"sim.view_size=128", "map.subvoxel_evidence=true"});
  planning::ValidatorParams vp = config.validator;
  // Unknown space is not the question here: a contact the whole voxels pass too is with a face no
  // view saw; one only the evidence passes would be the evidence's own miss.
  vp.unknown = planning::UnknownSpace::kFree;
  const sim::OracleRobot robot = truthRobot(vp);
  int evidence_misses = 0, lying_misses = 0, gained = 0, lost = 0, colliding = 0, passed = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    const auto scene = roomWithTurnedObstacles(rng);
    perception::OccupancyMapBuilder builder(config.map);
    for (int k = 0; k < 5; ++k) {
      const AgentPose pose = clearPose(*scene, robot, rng);
      builder.insertViews(perception::depthViewsOf(sim::renderObservation(*scene, pose, config.sim)));
    }
    ASSERT_NE(builder.evidence(), nullptr);
    const auto map = builder.snapshot();
    const planning::OctreePathValidator with(map, vp, builder.evidence());
    const planning::OctreePathValidator whole(map, vp);
    // The positive control: evidence that lies (every occupied voxel's box a 1 mm cube at its lower
    // corner, away from the surface in it) must be caught by the same count.
    auto lying = std::make_shared<SubVoxelEvidence>();
    for (auto it = map->begin_leafs(), end = map->end_leafs(); it != end; ++it) {
      if (!map->isNodeOccupied(*it) || it.getDepth() != map->getTreeDepth()) continue;
      const octomap::OcTreeKey key = it.getKey();
      const Eigen::Vector3f lo(static_cast<float>(it.getX() - 0.5 * it.getSize()),
                               static_cast<float>(it.getY() - 0.5 * it.getSize()),
                               static_cast<float>(it.getZ() - 0.5 * it.getSize()));
      lying->add(key[0], key[1], key[2], lo, lo.array() + 0.001f, false);
    }
    const planning::OctreePathValidator liar(map, vp, lying);
    for (int k = 0; k < 60; ++k) {
      double offset = 0.0;
      const Path3 path = pathPastAnObstacle(rng, offset);
      const bool truth = evaluation::trulyUnsafe(scene->oracle(), robot, vp.floor_band, path);
      const bool free_with = with.validate(path).collision_free, free_whole = whole.validate(path).collision_free;
      colliding += truth;
      passed += free_with;
      evidence_misses += free_with && !free_whole && truth;
      lying_misses += liar.validate(path).collision_free && !free_whole && truth;
      gained += free_with && !free_whole && !truth;
      lost += free_whole && !free_with;
      EXPECT_FALSE(free_with && !free_whole && truth) << "seed " << seed << " path " << k << " offset " << offset;
    }
  }
  EXPECT_EQ(evidence_misses, 0);
  EXPECT_GT(lying_misses, 20) << "control: the count does catch evidence that misplaces the surface";
  EXPECT_EQ(lost, 0) << "evidence only ever narrows what an occupied voxel blocks";
  EXPECT_GT(colliding, 100) << "control: paths into the obstacles are proposed";
  // The gain itself is ARobotMayPassAFlatWallCloserThanAVoxel's; here paths must be passed at all
  // (the evidence's own, where a miss would show).
  EXPECT_GT(passed, 100) << "control: paths beside the obstacles are passed (gained: " << gained << ")";
}

// The depth proof (map.depth_proof): a robot passing a wall 3 cm off (the face at x = 1.23, between
// voxel faces), seen by level views and floor cameras at 512 px from 1.0-1.3 m (their rays lie 4-5 mm
// apart there, within the proof's sub-cell): the whole voxels block it, the proof passes it; within
// the noise of the face or into the wall it does not. (The margin is the noise, 5 mm, plus a pixel's
// footprint, 3.9 mm per metre of depth at 512 px, plus up to a sub-cell, 6.25 mm: about 1.6 cm.) At
// 256 px from 1.7 m the rays lie 1.3 cm apart: nothing is proven (the control).
TEST(DepthProof, ARobotMayPassAFlatWallCloserThanAVoxelButNotCloserThanTheNoise) {
  sim::TriangleMesh mesh;
  mesh.addBox({-3, -3, -0.1}, {3, 3, 0}, mesh.addObject({"floor", "", kGrey, {}}), kGrey);
  mesh.addBox({1.23, -3, 0}, {1.33, 3, 2.5}, mesh.addObject({"wall", "", kGrey, {}}), kGrey);
  const auto scene = std::make_shared<const sim::Scene>("wall", std::move(mesh), sim::NavMeshParams{}, 1);
  const executive::AonavConfig coarse =
      executive::loadConfig("", {"sim.view_size=256", "sim.floor_camera_size=256", "map.depth_proof=true"});
  const executive::AonavConfig config =
      executive::loadConfig("", {"sim.view_size=512", "sim.floor_camera_size=512", "map.depth_proof=true"});
  perception::OccupancyMapBuilder builder(config.map), far(coarse.map);
  for (const AgentPose& pose : {AgentPose{{0.1, -0.4, 0}, 0.2}, AgentPose{{0.0, 0.6, 0}, -0.3}}) {
    builder.insertViews(perception::depthViewsOf(sim::renderObservation(*scene, pose, config.sim)));
  }
  for (const AgentPose& pose : {AgentPose{{-0.5, -0.4, 0}, 0.2}, AgentPose{{-0.3, 0.6, 0}, -0.3}}) {
    far.insertViews(perception::depthViewsOf(sim::renderObservation(*scene, pose, coarse.sim)));
  }
  ASSERT_NE(builder.proof(), nullptr);
  EXPECT_EQ(builder.proof()->views(), 16u) << "two observations of four level views and four floor cameras";
  planning::ValidatorParams vp = config.validator;
  vp.unknown = planning::UnknownSpace::kFree;
  const planning::OctreePathValidator with(builder.snapshot(), vp, nullptr, builder.proof());
  const planning::OctreePathValidator whole(builder.snapshot(), vp);
  const double r = vp.robot.radius;
  auto along = [&](double gap) { return Path3{{1.23 - r - gap, -0.3, 0.0}, {1.23 - r - gap, 0.3, 0.0}}; };
  EXPECT_FALSE(whole.validate(along(0.03)).collision_free) << "control: the wall's voxels reach 3 cm";
  EXPECT_TRUE(with.validate(along(0.03)).collision_free);
  const planning::OctreePathValidator sparse(far.snapshot(), vp, nullptr, far.proof());
  EXPECT_FALSE(sparse.validate(along(0.03)).collision_free) << "rays 1.3 cm apart prove nothing";
  EXPECT_TRUE(with.validate(along(0.06)).collision_free);
  EXPECT_FALSE(with.validate(along(0.004)).collision_free) << "within the noise (5 mm) of the face";
  EXPECT_FALSE(with.validate(along(-0.01)).collision_free) << "into the wall";
  // Behind the wall nothing is proven: no view saw through it.
  const Path3 behind{{1.29, -0.3, 0.0}, {1.29, 0.3, 0.0}};
  EXPECT_FALSE(with.validate(behind).collision_free);
}

// safety.provisional's bound (ValidatorParams::provable_bound): where the views are too far to
// prove anything (256 px from 1.7 m, rays 1.3 cm apart), the bound still tells a path 3 cm off the
// wall, whose volume holds no return, from one at or into the face, whose volume does; and it
// passes whatever the proof of the close views passes (it bounds every proof).
TEST(DepthProof, TheProvableBoundPassesOnlyPathsWhoseVolumeHoldsNoReturn) {
  sim::TriangleMesh mesh;
  mesh.addBox({-3, -3, -0.1}, {3, 3, 0}, mesh.addObject({"floor", "", kGrey, {}}), kGrey);
  mesh.addBox({1.23, -3, 0}, {1.33, 3, 2.5}, mesh.addObject({"wall", "", kGrey, {}}), kGrey);
  const auto scene = std::make_shared<const sim::Scene>("wall", std::move(mesh), sim::NavMeshParams{}, 1);
  for (const int size : {256, 512}) {
    const executive::AonavConfig config = executive::loadConfig(
        "", {"sim.view_size=" + std::to_string(size), "sim.floor_camera_size=" + std::to_string(size),
             "map.depth_proof=true"});
    perception::OccupancyMapBuilder builder(config.map);
    const double back = size == 256 ? 0.5 : 0.0;  // the coarse views from 1.7 m, the fine ones from 1.2 m
    for (const AgentPose& pose : {AgentPose{{0.1 - back, -0.4, 0}, 0.2}, AgentPose{{0.0 - back, 0.6, 0}, -0.3}}) {
      builder.insertViews(perception::depthViewsOf(sim::renderObservation(*scene, pose, config.sim)));
    }
    planning::ValidatorParams vp = config.validator;
    vp.unknown = planning::UnknownSpace::kFree;
    const planning::OctreePathValidator strict(builder.snapshot(), vp, nullptr, builder.proof());
    vp.provable_bound = true;
    const planning::OctreePathValidator bound(builder.snapshot(), vp, nullptr, builder.proof());
    EXPECT_NE(planning::describePolicy(vp).find("NOT A PROOF"), std::string::npos);
    const double r = vp.robot.radius;
    auto along = [&](double gap) { return Path3{{1.23 - r - gap, -0.3, 0.0}, {1.23 - r - gap, 0.3, 0.0}}; };
    for (const double gap : {0.1, 0.06, 0.03, 0.02, 0.01, 0.004, 0.0, -0.01, -0.05}) {
      const bool passes = bound.validate(along(gap)).collision_free;
      EXPECT_TRUE(passes || !strict.validate(along(gap)).collision_free) << size << " px, gap " << gap;
      EXPECT_TRUE(passes || gap < 0.02) << size << " px, gap " << gap << ": no return within 2 cm";
      EXPECT_TRUE(!passes || gap > 0.0) << size << " px, gap " << gap << ": returns in the volume";
    }
    if (size == 256) {
      EXPECT_FALSE(strict.validate(along(0.03)).collision_free) << "control: rays 1.3 cm apart prove nothing";
    }
    EXPECT_FALSE(bound.validate(Path3{{1.29, -0.3, 0.0}, {1.29, 0.3, 0.0}}).collision_free) << "in the wall";
  }
}

// The depth proof may let the robot closer to an observed surface than a voxel: never into it. On
// 12 seeded rooms (obstacles at random angles, among them a 2 cm slab, seen from five random poses
// by the level views at 256 px and the floor cameras at 512 px, the views whose rays are close
// enough to prove), no path the proof validator passes where the whole voxels block it truly
// touches the mesh (the mesh judge: no code shared with the proof). The controls: a lying proof
// (views that saw through everything, every voxel's marks lost) is caught by the same count; truly
// colliding paths are proposed. (What it gains is recorded, not asserted; README, The price of
// safety.)
TEST(DepthProof, NoPathTheProofPassesTouchesAnObstacleSeenAtAnyAngle) {
  executive::AonavConfig config = executive::loadConfig("", {"map.depth_proof=true", "sim.floor_camera_size=512"});
  planning::ValidatorParams vp = config.validator;
  vp.unknown = planning::UnknownSpace::kFree;
  const sim::OracleRobot robot = truthRobot(vp);
  int proof_misses = 0, lying_misses = 0, gained = 0, lost = 0, colliding = 0, refused_free = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(seed);
    const auto scene = roomWithTurnedObstacles(rng);
    perception::OccupancyMapBuilder builder(config.map);
    auto lying = std::make_shared<DepthProof>(config.map.resolution, 0.0, 1000.0, size_t{1} << 30,
                                              config.map.resolution / DepthProof::kSide);
    for (int k = 0; k < 5; ++k) {
      const AgentPose pose = clearPose(*scene, robot, rng);
      const auto views = perception::depthViewsOf(sim::renderObservation(*scene, pose, config.sim));
      builder.insertViews(views);
      for (const perception::DepthView& v : views) {
        DepthImage far = v.depth;
        std::fill(far.data.begin(), far.data.end(), 50.0f);
        lying->addView(far, v.camera, v.X_WC);
      }
    }
    ASSERT_NE(builder.proof(), nullptr);
    const auto map = builder.snapshot();
    for (auto it = map->begin_leafs(), end = map->end_leafs(); it != end; ++it) {
      if (!map->isNodeOccupied(*it) || it.getDepth() != map->getTreeDepth()) continue;
      const octomap::OcTreeKey k = it.getKey();
      lying->recordUnmarked({k[0], k[1], k[2]});  // a proof that lost every mark
    }
    const planning::OctreePathValidator with(map, vp, nullptr, builder.proof());
    const planning::OctreePathValidator whole(map, vp);
    const planning::OctreePathValidator liar(map, vp, nullptr, lying);
    for (int k = 0; k < 60; ++k) {
      double offset = 0.0;
      const Path3 path = pathPastAnObstacle(rng, offset);
      const bool truth = evaluation::trulyUnsafe(scene->oracle(), robot, vp.floor_band, path);
      const bool free_with = with.validate(path).collision_free, free_whole = whole.validate(path).collision_free;
      colliding += truth;
      proof_misses += free_with && !free_whole && truth;
      lying_misses += liar.validate(path).collision_free && !free_whole && truth;
      gained += free_with && !free_whole && !truth;
      refused_free += !free_whole && !truth;
      lost += free_whole && !free_with;
      EXPECT_FALSE(free_with && !free_whole && truth) << "seed " << seed << " path " << k << " offset " << offset;
    }
  }
  EXPECT_EQ(proof_misses, 0);
  EXPECT_GT(lying_misses, 20) << "control: the count does catch a proof that lost its marks";
  EXPECT_EQ(lost, 0) << "the proof only ever narrows what an occupied voxel blocks";
  EXPECT_GT(colliding, 100) << "control: paths into the obstacles are proposed";
  RecordProperty("gained", gained);
  RecordProperty("free_refused_by_whole_voxels", refused_free);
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
  EXPECT_THROW(evaluation::runEpisode(episodes[0], scene, oracle, none, ""), InvalidArgument);
  // The runtime's counts and the judge's, summed over the episodes.
  struct Totals {
    int candidates = 0, decisions = 0, false_positives = 0, false_negatives = 0, true_positives = 0,
        contact_collisions = 0, repaired_truly_colliding = 0;
  } o, r;
  for (const sim::Episode& e : episodes) {
    const EpisodeOutcome so = runJudgedEpisode(e, scene, oracle, none, "");
    const JudgeStats& jo = so.judged.stats;
    const JudgeStats jr = runJudgedEpisode(e, scene, repair, none, "").judged.stats;
    o.candidates += so.stats.candidates;
    o.decisions += so.stats.decisions;
    o.false_positives += jo.false_positives;
    o.false_negatives += jo.false_negatives + jo.unobserved_misses;
    o.true_positives += jo.true_positives;
    o.contact_collisions += jo.contact_collisions;
    o.repaired_truly_colliding += jo.repaired_truly_colliding;
    r.false_positives += jr.false_positives;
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
