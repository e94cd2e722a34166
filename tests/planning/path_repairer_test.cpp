// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_repairer.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <optional>
#include <queue>
#include <random>
#include <thread>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/perception/map_io.hpp"
#include "support/shared_data.hpp"
#include "support/voxel_world.hpp"

namespace aonav::planning {
namespace {

using aonav::testing::generateVoxelWorld;
using aonav::testing::occupiedBoxes;
using aonav::testing::oracleClearance;

// A 5 cm map of the voxel centres x = 0.025 .. < x_end, y = -y_half .. < y_half, z = -0.025 .. < 1.7
// (m; the layer below z = 0 is the floor): `voxel(x, y, z)` says occupied (true), free (false) or
// never observed (nothing: not in the tree). Inner occupancy is not updated.
template <typename Voxel>
std::shared_ptr<octomap::OcTree> voxelMap(double x_end, double y_half, Voxel voxel) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < x_end; x += 0.05) {
    for (double y = -y_half; y < y_half; y += 0.05) {
      for (double z = -0.025; z < 1.7; z += 0.05) {
        const std::optional<bool> occupied = voxel(x, y, z);
        if (occupied) tree->updateNode(x, y, z, *occupied, false);
      }
    }
  }
  return tree;
}

bool oracleFree(const std::vector<Eigen::AlignedBox3d>& boxes, const Path3& path,
                const RobotShape& robot) {
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (oracleClearance(boxes, path[i], path[i + 1], robot.checkedRadius(), robot.checkedBottom(),
                        robot.checkedTop()) <= 0.0) {
      return false;
    }
  }
  return true;
}

// Every segment of `p` is free under `v` (a policy check, not ground truth).
bool everySegmentFree(const PathValidator& v, const Path3& p) {
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    if (!v.isSegmentFree(p[k], p[k + 1])) return false;
  }
  return true;
}

// Ground truth for the corridors below, by plain geometry (no validator code): the largest x the
// robot's disc of `radius` reaches along `p`, sampled every centimetre.
double farthestReach(const Path3& p, double radius) {
  double reach = p.empty() ? 0.0 : p[0].x() + radius;
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    const int n = std::max(1, static_cast<int>(std::ceil((p[k + 1] - p[k]).norm() / 0.01)));
    for (int t = 0; t <= n; ++t) reach = std::max(reach, p[k].x() + (p[k + 1].x() - p[k].x()) * t / n + radius);
  }
  return reach;
}

// Grid search (10 cm lattice, exact validator moves): does any path exist from a to b?
bool pathExists(const PathValidator& v, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double step = 0.1;
  const int n = 60;
  auto cellOf = [&](const Eigen::Vector3d& p) {
    return std::make_pair(static_cast<int>(p.x() / step), static_cast<int>(p.y() / step));
  };
  auto centre = [&](int i, int j) { return Eigen::Vector3d((i + 0.5) * step, (j + 0.5) * step, 0); };
  const auto [ai, aj] = cellOf(a);
  const auto [bi, bj] = cellOf(b);
  if (v.checkSegment(a, centre(ai, aj)).status != SegmentStatus::kFree) return false;
  if (v.checkSegment(centre(bi, bj), b).status != SegmentStatus::kFree) return false;
  std::vector<char> seen(n * n, 0);
  std::queue<std::pair<int, int>> open;
  open.push({ai, aj});
  seen[ai * n + aj] = 1;
  while (!open.empty()) {
    const auto [i, j] = open.front();
    open.pop();
    if (i == bi && j == bj) return true;
    for (int di = -1; di <= 1; ++di) {
      for (int dj = -1; dj <= 1; ++dj) {
        const int ni = i + di, nj = j + dj;
        if ((di == 0 && dj == 0) || ni < 0 || nj < 0 || ni >= n || nj >= n || seen[ni * n + nj]) {
          continue;
        }
        if (v.checkSegment(centre(i, j), centre(ni, nj)).status != SegmentStatus::kFree) continue;
        seen[ni * n + nj] = 1;
        open.push({ni, nj});
      }
    }
  }
  return false;
}

// The shipped parameters with the largest time budget: these tests are about detours, which the
// iteration bound decides, not about a loaded machine (the budget bounds a span's whole work and a
// span past it fails; TheTimeBudgetBoundsTheGoalSearchToo tests that).
RepairParams unhurried() {
  RepairParams params;
  params.time_budget = 10.0;
  return params;
}

// A straight span between two random floor points of a generated world ([0.3, 5.7] m square) whose
// ends are free and whose sweep is not, with its verdict; nullopt when this draw is not one.
struct BlockedSpan {
  Eigen::Vector3d a;
  Eigen::Vector3d b;
  PathVerdict verdict;
};

std::optional<BlockedSpan> drawBlockedSpan(std::mt19937& rng, const OctreePathValidator& validator) {
  std::uniform_real_distribution<double> coord(0.3, 5.7);
  const Eigen::Vector3d a(coord(rng), coord(rng), 0), b(coord(rng), coord(rng), 0);
  if (!validator.isPointFree(a) || !validator.isPointFree(b)) return std::nullopt;
  PathVerdict verdict = validator.validate({a, b});
  if (verdict.collision_free) return std::nullopt;
  return BlockedSpan{a, b, std::move(verdict)};
}

