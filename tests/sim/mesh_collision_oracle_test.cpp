// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"
#include "aonav/sim/nav_mesh.hpp"
#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "support/shared_data.hpp"

namespace aonav::sim {
namespace {

TEST(MeshCollisionOracle, AgreesWithAnalyticCylinderBoxGeometry) {
  const BoxScene boxes = generateDemoRoom({});
  const MeshCollisionOracle oracle(toMesh(boxes));
  const OracleRobot robot;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> x(0.2, 6.8), y(0.2, 4.8), angle(-kPi, kPi), len(0.0, 2.0);
  int hits = 0, checked = 0;
  for (int i = 0; i < 800; ++i) {
    const Eigen::Vector3d a(x(rng), y(rng), 0.0);
    const double th = angle(rng);
    const Eigen::Vector3d b = a + len(rng) * Eigen::Vector3d(std::cos(th), std::sin(th), 0);
    // Analytic truth with a margin band so that GJK tolerance cannot flip the answer.
    double clearance = 1e9;
    for (const SceneBox& s : boxes.boxes()) {
      if (s.label == "floor") continue;
      if (s.box.max().z() < robot.bottom || s.box.min().z() > robot.top) continue;
      clearance = std::min(clearance, segmentRectangleDistance(a.head<2>(), b.head<2>(),
                                                               s.box.min().head<2>(),
                                                               s.box.max().head<2>()) -
                                          robot.radius);
    }
    if (std::fabs(clearance) < 1e-4) continue;
    ++checked;
    const bool truth = clearance < 0;
    hits += truth;
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), truth) << a.transpose() << " -> " << b.transpose();
    EXPECT_EQ(boxes.sweptCylinderCollides(a, b, robot.radius, robot.bottom, robot.top), truth);
  }
  EXPECT_GT(hits, 100);
  EXPECT_GT(checked - hits, 100);
}

TEST(MeshCollisionOracle, ObstaclesBelowTheClearanceDoNotCount) {
  TriangleMesh mesh;
  const auto rug = mesh.addObject({"rug", "", {1, 1, 1}, {}});
  mesh.addBox({-1, -1, 0}, {1, 1, 0.05}, rug, {1, 1, 1});
  const MeshCollisionOracle oracle(mesh);
  OracleRobot robot;
  EXPECT_FALSE(oracle.collidesAt({0, 0, 0}, robot));
  robot.bottom = 0.01;
  EXPECT_TRUE(oracle.collidesAt({0, 0, 0}, robot));
}

// Scenes built triangle by triangle, with answers that follow from their analytic geometry.
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

void addTriangle(TriangleMesh& mesh, const Vec3& p, const Vec3& q, const Vec3& r) {
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const Vec3* v : {&p, &q, &r}) {
    mesh.vertices.push_back(v->cast<float>());
    mesh.colors.push_back({128, 128, 128});
  }
  mesh.triangles.push_back({base, base + 1, base + 2});
  mesh.triangle_object.push_back(0);
}

void addQuad(TriangleMesh& mesh, const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3) {
  addTriangle(mesh, p0, p1, p2);
  addTriangle(mesh, p0, p2, p3);
}

// The horizontal rectangle [x0, x1] x [y0, y1] at height z.
void addFloor(TriangleMesh& mesh, double x0, double x1, double y0, double y1, double z) {
  addQuad(mesh, Vec3(x0, y0, z), Vec3(x1, y0, z), Vec3(x1, y1, z), Vec3(x0, y1, z));
}

// A local scene turned by `yaw` about z, then shifted.
struct Placement {
  double yaw = 0;
  Vec3 shift = Vec3::Zero();
  Vec3 operator()(const Vec3& p_local) const {
    return Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * p_local + shift;
  }
};

// The 12 triangles of the box [lo, hi] given in local coordinates.
void addBox(TriangleMesh& mesh, const Vec3& lo, const Vec3& hi, const Placement& place = {}) {
  std::array<Vec3, 8> c;
  for (int i = 0; i < 8; ++i) {
    c[i] = place(Vec3(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()));
  }
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) addQuad(mesh, c[f[0]], c[f[1]], c[f[2]], c[f[3]]);
}

bool sweepHits(const TriangleMesh& mesh, const Vec3& a, const Vec3& b, const OracleRobot& robot) {
  return MeshCollisionOracle(mesh).sweepCollides(a, b, robot);
}