TEST(OmplPathRepairer, SolvesWherePathsExistAndEveryRepairPassesTheOracle) {
  int attempted = 0, solved = 0;
  std::vector<double> times;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const auto world = generateVoxelWorld(seed);
    const auto boxes = occupiedBoxes(*world.tree);
    ValidatorParams vp;
    const OctreePathValidator validator(world.tree, vp);
    RepairParams rp;
    rp.time_budget = 0.2;
    const OmplPathRepairer repairer(validator, rp);
    std::mt19937 rng(seed * 17);
    int tries = 0;
    while (attempted < 25 * static_cast<int>(seed) && tries++ < 400) {
      const std::optional<BlockedSpan> span = drawBlockedSpan(rng, validator);
      if (!span || !pathExists(validator, span->a, span->b)) continue;
      const auto& [a, b, verdict] = *span;
      const Path3 path{a, b};
      ++attempted;
      const RepairResult r = repairer.repair(path, verdict);
      times.push_back(r.planning_ms);
      if (r.status != RepairStatus::kRepaired) continue;
      ++solved;
      EXPECT_TRUE(r.points.front().isApprox(a));
      EXPECT_TRUE(r.points.back().isApprox(b));
      EXPECT_TRUE(oracleFree(boxes, r.points, vp.robot)) << "repaired path collides (oracle)";
      EXPECT_TRUE(validator.validate(r.points).collision_free);
      EXPECT_GE(r.added_length_m, -1e-9);
    }
  }
  ASSERT_GE(attempted, 80);
  EXPECT_GE(solved, static_cast<int>(std::ceil(0.99 * attempted)))
      << solved << " of " << attempted << " solved";
}

TEST(OmplPathRepairer, KeepsTheFreePartsOfTheLlmPath) {
  auto tree = voxelMap(6.0, 2.0, [](double x, double y, double z) {
    const bool block = x > 2.6 && x < 3.4 && std::fabs(y) < 0.4 && z > 0;
    return z < 0.0 || block;
  });
  const OctreePathValidator validator(tree, ValidatorParams{});
  const OmplPathRepairer repairer(validator, unhurried());
  const Path3 path{{0.5, 0, 0}, {1.5, 0, 0}, {2.0, 0.0, 0}, {4.0, 0, 0}, {5.0, 0.5, 0}, {5.5, 1.0, 0}};
  const PathVerdict verdict = validator.validate(path);
  ASSERT_EQ(verdict.firstBlocked(), std::optional<size_t>(2));
  const RepairResult r = repairer.repair(path, verdict);
  ASSERT_EQ(r.status, RepairStatus::kRepaired) << r.message;
  EXPECT_EQ(r.repaired_segments, std::vector<size_t>{2});
  ASSERT_GE(r.points.size(), 6u);
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(r.points[k].isApprox(path[k])) << "prefix kept";
  const size_t m = r.points.size();
  for (int k = 1; k <= 3; ++k) EXPECT_TRUE(r.points[m - k].isApprox(path[6 - k])) << "suffix kept";
  EXPECT_TRUE(validator.validate(r.points).collision_free);
  EXPECT_GT(r.added_length_m, 0.0);
  EXPECT_GT(r.planning_ms, 0.0);
}

// A wall seen only from its front: the space behind it was never observed. A block straight
// ahead forces a detour; the short way round runs through the unobserved space (where, in the
// world, more of the obstacle may stand). Detours follow the validator's own policy: under the
// shipped blind_region policy (the unobserved space is far outside the robot's blind region) and
// under occupied they never enter it; only an explicit unknown: free lets them.
TEST(OmplPathRepairer, DetoursFollowTheValidatorsUnknownPolicy) {
  const auto unobserved = [](double x, double y) { return x > 2.0 && x < 4.0 && y > 0.3 && y < 2.0; };
  auto tree = voxelMap(6.0, 2.0, [&](double x, double y, double z) -> std::optional<bool> {
    const bool block = x > 2.6 && x < 3.4 && std::fabs(y) < 0.3 && z > 0;
    if (z > 0 && unobserved(x, y)) return std::nullopt;  // never observed: not in the tree
    return z < 0.0 || block;
  });
  tree->updateInnerOccupancy();
  const OctreePathValidator shipped(tree, ValidatorParams{});
  ASSERT_EQ(shipped.params().unknown, UnknownSpace::kBlindRegion) << "the shipped default";
  const auto occupied = shipped.withUnknown(UnknownSpace::kOccupied);
  const auto free_policy = shipped.withUnknown(UnknownSpace::kFree);
  auto entersUnknown = [&](const Path3& p) {
    for (size_t k = 0; k + 1 < p.size(); ++k) {
      if (!occupied->isSegmentFree(p[k], p[k + 1])) return true;
    }
    return false;
  };
  RepairParams params;
  int through_unknown = 0;
  int repaired = 0;
  for (double gy : {0.0, 0.1, 0.2, 0.3, 0.4, 0.5}) {
    const Path3 p{{1.0, 0, 0}, {5.0, gy, 0}};
    for (const PathValidator* v : std::vector<const PathValidator*>{&shipped, occupied.get()}) {
      const PathVerdict verdict = v->validate(p);
      ASSERT_FALSE(verdict.collision_free);
      const RepairResult r = OmplPathRepairer(*v, params).repair(p, verdict);
      ASSERT_EQ(r.status, RepairStatus::kRepaired) << r.message;
      ++repaired;
      EXPECT_FALSE(entersUnknown(r.points)) << "policy " << toString(v->params().unknown) << ", goal y " << gy;
      EXPECT_TRUE(v->validate(r.points).collision_free);
    }
    const PathVerdict verdict = free_policy->validate(p);
    const RepairResult r = OmplPathRepairer(*free_policy, params).repair(p, verdict);
    if (r.status == RepairStatus::kRepaired) through_unknown += entersUnknown(r.points);
  }
  EXPECT_EQ(repaired, 12);
  EXPECT_GT(through_unknown, 0) << "with unknown: free the unobserved side is open to detours";
}