// The default robot (radius 0.1, z in [0.1, 1.5]) swept from local (-1, 0) to (1, 0) at several
// headings and positions, against one box it misses by 1 mm or overlaps by 1 mm.
TEST(MeshCollisionOracle, LevelSweepMissesABoxAtOneMillimetreAndHitsItAtOneMillimetreOverlap) {
  const OracleRobot robot;
  const double r = robot.radius;
  for (const double yaw : {0.0, 0.5236, kPi / 4, 2.042, -2.7}) {
    const Placement place{yaw, Vec3(3.7, -2.1, 0.4)};
    const Vec3 a = place(Vec3(-1, 0, 0)), b = place(Vec3(1, 0, 0));
    for (const double gap : {1e-3, -1e-3}) {
      const double d = r + gap;
      const double u = d / std::sqrt(2.0);
      const std::vector<std::pair<std::string, Eigen::AlignedBox3d>> boxes = {
          {"beside the middle, left", {Vec3(-0.2, d, 0), Vec3(0.2, d + 0.3, 1)}},
          {"beside the middle, right", {Vec3(-0.3, -d - 0.3, 0), Vec3(0.1, -d, 1)}},
          {"beyond the end cap", {Vec3(1 + d, -0.2, 0), Vec3(1.3 + d, 0.2, 1)}},
          {"before the start cap", {Vec3(-1.3 - d, -0.2, 0), Vec3(-1 - d, 0.2, 1)}},
          {"corner at 45 degrees off the end cap", {Vec3(1 + u, u, 0), Vec3(1.4 + u, 0.4 + u, 1)}},
      };
      for (const auto& [name, box] : boxes) {
        TriangleMesh mesh;
        addBox(mesh, box.min(), box.max(), place);
        const MeshCollisionOracle oracle(mesh);
        EXPECT_EQ(oracle.sweepCollides(a, b, robot), gap < 0)
            << name << ", yaw " << yaw << ", gap " << gap;
        EXPECT_EQ(oracle.sweepCollides(b, a, robot), gap < 0) << name << " (reversed)";
      }
    }
    // The end caps are round: a corner inside a square end's reach but 3 mm outside the disc.
    TriangleMesh mesh;
    addBox(mesh, Vec3(1.05, 0.09, 0), Vec3(1.4, 0.4, 1), place);
    EXPECT_FALSE(sweepHits(mesh, a, b, robot)) << "yaw " << yaw;
  }
}

TEST(MeshCollisionOracle, ThinPoleBesideLevelAndClimbingSweepsIsHitAtOneMillimetreOverlap) {
  const OracleRobot robot;
  const double r = robot.radius;
  for (const double climb : {0.0, 0.01, 0.3}) {
    const Vec3 a(0, 0, 0), b(1, 0, climb);
    for (const double along : {0.035, 0.2537, 0.5013, 0.525, 0.775}) {
      for (const double gap : {1e-3, -1e-3}) {
        TriangleMesh mesh;  // a 2 cm square pole from below the floor to above the robot
        addBox(mesh, Vec3(along - 0.01, r + gap, -1), Vec3(along + 0.01, r + gap + 0.02, 3));
        EXPECT_EQ(sweepHits(mesh, a, b, robot), gap < 0) << "climb " << climb << " at " << along;
      }
      TriangleMesh in_the_way;
      addBox(in_the_way, Vec3(along - 0.01, -0.01, -1), Vec3(along + 0.01, 0.01, 3));
      EXPECT_TRUE(sweepHits(in_the_way, a, b, robot));
    }
    for (const double gap : {1e-3, -1e-3}) {
      TriangleMesh mesh;
      addBox(mesh, Vec3(1 + r + gap, -0.01, -1), Vec3(1 + r + gap + 0.02, 0.01, 3));
      EXPECT_EQ(sweepHits(mesh, a, b, robot), gap < 0) << "beyond the end, climb " << climb;
    }
  }
}

TEST(MeshCollisionOracle, TableTopJustAboveTheVolumeIsMissedAndJustBelowItIsHit) {
  OracleRobot robot;
  robot.top = 0.7;
  const Vec3 a(-1, 0, 0.2), b(1, 0, 0.2);  // under the table, on a floor at 0.2 m
  for (const double gap : {1e-3, -1e-3}) {
    TriangleMesh mesh;
    addBox(mesh, Vec3(-0.4, -0.5, 0.2 + robot.top + gap),
           Vec3(0.4, 0.5, 0.2 + robot.top + gap + 0.04));
    const MeshCollisionOracle oracle(mesh);
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), gap < 0) << gap;
    EXPECT_EQ(oracle.collidesAt(Vec3(0, 0, 0.2), robot), gap < 0) << gap;
    EXPECT_FALSE(oracle.collidesAt(Vec3(-0.4 - robot.radius - 1e-3, 0, 0.2), robot));
  }
}

TEST(MeshCollisionOracle, LowBoxJustBelowTheClearanceIsSteppedOverAndJustAboveItIsHit) {
  const OracleRobot robot;
  const Vec3 a(-1, 0, 0.2), b(1, 0, 0.2);
  for (const double gap : {1e-3, -1e-3}) {
    TriangleMesh mesh;
    addBox(mesh, Vec3(-0.3, -0.3, 0.2), Vec3(0.3, 0.3, 0.2 + robot.bottom + gap));
    const MeshCollisionOracle oracle(mesh);
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), gap > 0) << gap;
    EXPECT_EQ(oracle.collidesAt(Vec3(0, 0, 0.2), robot), gap > 0) << gap;
  }
}

TEST(MeshCollisionOracle, TriangleLargerThanTheWholeSweepIsHitWithTheVolumeInsideIt) {
  const OracleRobot robot;
  const Vec3 a(0.3, -0.2, 0), b(1.1, 0.4, 0);
  const auto huge = [](double z0, double dzdx, double dzdy) {
    TriangleMesh mesh;
    const auto at = [&](double x, double y) { return Vec3(x, y, z0 + dzdx * x + dzdy * y); };
    addTriangle(mesh, at(-50, -50), at(50, -50), at(0, 60));
    return mesh;
  };
  // Horizontal at height z0: level hit, and hit climbing to 0.2 m (the top then reaches 1.7 m).
  const std::array<std::tuple<double, bool, bool>, 3> cases = {
      {{0.8, true, true}, {1.6, false, true}, {0.05, false, false}}};
  for (const auto& [z0, level_hit, climbing_hit] : cases) {
    const MeshCollisionOracle oracle(huge(z0, 0, 0));
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), level_hit) << z0;
    EXPECT_EQ(oracle.collidesAt(a, robot), level_hit) << z0;
    EXPECT_EQ(oracle.sweepCollides(a, b + Vec3(0, 0, 0.2), robot), climbing_hit) << z0;
  }
  // Tilted: only a band of it lies inside the slab, and that band contains the sweep's projection.
  const MeshCollisionOracle tilted(huge(0.9, 0.2, -0.1));
  EXPECT_TRUE(tilted.sweepCollides(a, b, robot));
  EXPECT_TRUE(tilted.collidesAt(b, robot));
  EXPECT_FALSE(tilted.collidesAt(Vec3(10, 0, 0), robot));  // the plane is at 2.9 m there
}

// A planar ramp rising 10 degrees along x from x = 0 to x = 3; the robot walks up its surface.
TEST(MeshCollisionOracle, BoxOnATenDegreeRampIsHitExactlyWhereTheVolumeReachesIt) {
  const double slope = std::tan(10 * kPi / 180);
  const OracleRobot robot;
  const double r = robot.radius;
  TriangleMesh ramp;
  addQuad(ramp, Vec3(0, -1, 0), Vec3(3, -1, 3 * slope), Vec3(3, 1, 3 * slope), Vec3(0, 1, 0));
  const Vec3 a(0.2, 0, 0.2 * slope), b(2.5, 0, 2.5 * slope);
  EXPECT_FALSE(sweepHits(ramp, a, b, robot));
  // A box across x in [1.5, 1.6]: the volume is lowest over it when its disc just touches x = 1.5
  // (foot at 1.5 - r), highest when the disc leaves x = 1.6 (foot at 1.6 + r).
  const double lowest_bottom = slope * (1.5 - r) + robot.bottom;
  const double highest_top = slope * (1.6 + r) + robot.top;
  for (const double gap : {1e-3, -1e-3}) {
    TriangleMesh low = ramp;
    addBox(low, Vec3(1.5, -0.5, 0), Vec3(1.6, 0.5, lowest_bottom + gap));
    EXPECT_EQ(sweepHits(low, a, b, robot), gap > 0) << "low box, gap " << gap;
    EXPECT_EQ(sweepHits(low, b, a, robot), gap > 0) << "low box, downhill, gap " << gap;
    TriangleMesh beam = ramp;
    addBox(beam, Vec3(1.5, -0.5, highest_top + gap), Vec3(1.6, 0.5, highest_top + gap + 0.1));
    EXPECT_EQ(sweepHits(beam, a, b, robot), gap < 0) << "beam, gap " << gap;
    EXPECT_EQ(sweepHits(beam, b, a, robot), gap < 0) << "beam, downhill, gap " << gap;
  }
}