// A span whose goal lies in unobserved space: the path goes on to the next point the map proves
// safe; when no later point is safe it ends at the free point nearest to the final one.
TEST(OmplPathRepairer, AGoalInUnobservedSpaceIsPassedByOrEndsThePathAtTheNearestObservedPoint) {
  auto tree = voxelMap(7.0, 2.0, [](double x, double y, double z) -> std::optional<bool> {
    const bool block = x > 2.6 && x < 3.4 && std::fabs(y) < 0.3 && z > 0;
    if (z > 0 && x > 4.6 && x < 5.6 && std::fabs(y) < 0.6) return std::nullopt;  // never observed
    return z < 0.0 || block;
  });
  tree->updateInnerOccupancy();
  const OctreePathValidator validator(tree, ValidatorParams{});
  const auto observed = validator.withUnknown(UnknownSpace::kOccupied);
  auto staysObserved = [&](const Path3& p) { return everySegmentFree(*observed, p); };
  RepairParams params;
  params.goal_search_radius = 1.0;
  {
    const Path3 path{{1.0, 0, 0}, {5.0, 0, 0}, {6.5, 0, 0}};
    const PathVerdict verdict = validator.validate(path);
    ASSERT_EQ(verdict.firstBlocked(), std::optional<size_t>(0));
    const RepairResult r = OmplPathRepairer(validator, params).repair(path, verdict);
    ASSERT_EQ(r.status, RepairStatus::kRepaired) << r.message;
    EXPECT_EQ(r.points.back(), path[2]) << "the next safe point is reached";
    EXPECT_TRUE(staysObserved(r.points));
  }
  {
    const Path3 path{{1.0, 0, 0}, {5.0, 0, 0}};
    const PathVerdict verdict = validator.validate(path);
    const RepairResult r = OmplPathRepairer(validator, params).repair(path, verdict);
    ASSERT_EQ(r.status, RepairStatus::kRepaired) << r.message;
    ASSERT_EQ(r.spans.size(), 1u);
    EXPECT_TRUE(r.spans[0].goal_moved);
    EXPECT_LE((r.points.back() - path[1]).norm(), 1.0 + 1e-9);
    EXPECT_GT((r.points.back() - path[1]).norm(), 0.3) << "outside the unobserved box";
    EXPECT_TRUE(staysObserved(r.points));
  }
}