// Floor at 0 up to x = 1, a riser, and a floor at 0.15 beyond.
TEST(MeshCollisionOracle, StepOf15cmIsClimbedWithoutContactOnlyWhenTheClearanceClearsItsEdge) {
  TriangleMesh step;
  addFloor(step, -1, 1, -1, 1, 0);
  addQuad(step, Vec3(1, -1, 0), Vec3(1, 1, 0), Vec3(1, 1, 0.15), Vec3(1, -1, 0.15));
  addFloor(step, 1, 3, -1, 1, 0.15);
  const MeshCollisionOracle oracle(step);
  // Climbing straight from (0.5, 0, 0) to (1.5, 0, 0.15): the foot is at 0.15 (x - 0.5); the disc
  // first reaches the edge (x = 1, z = 0.15) with the foot at x = 0.9, 0.06 m up. So the volume
  // touches the step iff bottom <= 0.09.
  const Vec3 a(0.5, 0, 0), b(1.5, 0, 0.15);
  for (const double gap : {1e-3, -1e-3}) {
    OracleRobot robot;
    robot.bottom = 0.09 + gap;
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), gap < 0) << gap;
    EXPECT_EQ(oracle.sweepCollides(b, a, robot), gap < 0) << gap;
  }
  const OracleRobot robot;
  EXPECT_TRUE(oracle.sweepCollides(a, Vec3(1.5, 0, 0), robot));  // level into the riser
  EXPECT_FALSE(oracle.sweepCollides(Vec3(1.2, 0, 0.15), Vec3(2.5, 0.3, 0.15), robot));
  EXPECT_TRUE(oracle.collidesAt(Vec3(0.95, 0, 0), robot));
  EXPECT_FALSE(oracle.collidesAt(Vec3(0.85, 0, 0), robot));
  EXPECT_FALSE(oracle.sweepCollides(Vec3(0.85, 0, 0), Vec3(0.85, 0, 0.15), robot));  // straight up
}

// A 5 x 4 m floor at z = 0 with a 1 x 1 m stairwell x in [2, 3], y in [-0.5, 0.5].
TriangleMesh floorWithStairwell() {
  TriangleMesh mesh;
  addFloor(mesh, 0, 2, -2, 2, 0);
  addFloor(mesh, 3, 5, -2, 2, 0);
  addFloor(mesh, 2, 3, -2, -0.5, 0);
  addFloor(mesh, 2, 3, 0.5, 2, 0);
  return mesh;
}

// The footprint disc (radius 0.1) leaves the floor when its centre is 0.1 past the hole's edge.
TEST(MeshCollisionOracle, FloorSupportEndsWhereTheFootprintLeavesTheFloorAtAStairwell) {
  const MeshCollisionOracle oracle(floorWithStairwell());
  const double radius = 0.1, band = 0.05;
  // Foot points 1 cm apart from x = 0.503, so that none grazes the edge.
  const auto p = oracle.firstUnsupported(Vec3(0.503, 0, 0), Vec3(4.503, 0, 0), radius, band);
  ASSERT_TRUE(p.has_value());
  EXPECT_GT(p->x(), 2.1);
  EXPECT_LE(p->x(), 2.1 + 0.01);
  EXPECT_NEAR(p->y(), 0, 1e-12);
  // Diagonally at 30 degrees, entering through the x = 2 edge.
  const Vec3 start(1.5, -0.3, 0), direction(std::cos(kPi / 6), std::sin(kPi / 6), 0);
  const auto q = oracle.firstUnsupported(start, start + 1.2 * direction, radius, band);
  ASSERT_TRUE(q.has_value());
  const Vec3 leaves = start + (0.6 / std::cos(kPi / 6)) * direction;
  EXPECT_GT((*q - leaves).dot(direction), 0);
  EXPECT_LE((*q - leaves).norm(), 0.01);
  // Alongside the hole: at y = 0.45 the disc still overlaps the floor beyond y = 0.5; at 0.39 not.
  EXPECT_FALSE(oracle.firstUnsupported(Vec3(0.503, 0.45, 0), Vec3(4.503, 0.45, 0), radius, band));
  const auto s = oracle.firstUnsupported(Vec3(0.503, 0.39, 0), Vec3(4.503, 0.39, 0), radius, band);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->x(), 2.105, 0.0051);
  // Over a path: the first unsupported point is in its third segment.
  const Path3 path{Vec3(0.5, 1, 0), Vec3(1.5, 1, 0), Vec3(1.503, 0, 0), Vec3(4.503, 0, 0)};
  const auto t = oracle.pathFirstUnsupported(path, radius, band);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(t->x(), 2.105, 0.0051);
  EXPECT_NEAR(t->y(), 0, 1e-12);
  // Standing in the hole, or floating above the floor: unsupported at once.
  EXPECT_EQ(oracle.firstUnsupported(Vec3(2.5, 0, 0), Vec3(2.6, 0, 0), radius, band),
            Vec3(2.5, 0, 0));
  EXPECT_EQ(oracle.firstUnsupported(Vec3(0.5, 0, 0.2), Vec3(1, 0, 0.2), radius, band),
            Vec3(0.5, 0, 0.2));
  EXPECT_EQ(oracle.pathFirstUnsupported({Vec3(2.5, 0, 0)}, radius, band), Vec3(2.5, 0, 0));
  EXPECT_FALSE(oracle.pathFirstUnsupported({Vec3(1, 0, 0)}, radius, band));
  EXPECT_THROW(oracle.firstUnsupported(Vec3(0, 0, 0), Vec3(1, 0, 0), -0.1, band), InvalidArgument);
}

TEST(MeshCollisionOracle, FloorSupportEndsOneRadiusBeyondADropOffEdge) {
  TriangleMesh mesh;
  addFloor(mesh, 0, 2, -1, 1, 0);
  addQuad(mesh, Vec3(2, -1, -0.5), Vec3(2, 1, -0.5), Vec3(2, 1, 0), Vec3(2, -1, 0));  // the drop
  addFloor(mesh, 2, 4, -1, 1, -0.5);
  const MeshCollisionOracle oracle(mesh);
  const auto p = oracle.firstUnsupported(Vec3(1.003, 0, 0), Vec3(3.003, 0, 0), 0.1, 0.05);
  ASSERT_TRUE(p.has_value());
  EXPECT_GT(p->x(), 2.1);
  EXPECT_LE(p->x(), 2.11);
  // With a band that reaches the lower floor, the foot line stays supported.
  EXPECT_FALSE(oracle.firstUnsupported(Vec3(1, 0, 0), Vec3(3, 0, 0), 0.1, 0.6));
}

TEST(MeshCollisionOracle, TenDegreeRampStaysSupportedAndAFootLineLeavingItIsNot) {
  const double slope = std::tan(10 * kPi / 180);
  const double top = 2 * slope;
  TriangleMesh mesh;
  addFloor(mesh, -1, 0, -1, 1, 0);
  addQuad(mesh, Vec3(0, -1, 0), Vec3(2, -1, top), Vec3(2, 1, top), Vec3(0, 1, 0));
  addFloor(mesh, 2, 3, -1, 1, top);
  const MeshCollisionOracle oracle(mesh);
  const Path3 on_surface{Vec3(-0.5, 0, 0), Vec3(0, 0, 0), Vec3(2, 0, top), Vec3(2.8, 0.3, top)};
  EXPECT_FALSE(oracle.pathFirstUnsupported(on_surface, 0.1, 0.02));
  // A level foot line from x = 0.2 into the rising ramp: the lowest surface under the disc,
  // slope (x - 0.1), leaves the band above the foot at x = 0.2 + 0.02 / slope + 0.1.
  const double z0 = 0.2 * slope;
  const auto p = oracle.firstUnsupported(Vec3(0.2, 0, z0), Vec3(1.8, 0, z0), 0.1, 0.02);
  ASSERT_TRUE(p.has_value());
  const double leaves = 0.2 + 0.02 / slope + 0.1;
  EXPECT_GT(p->x(), leaves);
  EXPECT_LE(p->x(), leaves + 0.01);
}