// Detours keep detour_clearance from obstacles where they can, and fall back to a tight detour
// where only that fits (a gap wider than the robot but narrower than robot plus clearance).
TEST(OmplPathRepairer, DetoursKeepAClearanceWhereThereIsRoom) {
  auto world = [](double gap) {
    auto tree = voxelMap(6.0, 2.0, [gap](double x, double y, double z) {
      // A block ahead; with a gap, walls close everything but a gap of that width at y = 1.
      const bool block = x > 2.6 && x < 3.4 && std::fabs(y) < 0.5;
      const bool wall = gap > 0 && x > 2.8 && x < 3.2 && std::fabs(y - 1.0) > gap / 2 && y > 0.5;
      return z < 0.0 || ((block || wall) && z > 0);
    });
    tree->updateInnerOccupancy();
    return tree;
  };
  const Path3 path{{1.0, 0, 0}, {5.0, 0, 0}};
  RepairParams params;
  params.time_budget = 0.5;
  params.detour_clearance = 0.1;
  ValidatorParams padded;
  padded.robot.padding = 0.1;
  {
    const auto map = world(0.0);  // room on both sides
    const OctreePathValidator validator(map, ValidatorParams{});
    const RepairResult r = OmplPathRepairer(validator, params).repair(path, validator.validate(path));
    ASSERT_EQ(r.status, RepairStatus::kRepaired) << r.message;
    EXPECT_TRUE(OctreePathValidator(map, padded).validate(r.points).collision_free) << "keeps the clearance";
  }
  {
    // Everything on the +y side is walled but for a 0.3 m gap, and the -y side is closed too.
    auto map = world(0.3);
    for (double x = 2.825; x < 3.2; x += 0.05) {
      for (double y = -1.975; y < -0.45; y += 0.05) {
        for (double z = 0.025; z < 1.7; z += 0.05) map->updateNode(x, y, z, true, false);
      }
    }
    map->updateInnerOccupancy();
    const OctreePathValidator validator(map, ValidatorParams{});
    const RepairResult r = OmplPathRepairer(validator, params).repair(path, validator.validate(path));
    ASSERT_EQ(r.status, RepairStatus::kRepaired) << "the tight gap is still used: " << r.message;
    EXPECT_TRUE(validator.validate(r.points).collision_free);
    EXPECT_FALSE(OctreePathValidator(map, padded).validate(r.points).collision_free) << "no room for the clearance";
  }
  RepairParams bad;
  bad.detour_clearance = 2;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

TEST(OmplPathRepairer, BlockedFinalWaypointMovesToNearbyFreeSpaceOrFailsByPolicy) {
  auto tree = voxelMap(4.0, 1.5, [](double x, double, double z) {
    const bool wall = x > 3.0 && z > 0;  // the LLM's waypoint hugs this wall
    return z < 0.0 || wall;
  });
  const OctreePathValidator validator(tree, ValidatorParams{});
  const Path3 path{{0.5, 0, 0}, {3.02, 0.3, 0}};
  const PathVerdict verdict = validator.validate(path);
  ASSERT_FALSE(verdict.collision_free);
  const RepairResult moved = OmplPathRepairer(validator, unhurried()).repair(path, verdict);
  ASSERT_EQ(moved.status, RepairStatus::kRepaired) << moved.message;
  ASSERT_EQ(moved.spans.size(), 1u);
  EXPECT_TRUE(moved.spans[0].goal_moved);
  EXPECT_LT((moved.points.back() - path.back()).norm(), 0.5);
  EXPECT_TRUE(validator.validate(moved.points).collision_free);

  RepairParams strict;
  strict.goal_search_radius = 0.0;
  strict.approach = false;  // AnApproachEndsAFailedRepairAtTheProvenPointNearestItsGoal covers it
  const RepairResult truncated = OmplPathRepairer(validator, strict).repair(path, verdict);
  EXPECT_EQ(truncated.status, RepairStatus::kFailed);
  EXPECT_EQ(truncated.failure_outcome, "truncated");
  ASSERT_EQ(truncated.points.size(), 1u);
  EXPECT_TRUE(truncated.points[0].isApprox(path[0]));
  strict.on_failure = RepairFailurePolicy::kReject;
  const RepairResult rejected = OmplPathRepairer(validator, strict).repair(path, verdict);
  EXPECT_EQ(rejected.failure_outcome, "rejected");
  EXPECT_EQ(rejected.points.size(), path.size());
  EXPECT_FALSE(rejected.message.empty());
}

TEST(OmplPathRepairer, DropsAMarkerOnATableTop) {
  const auto world = generateVoxelWorld(6);
  const OctreePathValidator validator(world.tree, ValidatorParams{});
  // Find a free straight corridor, then lift its middle point onto "a table".
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> coord(0.5, 5.5);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d a(coord(rng), coord(rng), 0), c(coord(rng), coord(rng), 0);
    if (!validator.validate({a, c}).collision_free || (c - a).norm() < 1.0) continue;
    const Eigen::Vector3d mid = 0.5 * (a + c) + Eigen::Vector3d(0, 0, 0.74);
    const Path3 path{a, mid, c};
    const PathVerdict verdict = validator.validate(path);
    EXPECT_EQ(verdict.segments[0].status, SegmentStatus::kUnsupported);
    const RepairResult r = OmplPathRepairer(validator, unhurried()).repair(path, verdict);
    ASSERT_EQ(r.status, RepairStatus::kRepaired) << r.message;
    for (const auto& p : r.points) EXPECT_NEAR(p.z(), 0.0, 1e-9);
    EXPECT_TRUE(validator.validate(r.points).collision_free);
    return;
  }
  FAIL() << "no free corridor found";
}

TEST(RepairParams, RejectsBadValuesByName) {
  RepairParams p;
  p.time_budget = 0.0;
  try {
    p.validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("repair.time_budget"), std::string::npos);
  }
  EXPECT_THROW(parseRepairFailurePolicy("maybe"), InvalidArgument);
}

TEST(OmplPathRepairer, RepairsOnTheFreiburgMapPassTheOracle) {
  AONAV_REQUIRE_SHARED_DATA(file, "octomap/geb079.bt");
  const std::shared_ptr<const octomap::OcTree> map = perception::readOcTree(file);
  const auto boxes = occupiedBoxes(*map);
  // A laser map: most of the robot's height band was never scanned, so unknown space is free here
  // (an explicit policy); the oracle below only knows the scanned voxels.
  ValidatorParams vp;
  vp.unknown = UnknownSpace::kFree;
  const OctreePathValidator validator(map, vp);
  RepairParams rp;
  const OmplPathRepairer repairer(validator, rp);
  std::mt19937 rng(79);
  std::uniform_real_distribution<double> x(-7.0, 30.0), y(-6.5, 6.5);
  int repaired = 0, attempted = 0;
  for (int i = 0; i < 3000 && attempted < 40; ++i) {
    const Eigen::Vector3d a(x(rng), y(rng), 0), b = a + Eigen::Vector3d(x(rng) * 0.1, y(rng) * 0.3, 0);
    if (!validator.isPointFree(a) || !validator.isPointFree(b)) continue;
    const PathVerdict verdict = validator.validate({a, b});
    if (verdict.collision_free) continue;
    ++attempted;
    const RepairResult r = repairer.repair({a, b}, verdict);
    if (r.status != RepairStatus::kRepaired) continue;
    ++repaired;
    EXPECT_TRUE(oracleFree(boxes, r.points, vp.robot)) << a.transpose() << " -> " << b.transpose();
  }
  EXPECT_GE(attempted, 20);
  EXPECT_GE(repaired, attempted / 2) << "most corridor detours exist";
}