// Queries are const and keep no state: several threads at once give the sequential answers.
TEST(MeshCollisionOracle, ConcurrentQueriesGiveTheSequentialAnswers) {
  const TriangleMesh mesh = loadSceneMesh("builtin:1", {});
  const MeshCollisionOracle oracle(mesh);
  const Eigen::AlignedBox3d bounds = mesh.bounds();
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> x(bounds.min().x(), bounds.max().x()),
      y(bounds.min().y(), bounds.max().y()), step(-1.5, 1.5), rise(-0.1, 0.1);
  std::vector<Path3> paths;
  for (int i = 0; i < 400; ++i) {
    const Vec3 a(x(rng), y(rng), 0);
    const Vec3 b = a + Vec3(step(rng), step(rng), i % 2 ? 0.0 : rise(rng));
    paths.push_back({a, b, b + Vec3(step(rng), step(rng), 0)});
  }
  const auto answers = [&] {
    std::vector<int> out;
    for (const Path3& path : paths) {
      out.push_back(oracle.pathCollides(path, OracleRobot{}));
      out.push_back(oracle.pathFirstUnsupported(path, 0.1, 0.05).has_value());
    }
    return out;
  };
  const std::vector<int> sequential = answers();
  std::vector<std::vector<int>> concurrent(4);
  std::vector<std::thread> threads;
  for (auto& result : concurrent) threads.emplace_back([&] { result = answers(); });
  for (auto& thread : threads) thread.join();
  for (const auto& result : concurrent) EXPECT_EQ(result, sequential);
  EXPECT_GT(std::count(sequential.begin(), sequential.end(), 1), 100);
}

// The randomized comparison's reference, written independently of the oracle: the horizontal
// distance from c to the part of a triangle inside the slab [z_lo, z_hi] is attained on that
// part's boundary (edges clipped to the slab, cross-sections at the two planes) unless the vertical
// line through c pierces the triangle inside the slab.
bool referenceTouches(const std::array<Vec3, 3>& t, const Vec2& c, double z_lo, double z_hi,
                      double radius) {
  const auto within = [&](const Vec2& p, const Vec2& q) {
    const Vec2 d = q - p;
    const double s =
        d.squaredNorm() > 0 ? std::clamp((c - p).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    return (p + s * d - c).norm() <= radius;
  };
  for (int i = 0; i < 3; ++i) {
    const Vec3& p = t[i];
    const Vec3& q = t[(i + 1) % 3];
    double s0 = 0, s1 = 1;
    if (p.z() == q.z()) {
      if (p.z() < z_lo || p.z() > z_hi) continue;
    } else {
      double u = (z_lo - p.z()) / (q.z() - p.z()), v = (z_hi - p.z()) / (q.z() - p.z());
      if (u > v) std::swap(u, v);
      s0 = std::max(0.0, u);
      s1 = std::min(1.0, v);
      if (s0 > s1) continue;
    }
    if (within((p + s0 * (q - p)).head<2>(), (p + s1 * (q - p)).head<2>())) return true;
  }
  for (const double h : {z_lo, z_hi}) {
    std::vector<Vec2> cut;
    for (int i = 0; i < 3; ++i) {
      const Vec3& p = t[i];
      const Vec3& q = t[(i + 1) % 3];
      if (p.z() == h) cut.push_back(p.head<2>());
      if ((p.z() < h && q.z() > h) || (p.z() > h && q.z() < h)) {
        cut.push_back((p + (h - p.z()) / (q.z() - p.z()) * (q - p)).head<2>());
      }
    }
    for (const Vec2& p : cut) {
      for (const Vec2& q : cut) {
        if (within(p, q)) return true;
      }
    }
  }
  const Vec2 e1 = (t[1] - t[0]).head<2>(), e2 = (t[2] - t[0]).head<2>(), w = c - t[0].head<2>();
  const double det = e1.x() * e2.y() - e1.y() * e2.x();
  if (std::fabs(det) > 1e-12) {
    const double l1 = (w.x() * e2.y() - w.y() * e2.x()) / det;
    const double l2 = (e1.x() * w.y() - e1.y() * w.x()) / det;
    if (l1 >= 0 && l2 >= 0 && l1 + l2 <= 1) {
      const double z = t[0].z() + l1 * (t[1].z() - t[0].z()) + l2 * (t[2].z() - t[0].z());
      if (z >= z_lo && z <= z_hi) return true;
    }
  }
  return false;
}

std::vector<std::array<Vec3, 3>> trianglesOf(const TriangleMesh& mesh) {
  std::vector<std::array<Vec3, 3>> out;
  for (const auto& t : mesh.triangles) {
    out.push_back({mesh.vertices[t[0]].cast<double>(), mesh.vertices[t[1]].cast<double>(),
                   mesh.vertices[t[2]].cast<double>()});
  }
  return out;
}

// Poses every 1 mm or less along a -> b, each tested against every triangle.
bool referenceSweepCollides(const std::vector<std::array<Vec3, 3>>& triangles, const Vec3& a,
                            const Vec3& b, const OracleRobot& robot) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 1e-3)));
  for (const auto& t : triangles) {
    // Skip triangles that cannot reach the whole sweep's box (speed only).
    Eigen::AlignedBox3d reach(a.cwiseMin(b) - Vec3(robot.radius, robot.radius, -robot.bottom),
                              a.cwiseMax(b) + Vec3(robot.radius, robot.radius, robot.top));
    Eigen::AlignedBox3d box(t[0]);
    box.extend(t[1]);
    box.extend(t[2]);
    if (!reach.intersects(box)) continue;
    for (int k = 0; k <= n; ++k) {
      const Vec3 p = a + (static_cast<double>(k) / n) * (b - a);
      if (referenceTouches(t, p.head<2>(), p.z() + robot.bottom, p.z() + robot.top, robot.radius)) {
        return true;
      }
    }
  }
  return false;
}

bool referenceSupported(const std::vector<std::array<Vec3, 3>>& triangles, const Vec3& p,
                        double radius, double band) {
  for (const auto& t : triangles) {
    if (referenceTouches(t, p.head<2>(), p.z() - band, p.z() + band, radius)) return true;
  }
  return false;
}

// Random triangles: general, horizontal, vertical and degenerate (collinear or repeated vertices).
TriangleMesh randomSoup(std::mt19937& rng, int count, double z_lo, double z_hi) {
  std::uniform_real_distribution<double> xy(-1.2, 1.2), z(z_lo, z_hi), size(0.02, 0.8), unit(-1, 1);
  TriangleMesh mesh;
  for (int i = 0; i < count; ++i) {
    const Vec3 c(xy(rng), xy(rng), z(rng));
    const double s = size(rng);
    const auto offset = [&] { return Vec3(s * unit(rng), s * unit(rng), s * unit(rng)); };
    Vec3 p = c + offset(), q = c + offset(), r = c + offset();
    switch (i % 4) {
      case 1:  // horizontal
        p.z() = q.z() = r.z() = c.z();
        break;
      case 2: {  // vertical
        const Vec3 along(unit(rng), unit(rng), 0);
        q = p + Vec3(0, 0, s * unit(rng));
        r = p + s * along + Vec3(0, 0, s * unit(rng));
        break;
      }
      case 3:  // degenerate
        if (unit(rng) > 0) {
          r = p + 2.3 * (q - p);
        } else {
          r = q;
        }
        break;
      default:
        break;
    }
    addTriangle(mesh, p, q, r);
  }
  return mesh;
}