TEST(OmplPathRepairer, TheSameInputGivesTheSameDetour) {
  const auto world = aonav::testing::generateVoxelWorld(3);
  const OctreePathValidator validator(world.tree, ValidatorParams{});
  RepairParams params;
  params.time_budget = 0.5;
  const OmplPathRepairer repairer(validator, params);
  std::mt19937 rng(12);
  int compared = 0;
  for (int i = 0; i < 300 && compared < 10; ++i) {
    const std::optional<BlockedSpan> span = drawBlockedSpan(rng, validator);
    if (!span) continue;
    const auto& [a, b, verdict] = *span;
    const RepairResult first = repairer.repair({a, b}, verdict);
    if (first.status != RepairStatus::kRepaired) continue;
    // Other planning in between must not change the next answer.
    repairer.repair({b, a}, validator.validate({b, a}));
    const RepairResult second = repairer.repair({a, b}, verdict);
    ASSERT_EQ(first.points.size(), second.points.size());
    for (size_t k = 0; k < first.points.size(); ++k) EXPECT_TRUE(first.points[k].isApprox(second.points[k]));
    ++compared;
  }
  EXPECT_GE(compared, 5);
}

// With an iteration bound the outcome no longer depends on the clock: the same spans, planned
// with very different time budgets, give the same status and the same detour, also for spans
// that cannot be repaired (they stop after the same number of iterations).
TEST(OmplPathRepairer, AnIterationBoundMakesRepairsIndependentOfTime) {
  const auto world = aonav::testing::generateVoxelWorld(5);
  const OctreePathValidator validator(world.tree, ValidatorParams{});
  RepairParams fast, slow;
  fast.max_iterations = slow.max_iterations = 300;
  fast.time_budget = 2.0;
  slow.time_budget = 9.0;
  const OmplPathRepairer a(validator, fast), b(validator, slow);
  std::mt19937 rng(21);
  int compared = 0;
  for (int i = 0; i < 400 && compared < 12; ++i) {
    const std::optional<BlockedSpan> span = drawBlockedSpan(rng, validator);
    if (!span) continue;
    const auto& [p, q, verdict] = *span;
    const RepairResult ra = a.repair({p, q}, verdict), rb = b.repair({p, q}, verdict);
    ASSERT_EQ(ra.status, rb.status);
    ASSERT_EQ(ra.points.size(), rb.points.size());
    for (size_t k = 0; k < ra.points.size(); ++k) EXPECT_TRUE(ra.points[k].isApprox(rb.points[k]));
    EXPECT_LT(ra.planning_ms, 2000.0) << "the iteration bound ended planning, not the clock";
    ++compared;
  }
  EXPECT_GE(compared, 6);
  RepairParams bad;
  bad.max_iterations = -1;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

// A floor that drops 5 cm at x = 2 (floor voxels below z = 0 before, below z = -0.05 after) and a
// 0.15 m box on the upper floor in the way. The floor may lie anywhere in its voxel, so the robot
// (0.1 m clearance) is proven to step down at most the clearance less one voxel: 5 cm here (it
// was 10 cm before the body stood on the observed floor, issue 22).
std::shared_ptr<octomap::OcTree> dropWithBox() {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 4.0; x += 0.05) {
    for (double y = -1.475; y < 1.5; y += 0.05) {
      const double floor = x < 2.0 ? 0.0 : -0.05;
      for (double z = -0.175; z < 1.7; z += 0.05) {
        if (z < floor - 0.1) continue;  // under the floor: never seen
        const bool box = x > 1.0 && x < 1.4 && std::fabs(y) < 0.3 && z < 0.15;
        tree->updateNode(x, y, z, z < floor || box, false);
      }
    }
  }
  tree->updateInnerOccupancy();
  return tree;
}

// Issue 10, defect 1: detours are planned with the heights the output will have, and nothing is
// reported repaired or unchanged that the same validator rejects.
TEST(OmplPathRepairer, NothingIsCalledRepairedThatTheValidatorRejects) {
  const auto tree = dropWithBox();
  const OctreePathValidator shipped(tree, ValidatorParams{});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> dz(-0.2, 0.2), y(-0.4, 0.4);
  int repaired = 0;
  for (int i = 0; i < 40; ++i) {
    // From the upper floor, over the box, to the lower floor; heights jittered as a model's are.
    const Path3 path{{0.3, y(rng), dz(rng) * 0.25}, {1.2, y(rng), dz(rng)}, {3.0, y(rng), -0.05 + dz(rng) * 0.25}};
    // The cameras stood at the path's first point (the blind region needs a viewpoint).
    const auto own = shipped.withViewpoint(Viewpoint{path[0], std::nullopt});
    const PathValidator& validator = *own;
    const OmplPathRepairer repairer(validator, unhurried());
    const PathVerdict verdict = validator.validate(path);
    const RepairResult r = repairer.repair(path, verdict);
    if (r.status == RepairStatus::kFailed) {
      EXPECT_FALSE(r.message.empty());
      continue;
    }
    ++repaired;
    EXPECT_TRUE(r.verdict.collision_free) << "the repairer's own final check";
    EXPECT_TRUE(validator.validate(r.points).collision_free) << "run " << i << ": " << toString(r.status);
    for (const auto& p : r.points) EXPECT_TRUE(validator.isPointFree(p)) << p.transpose();
  }
  EXPECT_GT(repaired, 10);
  EXPECT_EQ(RepairResult{}.status, RepairStatus::kFailed) << "a result nobody finished is not usable";
}