TEST(MeshCollisionOracle, AgreesWithADenseBruteForceReferenceOnRandomTriangleSoups) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> xy(-1, 1), z(-0.2, 0.2), radius(0.05, 0.3), bottom(0, 0.3),
      height(0.2, 1.5), length(0, 1), heading(-kPi, kPi), climb(-0.15, 0.15), steep(-0.3, 0.3);
  const double kBand = 1e-3;  // grazing: the answer changes within 1 mm
  int hits = 0, misses = 0, grazing = 0;
  for (int soup = 0; soup < 300; ++soup) {
    const TriangleMesh mesh = randomSoup(rng, 12, -0.3, 1.9);
    const auto triangles = trianglesOf(mesh);
    const MeshCollisionOracle oracle(mesh);
    for (int i = 0; i < 6; ++i) {
      OracleRobot robot;
      robot.radius = radius(rng);
      robot.bottom = bottom(rng);
      robot.top = robot.bottom + height(rng);
      const Vec3 a(xy(rng), xy(rng), z(rng));
      const double th = heading(rng);
      const Vec3 dir(std::cos(th), std::sin(th), 0);
      Vec3 b = a;
      if (i < 3) b = a + length(rng) * dir;                                  // level
      if (i == 4) b = a + length(rng) * dir + Vec3(0, 0, climb(rng));        // ramp
      if (i == 5) b = a + 0.3 * length(rng) * dir + Vec3(0, 0, steep(rng));  // step
      OracleRobot grown = robot, shrunk = robot;
      grown.radius += kBand;
      grown.bottom -= kBand;
      grown.top += kBand;
      shrunk.radius -= kBand;
      shrunk.bottom += kBand;
      shrunk.top -= kBand;
      const bool may_hit = referenceSweepCollides(triangles, a, b, grown);
      const bool must_hit = may_hit && referenceSweepCollides(triangles, a, b, shrunk);
      if (may_hit && !must_hit) {
        ++grazing;
        continue;
      }
      hits += must_hit;
      misses += !may_hit;
      ASSERT_EQ(oracle.sweepCollides(a, b, robot), must_hit)
          << "soup " << soup << " segment " << i << ": " << a.transpose() << " -> "
          << b.transpose();
      if (i == 3) {
        ASSERT_EQ(oracle.collidesAt(a, robot), must_hit) << "soup " << soup;
      }
    }
  }
  EXPECT_GT(hits, 300);
  EXPECT_GT(misses, 300);
  EXPECT_LT(grazing, 60);
}

// Floors of random flat and tilted pieces near z = 0: the first unsupported foot point must be one
// the reference may call unsupported, after points it calls supported.
TEST(MeshCollisionOracle, FloorSupportAgreesWithABruteForceReferenceOnRandomFloorPieces) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> xy(-1, 1), radius(0.05, 0.3), band(0.01, 0.1),
      length(0, 1.5), heading(-kPi, kPi);
  int unsupported = 0, midway = 0, supported = 0;
  for (int soup = 0; soup < 200; ++soup) {
    TriangleMesh mesh = randomSoup(rng, 24, -0.03, 0.03);
    mesh.append(randomSoup(rng, 4, -0.5, 1.5));
    const auto triangles = trianglesOf(mesh);
    const MeshCollisionOracle oracle(mesh);
    for (int i = 0; i < 4; ++i) {
      const double r = radius(rng), h = band(rng), th = heading(rng);
      const Vec3 a(xy(rng), xy(rng), 0);
      const Vec3 b = a + length(rng) * Vec3(std::cos(th), std::sin(th), 0.05 * (i - 1));
      const auto first = oracle.firstUnsupported(a, b, r, h);
      const double n = std::max(1.0, std::ceil((b - a).norm() / 0.01));
      bool found = false;
      double k = 0;
      for (; k <= n && !found; ++k) {
        const Vec3 p = a + (k / n) * (b - a);
        found = first.has_value() && (*first - p).norm() < 1e-12;
        if (found) {
          ASSERT_FALSE(
              referenceSupported(triangles, p, std::max(0.0, r - 1e-3), std::max(0.0, h - 1e-3)))
              << "soup " << soup << ": reported unsupported at " << p.transpose();
        } else {
          ASSERT_TRUE(referenceSupported(triangles, p, r + 1e-3, h + 1e-3))
              << "soup " << soup << ": missed the unsupported point " << p.transpose();
        }
      }
      ASSERT_EQ(found, first.has_value()) << "soup " << soup << ": not a walked foot point";
      unsupported += first.has_value();
      midway += first.has_value() && k > 1;
      supported += !first.has_value();
    }
  }
  EXPECT_GT(unsupported, 100);
  EXPECT_GT(midway, 50);
  EXPECT_GT(supported, 50);
}

}  // namespace
}  // namespace aonav::sim