// Issue 10, defect 8: with the shipped parameters (iteration bound, time only as a cap) the same
// input gives the same output however many repairs run at once.
TEST(OmplPathRepairer, TheShippedBoundGivesTheSameDetourUnderConcurrentLoad) {
  const auto tree = dropWithBox();
  const OctreePathValidator validator(tree, ValidatorParams{});
  const RepairParams shipped;
  ASSERT_GT(shipped.max_iterations, 0) << "bounded by iterations by default";
  const OmplPathRepairer repairer(validator, shipped);
  const Path3 path{{0.3, 0.05, 0}, {1.8, 0.0, 0}, {2.6, 0.1, -0.05}};
  const PathVerdict verdict = validator.validate(path);
  ASSERT_FALSE(verdict.collision_free);
  const RepairResult alone = repairer.repair(path, verdict);
  ASSERT_EQ(alone.status, RepairStatus::kRepaired) << alone.message;
  std::vector<RepairResult> results(8);
  std::vector<std::thread> threads;
  for (size_t k = 0; k < results.size(); ++k) {
    threads.emplace_back([&, k] { results[k] = repairer.repair(path, verdict); });
  }
  for (auto& t : threads) t.join();
  for (const RepairResult& r : results) {
    ASSERT_EQ(r.points.size(), alone.points.size());
    for (size_t i = 0; i < r.points.size(); ++i) EXPECT_TRUE(r.points[i].isApprox(alone.points[i], 1e-12));
  }
}

// The time budget is a cap: a span planned by time alone reports that it hit it.
TEST(OmplPathRepairer, ASpanThatHitsTheTimeCapSaysSo) {
  const auto tree = dropWithBox();
  const OctreePathValidator validator(tree, ValidatorParams{});
  RepairParams params;
  params.max_iterations = 0;
  params.time_budget = 1e-6;
  params.detour_clearance = 0.0;
  const Path3 path{{0.3, 0.0, 0}, {1.8, 0.0, 0}};
  const RepairResult r = OmplPathRepairer(validator, params).repair(path, validator.validate(path));
  ASSERT_EQ(r.status, RepairStatus::kFailed);
  ASSERT_EQ(r.spans.size(), 1u);
  EXPECT_TRUE(r.spans[0].time_capped);
  EXPECT_NE(r.message.find("time cap"), std::string::npos) << r.message;
}

// A validator whose first `slow_calls` point checks (counted over it and every validator derived
// from it) each take `delay`: a loaded machine, in the part of a span's work before planning.
class SlowStartValidator final : public PathValidator {
 public:
  SlowStartValidator(std::shared_ptr<const PathValidator> inner, std::shared_ptr<std::atomic<int>> calls,
                     int slow_calls, std::chrono::milliseconds delay)
      : inner_(std::move(inner)), calls_(std::move(calls)), slow_calls_(slow_calls), delay_(delay) {}
  PathVerdict validate(const Path3& path) const override { return inner_->validate(path); }
  SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return inner_->checkSegment(a, b);
  }
  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return inner_->isSegmentFree(a, b);
  }
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return inner_->freeFraction(a, b);
  }
  bool isPointFree(const Eigen::Vector3d& p) const override {
    if (calls_->fetch_add(1) < slow_calls_) std::this_thread::sleep_for(delay_);
    return inner_->isPointFree(p);
  }
  std::optional<double> floorHeight(const Eigen::Vector3d& p) const override { return inner_->floorHeight(p); }
  const ValidatorParams& params() const override { return inner_->params(); }
  std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const override {
    return std::make_unique<SlowStartValidator>(std::shared_ptr<const PathValidator>(inner_->withParams(params)),
                                                calls_, slow_calls_, delay_);
  }

 private:
  std::shared_ptr<const PathValidator> inner_;
  std::shared_ptr<std::atomic<int>> calls_;
  int slow_calls_;
  std::chrono::milliseconds delay_;
};

// The budget bounds all of a span's work, not only OMPL's solve: here the goal search for a final
// waypoint inside a wall alone takes longer than the budget (its first checks each take 30 ms, 150 ms
// in all, against a 50 ms budget), and the detour after it is easy. Such a span is failed, never
// repaired; with a budget that covers the slow checks the same span is repaired.
TEST(OmplPathRepairer, TheTimeBudgetBoundsTheGoalSearchToo) {
  auto tree = voxelMap(4.0, 1.5, [](double x, double, double z) { return z < 0.0 || (x > 3.0 && z > 0); });
  ValidatorParams vp;
  vp.unknown = UnknownSpace::kOccupied;
  const auto exact = std::make_shared<const OctreePathValidator>(tree, vp);
  const Path3 path{{0.5, 0, 0}, {3.3, 0.3, 0}};  // the final waypoint 0.3 m inside the wall
  const PathVerdict verdict = exact->validate(path);
  ASSERT_FALSE(verdict.collision_free);
  for (const double budget : {0.05, 5.0}) {
    // The start point's check, then five of the goal search's: 150 ms before any planning.
    const SlowStartValidator slow(exact, std::make_shared<std::atomic<int>>(0), 6, std::chrono::milliseconds(30));
    RepairParams rp;
    rp.time_budget = budget;
    const RepairResult r = OmplPathRepairer(slow, rp).repair(path, verdict);
    ASSERT_EQ(r.spans.size(), 1u) << "budget " << budget << ": " << r.message;
    if (budget < 0.1) {
      EXPECT_EQ(r.status, RepairStatus::kFailed);
      EXPECT_EQ(r.failure_outcome, "truncated");
      EXPECT_TRUE(r.spans[0].time_capped);
      EXPECT_FALSE(r.spans[0].solved);
      EXPECT_NE(r.message.find("time cap"), std::string::npos) << r.message;
      EXPECT_EQ(r.points.size(), 1u);  // truncated at the start point
    } else {
      EXPECT_EQ(r.status, RepairStatus::kRepaired) << r.message;
      EXPECT_TRUE(r.spans[0].goal_moved);
      EXPECT_FALSE(r.spans[0].time_capped);
      // The span's reported time covers its goal search: at least the five slow checks in it.
      EXPECT_GE(r.spans[0].planning_ms, 150.0);
    }
  }
}

// Issue 22, item 4: detours are planned only through proven space. A room observed whole except two
// patches of floor within 1.2 m of the robot (in its cameras' blind region, never seen), with boxes;
// a box sits between the patches, so a path through a patch needs a detour that starts before it. Over 40 seeded
// paths of several blocked spans from the robot: every segment of a repaired output that is not one
// of the original path's segments kept as it was is free under the planner's policy (unknown space an
// obstacle but in the robot's own column), the kept points appear in order, and the output passes
// the validator (whose blind region lets the kept segments pass).
TEST(OmplPathRepairer, DetoursGoOnlyThroughProvenSpaceOverMultiSpanPaths) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  const auto box = [](double x, double y) {
    return (x > 0.9 && x < 1.1 && std::fabs(y) < 0.25) || (x > 2.6 && x < 2.9 && std::fabs(y - 0.2) < 0.35);
  };
  for (double x = -1.475; x < 4.5; x += 0.05) {
    for (double y = -1.475; y < 1.5; y += 0.05) {
      const bool blind_floor = std::hypot(x - 0.7, std::fabs(y) - 0.35) < 0.2;
      for (double z = -0.075; z < 1.7; z += 0.05) {
        if (z < 0.0 && blind_floor) continue;  // the floor near the robot: never seen
        tree->updateNode(x, y, z, z < 0.0 || (box(x, y) && z < 0.6), false);
      }
    }
  }
  tree->updateInnerOccupancy();
  ValidatorParams p;
  p.viewpoint = Viewpoint{Eigen::Vector3d::Zero(), 0.0};
  const OctreePathValidator validator(tree, p);
  ValidatorParams planning_params = p;
  planning_params.blind_scope = BlindScope::kOwnColumn;
  const OctreePathValidator planner(tree, planning_params);
  const OmplPathRepairer repairer(validator, unhurried());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> y(-0.5, 0.5);
  int repaired = 0;
  int multi = 0;
  for (int seed = 0; seed < 40; ++seed) {
    const Path3 path{{0, 0, 0}, {0.7, y(rng), 0}, {1.6, y(rng), 0}, {2.1, y(rng), 0}, {3.3, y(rng), 0}, {3.9, y(rng), 0}};
    const PathVerdict verdict = validator.validate(path);
    const RepairResult r = repairer.repair(path, verdict);
    if (r.status != RepairStatus::kRepaired) continue;
    ++repaired;
    multi += r.spans.size() > 1;
    EXPECT_TRUE(validator.validate(r.points).collision_free) << "seed " << seed;
    // Kept original segments (free in the input verdict, both ends in the output, adjacent).
    auto kept = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      for (size_t k = 0; k + 1 < path.size(); ++k) {
        if (verdict.segments[k].status == SegmentStatus::kFree && path[k].isApprox(a) && path[k + 1].isApprox(b)) return true;
      }
      return false;
    };
    size_t next_original = 0;
    for (size_t k = 0; k < r.points.size(); ++k) {
      for (size_t m = next_original; m < path.size(); ++m) {
        if (r.points[k].isApprox(path[m])) {
          next_original = m + 1;
          break;
        }
      }
      if (k + 1 < r.points.size() && !kept(r.points[k], r.points[k + 1])) {
        EXPECT_TRUE(planner.isSegmentFree(r.points[k], r.points[k + 1]))
            << "seed " << seed << ": detour segment " << k << " leaves proven space";
      }
    }
  }
  EXPECT_GT(repaired, 10);
  EXPECT_GT(multi, 3) << "too few outputs with two spans: the test proves little";
}

// A corridor observed but for a band across its whole width (never seen): no detour reaches a goal
// beyond it. repair.approach ends the failed repair at the proven point nearest the goal that
// OMPL's RRT reached; the output passes the validator and never enters the unseen band.
// `also_unseen`, when given, leaves more voxel centres unobserved.
std::shared_ptr<octomap::OcTree> corridorWithAnUnseenBand(
    const std::function<bool(double, double, double)>& also_unseen = nullptr) {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 7.0; x += 0.05) {
    for (double y = -1.475; y < 1.5; y += 0.05) {
      for (double z = -0.025; z < 1.7; z += 0.05) {
        if (z > 0 && x > 3.0 && x < 4.0) continue;  // never observed
        if (also_unseen && also_unseen(x, y, z)) continue;
        tree->updateNode(x, y, z, z < 0.0, false);
      }
    }
  }
  tree->updateInnerOccupancy();
  return tree;
}

TEST(OmplPathRepairer, AnApproachEndsAFailedRepairAtTheProvenPointNearestItsGoal) {
  const auto tree = corridorWithAnUnseenBand();
  const OctreePathValidator validator(tree, ValidatorParams{});
  const auto observed = validator.withUnknown(UnknownSpace::kOccupied);
  auto staysObserved = [&](const Path3& p) { return everySegmentFree(*observed, p); };
  const double radius = validator.params().robot.checkedRadius();
  const double band_near_edge = 3.0;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> gy(-1.0, 1.0), gx(3.2, 5.2);
  int approached = 0, beyond = 0;
  for (int seed = 0; seed < 20; ++seed) {
    const Eigen::Vector3d goal(gx(rng), gy(rng), 0.0);
    beyond += goal.x() >= 4.0;
    const Path3 path{{1.0, 0, 0}, goal};
    const PathVerdict verdict = validator.validate(path);
    ASSERT_FALSE(verdict.collision_free) << "seed " << seed;
    RepairParams params = unhurried();
    params.goal_search_radius = 0.1;  // a goal inside the band has no free point near it
    const RepairResult r = OmplPathRepairer(validator, params).repair(path, verdict);
    ASSERT_EQ(r.status, RepairStatus::kFailed) << "seed " << seed << ": nothing proven reaches the goal";
    EXPECT_EQ(r.failure_outcome, "truncated");
    EXPECT_TRUE(r.verdict.collision_free) << "seed " << seed;
    EXPECT_TRUE(validator.validate(r.points).collision_free) << "seed " << seed;
    EXPECT_TRUE(staysObserved(r.points)) << "seed " << seed << ": the approach entered the unseen band";
    // The same by geometry: the robot's disc never passes the band's near edge (x = 3.0); the raw
    // path does (the positive control).
    EXPECT_LE(farthestReach(r.points, radius), band_near_edge + 1e-6) << "seed " << seed;
    EXPECT_GT(farthestReach(path, radius), band_near_edge) << "seed " << seed;
    ASSERT_EQ(r.spans.size(), 1u);
    if (!r.spans[0].approached) continue;
    ++approached;
    EXPECT_NE(r.message.find("repair.approach"), std::string::npos) << r.message;
    const double before = (path[0] - goal).head<2>().norm();
    const double after = (r.points.back() - goal).head<2>().norm();
    EXPECT_NEAR(before - after, r.spans[0].approach_gain_m, 1e-9);
    EXPECT_GE(r.spans[0].approach_gain_m, 0.25);
    EXPECT_GT(r.points.back().x(), band_near_edge - 0.6) << "seed " << seed << ": it should end near the band";

    // Control: without the approach the same repair keeps only the robot's own point.
    params.approach = false;
    const RepairResult off = OmplPathRepairer(validator, params).repair(path, verdict);
    EXPECT_EQ(off.status, RepairStatus::kFailed);
    ASSERT_EQ(off.points.size(), 1u) << "seed " << seed;
    EXPECT_FALSE(off.spans.at(0).approached);
    // With on_failure: reject the original path comes back unchanged, as before.
    params.approach = true;
    params.on_failure = RepairFailurePolicy::kReject;
    const RepairResult rejected = OmplPathRepairer(validator, params).repair(path, verdict);
    EXPECT_EQ(rejected.points.size(), path.size());
    EXPECT_FALSE(rejected.spans.at(0).approached);
  }
  EXPECT_GE(approached, 18) << "most goals lie well beyond the band's near edge";
  EXPECT_GT(beyond, 3) << "some goals beyond the band (a free goal no detour reaches)";
  EXPECT_LT(beyond, 17) << "some goals in the band (a blocked goal with no free point near it)";
}

// The same corridor seen from where the robot stands (the shipped blind region, a viewpoint): the
// band above the cameras near the robot is unobserved as well, as it is at an episode's first
// observation. The approach still leaves the robot (the planning policy keeps the blind region above
// the cameras) and every segment it adds is free under that policy; the output passes the judging
// validator.
TEST(OmplPathRepairer, AnApproachLeavesARobotWhoseHeadBandIsUnseen) {
  const Eigen::Vector3d foot(1.0, 0.0, 0.0);
  const auto tree = corridorWithAnUnseenBand([&](double x, double y, double z) {  // above the views
    return z - 0.025 - 1.25 > std::hypot(x - foot.x(), y - foot.y()) + 0.036;
  });
  ValidatorParams judging;
  judging.viewpoint = Viewpoint{foot, 0.0};
  const OctreePathValidator validator(tree, judging);
  ValidatorParams planning_params = judging;
  planning_params.blind_scope = BlindScope::kOwnColumn;
  const OctreePathValidator planner(tree, planning_params);
  int approached = 0;
  for (const double gy : {-0.8, -0.3, 0.0, 0.4, 0.9}) {
    const Path3 path{foot, {5.0, gy, 0.0}};
    const PathVerdict verdict = validator.validate(path);
    ASSERT_FALSE(verdict.collision_free);
    const RepairResult r = OmplPathRepairer(validator, unhurried()).repair(path, verdict);
    ASSERT_EQ(r.status, RepairStatus::kFailed) << r.message;
    EXPECT_TRUE(validator.validate(r.points).collision_free) << gy;
    EXPECT_TRUE(everySegmentFree(planner, r.points)) << "goal y " << gy;
    EXPECT_LE(farthestReach(r.points, judging.robot.checkedRadius()), 3.0 + 1e-6) << "goal y " << gy;
    ASSERT_EQ(r.spans.size(), 1u);
    if (r.spans[0].approached) {
      ++approached;
      EXPECT_GT(r.points.back().x(), 2.4) << gy;
    }
  }
  EXPECT_EQ(approached, 5) << "every goal beyond the band is approached from the robot";
}

}  // namespace
}  // namespace aonav::planning
