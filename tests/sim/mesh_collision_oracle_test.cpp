// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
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

// A 5 cm rug: beside it, the footprint over its edge, it is below the clearance and with a 1 cm
// clearance it is hit; standing on it, it is the floor and never counts.
TEST(MeshCollisionOracle, ObstaclesBelowTheClearanceDoNotCount) {
  TriangleMesh mesh;
  const auto rug = mesh.addObject({"rug", "", {1, 1, 1}, {}});
  mesh.addBox({-1, -1, 0}, {1, 1, 0.05}, rug, {1, 1, 1});
  const MeshCollisionOracle oracle(mesh);
  OracleRobot robot;
  EXPECT_FALSE(oracle.collidesAt({1.05, 0, 0}, robot));
  EXPECT_FALSE(oracle.collidesAt({0, 0, 0}, robot));
  robot.bottom = 0.01;
  EXPECT_TRUE(oracle.collidesAt({1.05, 0, 0}, robot));
  EXPECT_FALSE(oracle.collidesAt({0, 0, 0}, robot));  // on the rug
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

// No floor here: the foot height stands in for it, except on the box, whose top is the floor there.
TEST(MeshCollisionOracle, LowBoxJustBelowTheClearanceIsSteppedOverAndJustAboveItIsHit) {
  const OracleRobot robot;
  const Vec3 a(-1, 0, 0.2), b(1, 0, 0.2);
  for (const double gap : {1e-3, -1e-3}) {
    TriangleMesh mesh;
    addBox(mesh, Vec3(-0.3, -0.3, 0.2), Vec3(0.3, 0.3, 0.2 + robot.bottom + gap));
    const MeshCollisionOracle oracle(mesh);
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), gap > 0) << gap;
    EXPECT_EQ(oracle.collidesAt(Vec3(-0.35, 0, 0.2), robot), gap > 0) << gap;
    EXPECT_FALSE(oracle.collidesAt(Vec3(0, 0, 0.2), robot)) << gap;  // standing on its top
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
TEST(MeshCollisionOracle, StepOf15cmIsWalkedIntoUnlessTheClearanceClearsItsRiser) {
  TriangleMesh step;
  addFloor(step, -1, 1, -1, 1, 0);
  addQuad(step, Vec3(1, -1, 0), Vec3(1, 1, 0), Vec3(1, 1, 0.15), Vec3(1, -1, 0.15));
  addFloor(step, 1, 3, -1, 1, 0.15);
  const MeshCollisionOracle oracle(step);
  // From (0.5, 0, 0) to (1.5, 0, 0.15): the body stands on the lower floor until the foot crosses
  // x = 1, and its disc reaches the riser (x = 1, z in [0, 0.15]) from foot x = 0.9. So it touches
  // the step iff bottom <= 0.15, either way. (Before the body stood on the mesh floor it stood at
  // the path's foot height, 0.06 m up the line there, and the answer was bottom <= 0.09.)
  const Vec3 a(0.5, 0, 0), b(1.5, 0, 0.15);
  for (const double gap : {1e-3, -1e-3}) {
    OracleRobot robot;
    robot.bottom = 0.15 + gap;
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

// A 0.14 m box on a floor. Fails on the oracle that put the body at the path's foot height: the
// path given 0.14 m above the floor was free (its body's bottom at 0.24 m, above the box).
TEST(MeshCollisionOracle, PathGivenAboveTheFloorIsJudgedStandingOnTheFloor) {
  TriangleMesh mesh;
  addFloor(mesh, -2, 2, -2, 2, 0);
  addBox(mesh, Vec3(-0.2, -0.2, 0), Vec3(0.2, 0.2, 0.14));
  const MeshCollisionOracle oracle(mesh);
  const OracleRobot robot;  // radius 0.1, body from 0.1 to 1.5 above its floor
  for (const double given : {0.14, 0.0, 0.07, -0.05}) {
    const Vec3 up(0, 0, given);
    EXPECT_TRUE(oracle.sweepCollides(Vec3(-1, 0, 0) + up, Vec3(1, 0, 0) + up, robot)) << given;
    EXPECT_TRUE(
        oracle.pathCollides({Vec3(-1, 1, 0) + up, Vec3(-1, 0, 0) + up, Vec3(1, 0, 0) + up}, robot))
        << given;
    EXPECT_TRUE(oracle.collidesAt(Vec3(-0.25, 0, 0) + up, robot)) << given;  // disc over its edge
    // Beside it (1 cm clear of the footprint): free.
    EXPECT_FALSE(oracle.sweepCollides(Vec3(-1, 0.31, 0) + up, Vec3(1, 0.31, 0) + up, robot));
    EXPECT_FALSE(oracle.collidesAt(Vec3(-0.31, 0, 0) + up, robot)) << given;
  }
  // A foot given higher than the band above the floor has no floor: its own height stands in.
  EXPECT_FALSE(oracle.sweepCollides(Vec3(-1, 0, 0.25), Vec3(1, 0, 0.25), robot));
}

// A FORWARD of 0.25 m whose floor steps up 0.1 m (x = 0.12) under an overhang (x from 0.3):
// the body on the higher floor reaches 0.1 m higher than at the start. Fails on the oracle that
// put the body at the foot height the move gives (the start's, both ends): it missed the 1.59 m
// overhang.
TEST(MeshCollisionOracle, ForwardOntoAStepUpUnderALowOverhangTouchesItFromTheHigherFloor) {
  OracleRobot robot;
  robot.bottom = 0.12;  // clears the riser
  const Vec3 a(0, 0, 0), b(0.25, 0, 0);
  for (const double gap : {-0.01, 0.01}) {
    TriangleMesh mesh;
    addFloor(mesh, -1, 0.12, -1, 1, 0);
    addQuad(mesh, Vec3(0.12, -1, 0), Vec3(0.12, 1, 0), Vec3(0.12, 1, 0.1), Vec3(0.12, -1, 0.1));
    addFloor(mesh, 0.12, 1, -1, 1, 0.1);
    const double overhang = 0.1 + robot.top + gap;  // its underside
    addBox(mesh, Vec3(0.3, -0.5, overhang), Vec3(0.6, 0.5, overhang + 0.05));
    const MeshCollisionOracle oracle(mesh);
    EXPECT_EQ(oracle.sweepCollides(a, b, robot), gap < 0) << gap;
    EXPECT_EQ(oracle.sweepCollides(b, a, robot), gap < 0) << gap;
    EXPECT_EQ(oracle.collidesAt(b, robot), gap < 0) << gap;
    EXPECT_FALSE(oracle.collidesAt(a, robot)) << gap;  // from the lower floor it is out of reach
    EXPECT_FALSE(oracle.firstUnsupported(a, b, robot.radius, 0.2)) << gap;
  }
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

// The erosion rule: the centre must keep one radius (0.1) from the hole, so support ends when the
// footprint's edge passes the hole's edge (foot points from x = 0.503, 1 cm apart, none grazing).
TEST(MeshCollisionOracle, FloorSupportEndsWhereTheFootprintReachesAStairwell) {
  const MeshCollisionOracle oracle(floorWithStairwell());
  const double radius = 0.1, band = 0.05;
  const auto p = oracle.firstUnsupported(Vec3(0.503, 0, 0), Vec3(4.503, 0, 0), radius, band);
  ASSERT_TRUE(p.has_value());
  EXPECT_GT(p->x(), 1.9);
  EXPECT_LE(p->x(), 1.9 + 0.01);
  EXPECT_NEAR(p->y(), 0, 1e-12);
  // Diagonally at 30 degrees, reaching the x = 2 edge (the foot at x = 1.9).
  const Vec3 start(1.5, -0.3, 0), direction(std::cos(kPi / 6), std::sin(kPi / 6), 0);
  const auto q = oracle.firstUnsupported(start, start + 1.2 * direction, radius, band);
  ASSERT_TRUE(q.has_value());
  const Vec3 reaches = start + (0.4 / std::cos(kPi / 6)) * direction;
  EXPECT_GT((*q - reaches).dot(direction), 0);
  EXPECT_LE((*q - reaches).norm(), 0.01);
  // Alongside the hole: 0.11 from its y = 0.5 edge the footprint never reaches it; 0.09 from it,
  // the footprint reaches the corner (2, 0.5) once the foot is past x = 2 - sqrt(0.1² - 0.09²).
  EXPECT_FALSE(oracle.firstUnsupported(Vec3(0.503, 0.61, 0), Vec3(4.503, 0.61, 0), radius, band));
  const auto s = oracle.firstUnsupported(Vec3(0.503, 0.59, 0), Vec3(4.503, 0.59, 0), radius, band);
  ASSERT_TRUE(s.has_value());
  const double corner = 2 - std::sqrt(0.1 * 0.1 - 0.09 * 0.09);
  EXPECT_GT(s->x(), corner);
  EXPECT_LE(s->x(), corner + 0.02);  // a step, and the samples 1 cm apart on the footprint's rim
  // Over a path: the first unsupported point is in its third segment.
  const Path3 path{Vec3(0.5, 1, 0), Vec3(1.5, 1, 0), Vec3(1.503, 0, 0), Vec3(4.503, 0, 0)};
  const auto t = oracle.pathFirstUnsupported(path, radius, band);
  ASSERT_TRUE(t.has_value());
  EXPECT_GT(t->x(), 1.9);
  EXPECT_LE(t->x(), 1.9 + 0.01);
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

// Fails on the rule before the erosion one (any triangle meeting the footprint disc supported it):
// a centre on the edge, and one half a radius from it, were supported.
TEST(MeshCollisionOracle, FootprintHalfOverAStairwellIsUnsupportedAndOneAndAHalfRadiiFromItIsNot) {
  const MeshCollisionOracle oracle(floorWithStairwell());
  const double radius = 0.1, band = 0.2;
  // Along the hole's y = 0.5 edge (x in [2, 3]), and along its x = 3 edge (y in [-0.5, 0.5]).
  const std::array<std::pair<Vec3, Vec3>, 2> edges = {
      {{Vec3(2.2, 0.5, 0), Vec3(2.8, 0.5, 0)}, {Vec3(3, -0.3, 0), Vec3(3, 0.3, 0)}}};
  const std::array<Vec3, 2> outwards = {Vec3(0, 1, 0), Vec3(1, 0, 0)};
  for (int e = 0; e < 2; ++e) {
    const auto& [a, b] = edges[e];
    EXPECT_EQ(oracle.firstUnsupported(a, b, radius, band), a) << "on edge " << e;
    const Vec3 half = 0.5 * radius * outwards[e];
    EXPECT_EQ(oracle.firstUnsupported(a + half, b + half, radius, band), a + half) << e;
    const Vec3 clear = 1.5 * radius * outwards[e];
    EXPECT_FALSE(oracle.firstUnsupported(a + clear, b + clear, radius, band)) << e;
    EXPECT_FALSE(oracle.pathFirstUnsupported({a + clear, b + clear, b + 3 * clear}, radius, band));
    // Walking towards the edge, support ends as the centre comes within one radius of it.
    const auto approach =
        oracle.pathFirstUnsupported({a + 3 * clear, a + clear, a + half}, radius, band);
    ASSERT_TRUE(approach.has_value()) << e;
    EXPECT_LT((*approach - a).dot(outwards[e]), radius) << e;
    EXPECT_GT((*approach - a).dot(outwards[e]), radius - 0.011) << e;
  }
}

// The same rule at a drop-off: support ends one radius before its edge, unless the band reaches
// the lower floor.
TEST(MeshCollisionOracle, FloorSupportEndsOneRadiusBeforeADropOffEdge) {
  TriangleMesh mesh;
  addFloor(mesh, 0, 2, -1, 1, 0);
  addQuad(mesh, Vec3(2, -1, -0.5), Vec3(2, 1, -0.5), Vec3(2, 1, 0), Vec3(2, -1, 0));  // the drop
  addFloor(mesh, 2, 4, -1, 1, -0.5);
  const MeshCollisionOracle oracle(mesh);
  const auto p = oracle.firstUnsupported(Vec3(1.003, 0, 0), Vec3(3.003, 0, 0), 0.1, 0.05);
  ASSERT_TRUE(p.has_value());
  EXPECT_GT(p->x(), 1.9);
  EXPECT_LE(p->x(), 1.91);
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
  // A level foot line from x = 0.2 into the rising ramp: the floor under the foot leaves the
  // band above it at x = 0.2 + 0.02 / slope (the footprint's ring stays within 0.02 of that floor:
  // the ramp rises 0.018 over a radius).
  const double z0 = 0.2 * slope;
  const auto p = oracle.firstUnsupported(Vec3(0.2, 0, z0), Vec3(1.8, 0, z0), 0.1, 0.02);
  ASSERT_TRUE(p.has_value());
  const double leaves = 0.2 + 0.02 / slope;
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

// The reference floor: the highest point where the vertical line through p meets a triangle with
// z in [z_lo, z_hi], by Möller and Trumbore's ray/triangle test (not the oracle's edge functions).
std::optional<double> referenceFloor(const std::vector<std::array<Vec3, 3>>& triangles,
                                     const Vec2& p, double z_lo, double z_hi) {
  const Vec3 origin(p.x(), p.y(), z_hi + 1.0), down(0, 0, -1);
  std::optional<double> best;
  for (const auto& t : triangles) {
    const Vec3 e1 = t[1] - t[0], e2 = t[2] - t[0];
    const Vec3 h = down.cross(e2);
    const double det = e1.dot(h);
    // Seen edge-on from above: a wall, or a sliver under 1e-6 of its size wide (the oracle's rule).
    const double size =
        std::max({e1.head<2>().norm(), e2.head<2>().norm(), (t[2] - t[1]).head<2>().norm()});
    if (std::fabs(det) <= 1e-6 * size * size) continue;
    const Vec3 w = origin - t[0];
    const double u = w.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Vec3 q = w.cross(e1);
    const double v = down.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double z = origin.z() - e2.dot(q) / det;
    if (z >= z_lo && z <= z_hi && (!best || z > *best)) best = z;
  }
  return best;
}

// Reference poses along a -> b, each with the floor it stands on (the foot height where there is
// none): every 1 mm, and halved down to 0.01 mm wherever the floor changes by more than 1 mm
// between two of them.
struct ReferencePose {
  Vec3 foot;
  double floor;
};

std::vector<ReferencePose> referencePoses(const std::vector<std::array<Vec3, 3>>& triangles,
                                          const Vec3& a, const Vec3& b, double band) {
  const auto pose = [&](double s) {
    const Vec3 p = a + s * (b - a);
    const double floor =
        referenceFloor(triangles, p.head<2>(), p.z() - band, p.z() + band).value_or(p.z());
    return std::pair(s, ReferencePose{p, floor});
  };
  const double length = (b - a).norm();
  std::vector<ReferencePose> poses;
  std::vector<std::pair<double, ReferencePose>> pending;  // a stack of poses still to emit
  const int n = std::max(1, static_cast<int>(std::ceil(length / 1e-3)));
  auto previous = pose(0.0);
  poses.push_back(previous.second);
  for (int k = n; k >= 1; --k) pending.push_back(pose(static_cast<double>(k) / n));
  while (!pending.empty()) {
    const auto next = pending.back();
    if (std::fabs(next.second.floor - previous.second.floor) > 1e-3 &&
        (next.first - previous.first) * length > 1e-5) {
      pending.push_back(pose(0.5 * (previous.first + next.first)));
      continue;
    }
    pending.pop_back();
    poses.push_back(next.second);
    previous = next;
  }
  return poses;
}

// The reference sweep: the body at each reference pose, standing on its floor, against every
// triangle.
bool referenceSweepCollides(const std::vector<std::array<Vec3, 3>>& triangles,
                            const std::vector<ReferencePose>& poses, const OracleRobot& robot) {
  double floor_lo = poses[0].floor, floor_hi = floor_lo;
  Eigen::AlignedBox2d reach;
  for (const ReferencePose& q : poses) {
    floor_lo = std::min(floor_lo, q.floor);
    floor_hi = std::max(floor_hi, q.floor);
    reach.extend(q.foot.head<2>());
  }
  reach.min().array() -= robot.radius;
  reach.max().array() += robot.radius;
  for (const auto& t : triangles) {
    // Skip triangles that cannot reach the whole sweep's box (speed only).
    Eigen::AlignedBox3d box(t[0]);
    box.extend(t[1]);
    box.extend(t[2]);
    if (box.max().z() < floor_lo + robot.bottom || box.min().z() > floor_hi + robot.top ||
        !reach.intersects(Eigen::AlignedBox2d(box.min().head<2>(), box.max().head<2>()))) {
      continue;
    }
    for (const ReferencePose& q : poses) {
      if (referenceTouches(t, q.foot.head<2>(), q.floor + robot.bottom, q.floor + robot.top,
                           robot.radius)) {
        return true;
      }
    }
  }
  return false;
}

// The oracle's answer against the reference with the robot grown and shrunk by 1 mm (radius, and
// the slab at both ends): nullopt when the two differ (grazing), else the answer.
std::optional<bool> referenceVerdict(const std::vector<std::array<Vec3, 3>>& triangles,
                                     const Vec3& a, const Vec3& b, const OracleRobot& robot) {
  const double kBand = 1e-3;
  OracleRobot grown = robot, shrunk = robot;
  grown.radius += kBand;
  grown.bottom -= kBand;
  grown.top += kBand;
  shrunk.radius = std::max(0.0, shrunk.radius - kBand);
  shrunk.bottom += kBand;
  shrunk.top -= kBand;
  const std::vector<ReferencePose> poses = referencePoses(triangles, a, b, robot.floor_band);
  const bool may_hit = referenceSweepCollides(triangles, poses, grown);
  const bool must_hit = may_hit && referenceSweepCollides(triangles, poses, shrunk);
  if (may_hit != must_hit) return std::nullopt;
  return must_hit;
}

// The old rule, the body at the path's own foot heights: to count how often the floor matters.
bool sweepAtFootHeightCollides(const std::vector<std::array<Vec3, 3>>& triangles, const Vec3& a,
                               const Vec3& b, const OracleRobot& robot) {
  std::vector<ReferencePose> poses;
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 1e-3)));
  for (int k = 0; k <= n; ++k) {
    const Vec3 p = a + (static_cast<double>(k) / n) * (b - a);
    poses.push_back({p, p.z()});
  }
  return referenceSweepCollides(triangles, poses, robot);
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

// Soups around the foot heights: the floor under the robot comes and goes, steps and tilts along
// the sweeps. 30 seeds of 10 soups, 6 sweeps each (level, ramps, steps, single poses).
TEST(MeshCollisionOracle, AgreesWithADenseBruteForceReferenceOnRandomTriangleSoups) {
  int hits = 0, misses = 0, grazing = 0, floor_matters = 0;
  for (int seed = 0; seed < 30; ++seed) {
    std::mt19937 rng(1234 + seed);
    std::uniform_real_distribution<double> xy(-1, 1), z(-0.2, 0.2), radius(0.05, 0.3),
        bottom(0, 0.3), height(0.2, 1.5), band(0.05, 0.3), length(0, 1), heading(-kPi, kPi),
        climb(-0.15, 0.15), steep(-0.3, 0.3);
    for (int soup = 0; soup < 10; ++soup) {
      TriangleMesh mesh = randomSoup(rng, 12, -0.3, 1.9);
      mesh.append(randomSoup(rng, 8, -0.2, 0.3));  // more of them near the foot heights
      const auto triangles = trianglesOf(mesh);
      const MeshCollisionOracle oracle(mesh);
      for (int i = 0; i < 6; ++i) {
        OracleRobot robot;
        robot.radius = radius(rng);
        robot.bottom = bottom(rng);
        robot.top = robot.bottom + height(rng);
        robot.floor_band = band(rng);
        const Vec3 a(xy(rng), xy(rng), z(rng));
        const double th = heading(rng);
        const Vec3 dir(std::cos(th), std::sin(th), 0);
        Vec3 b = a;
        if (i < 3) b = a + length(rng) * dir;                                  // level
        if (i == 4) b = a + length(rng) * dir + Vec3(0, 0, climb(rng));        // ramp
        if (i == 5) b = a + 0.3 * length(rng) * dir + Vec3(0, 0, steep(rng));  // step
        const std::optional<bool> truth = referenceVerdict(triangles, a, b, robot);
        if (!truth) {
          ++grazing;
          continue;
        }
        hits += *truth;
        misses += !*truth;
        floor_matters += *truth != sweepAtFootHeightCollides(triangles, a, b, robot);
        ASSERT_EQ(oracle.sweepCollides(a, b, robot), *truth)
            << "seed " << seed << " soup " << soup << " segment " << i << ": " << a.transpose()
            << " -> " << b.transpose();
        if (i == 3) {
          ASSERT_EQ(oracle.collidesAt(a, robot), *truth) << "seed " << seed << " soup " << soup;
        }
      }
    }
  }
  EXPECT_GT(hits, 300);
  EXPECT_GT(misses, 300);
  EXPECT_LT(grazing, 100);
  // The body stands on the mesh floor, not at the foot height: in such clutter both rules mostly
  // collide, so the rooms below carry this positive control.
  EXPECT_GT(floor_matters, 5);
}

// A room: a floor of 0.5 m tiles over [-1.5, 1.5]² at heights within Habitat's climb (some
// missing), risers between them, and boxes: low ones, tall ones and overhangs, turned at random.
TriangleMesh randomRoom(std::mt19937& rng) {
  const double kMissing = std::numeric_limits<double>::quiet_NaN();
  const std::array<double, 10> heights = {0, 0, 0, 0, 0.03, 0.07, 0.1, 0.15, -0.08, kMissing};
  std::uniform_int_distribution<size_t> pick(0, heights.size() - 1);
  std::array<std::array<double, 6>, 6> tile;
  TriangleMesh mesh;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      tile[i][j] = heights[pick(rng)];
      const double x = -1.5 + 0.5 * i, y = -1.5 + 0.5 * j;
      if (!std::isnan(tile[i][j])) addFloor(mesh, x, x + 0.5, y, y + 0.5, tile[i][j]);
    }
  }
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      const double x = -1.5 + 0.5 * i, y = -1.5 + 0.5 * j, h = tile[i][j];
      if (i + 1 < 6 && h != tile[i + 1][j] && !std::isnan(h + tile[i + 1][j])) {
        const double lo = std::min(h, tile[i + 1][j]), hi = std::max(h, tile[i + 1][j]);
        addQuad(mesh, Vec3(x + 0.5, y, lo), Vec3(x + 0.5, y + 0.5, lo), Vec3(x + 0.5, y + 0.5, hi),
                Vec3(x + 0.5, y, hi));
      }
      if (j + 1 < 6 && h != tile[i][j + 1] && !std::isnan(h + tile[i][j + 1])) {
        const double lo = std::min(h, tile[i][j + 1]), hi = std::max(h, tile[i][j + 1]);
        addQuad(mesh, Vec3(x, y + 0.5, lo), Vec3(x + 0.5, y + 0.5, lo), Vec3(x + 0.5, y + 0.5, hi),
                Vec3(x, y + 0.5, hi));
      }
    }
  }
  std::uniform_real_distribution<double> centre(-1.3, 1.3), size(0.03, 0.25), yaw(-kPi, kPi),
      low(0.03, 0.3), overhang(1.1, 1.8);
  for (int k = 0; k < 5; ++k) {
    const Vec3 half(size(rng), size(rng), 0);
    double z0 = 0, z1 = 2.0;        // tall
    if (k % 3 == 0) z1 = low(rng);  // low
    if (k % 3 == 1) {
      z0 = overhang(rng);
      z1 = z0 + 0.1;
    }
    addBox(mesh, Vec3(-half.x(), -half.y(), z0), Vec3(half.x(), half.y(), z1),
           Placement{yaw(rng), Vec3(centre(rng), centre(rng), 0)});
  }
  return mesh;
}

// Rooms with steps, holes, low boxes and overhangs; paths of two segments whose foot heights are
// off the floor by up to 0.15 m (and sometimes slope). 20 seeds of 8 rooms, 5 paths each.
TEST(MeshCollisionOracle, AgreesWithADenseBruteForceReferenceInRandomRoomsWithStepsAndOverhangs) {
  int hits = 0, misses = 0, grazing = 0, floor_matters = 0;
  for (int seed = 0; seed < 20; ++seed) {
    std::mt19937 rng(4321 + seed);
    std::uniform_real_distribution<double> xy(-1.2, 1.2), offset(-0.05, 0.15), radius(0.05, 0.2),
        bottom(0.02, 0.2), height(1.0, 1.6), length(0, 0.8), heading(-kPi, kPi), slope(-0.05, 0.05);
    for (int room = 0; room < 8; ++room) {
      const TriangleMesh mesh = randomRoom(rng);
      const auto triangles = trianglesOf(mesh);
      const MeshCollisionOracle oracle(mesh);
      for (int i = 0; i < 5; ++i) {
        OracleRobot robot;
        robot.radius = radius(rng);
        robot.bottom = bottom(rng);
        robot.top = robot.bottom + height(rng);
        const Vec2 start(xy(rng), xy(rng));
        Path3 path{Vec3(start.x(), start.y(),
                        referenceFloor(triangles, start, -0.3, 0.3).value_or(0.0) + offset(rng))};
        for (int k = 0; k < 2; ++k) {
          const double th = heading(rng);
          path.push_back(path.back() + length(rng) * Vec3(std::cos(th), std::sin(th), 0) +
                         Vec3(0, 0, i % 2 ? slope(rng) : 0.0));
        }
        bool path_truth = false, path_known = true;
        for (int k = 0; k < 2; ++k) {
          const Vec3 &a = path[k], &b = path[k + 1];
          const std::optional<bool> truth = referenceVerdict(triangles, a, b, robot);
          if (!truth) {
            ++grazing;
            path_known = false;
            continue;
          }
          hits += *truth;
          misses += !*truth;
          path_truth = path_truth || *truth;
          floor_matters += *truth != sweepAtFootHeightCollides(triangles, a, b, robot);
          ASSERT_EQ(oracle.sweepCollides(a, b, robot), *truth)
              << "seed " << seed << " room " << room << " path " << i << " segment " << k << ": "
              << a.transpose() << " -> " << b.transpose();
        }
        if (path_known || path_truth) {
          ASSERT_EQ(oracle.pathCollides(path, robot), path_truth) << "seed " << seed;
        }
      }
    }
  }
  EXPECT_GT(hits, 200);
  EXPECT_GT(misses, 200);
  EXPECT_LT(grazing, 80);
  EXPECT_GT(floor_matters, 50);
}

// A floor of 1/8 m square tiles over [-1, 1]² (exact in float) at heights that are multiples of
// 1/128 m, some missing, with risers between them: the erosion rule's answer follows from the
// tiles. The centre's floor is the highest tile under it within the band of the foot height; the
// footprint is supported iff every tile it overlaps with positive area (distance from the centre
// under the radius) is present and within the band of that floor.
struct TileFloor {
  static constexpr int kCells = 16;
  static constexpr double kCell = 0.125;
  std::array<std::array<double, kCells>, kCells> z{};  // NaN: missing

  double at(int i, int j) const {
    const bool outside = i < 0 || j < 0 || i >= kCells || j >= kCells;
    if (outside) return std::numeric_limits<double>::quiet_NaN();
    return z[i][j];
  }
  Eigen::AlignedBox2d cell(int i, int j) const {
    return {Vec2(-1 + kCell * i, -1 + kCell * j), Vec2(-1 + kCell * (i + 1), -1 + kCell * (j + 1))};
  }
  bool supported(const Vec3& p, double radius, double band) const {
    const Vec2 p2 = p.head<2>();
    const int i0 = static_cast<int>(std::floor((p.x() + 1) / kCell)) - 1;
    const int j0 = static_cast<int>(std::floor((p.y() + 1) / kCell)) - 1;
    std::optional<double> floor;
    for (int i = i0; i <= i0 + 2; ++i) {
      for (int j = j0; j <= j0 + 2; ++j) {
        const double h = at(i, j);
        if (cell(i, j).contains(p2) && std::fabs(h - p.z()) <= band && (!floor || h > *floor)) {
          floor = h;
        }
      }
    }
    if (!floor) return false;
    const int reach = static_cast<int>(std::ceil(radius / kCell)) + 1;
    for (int i = i0 + 1 - reach; i <= i0 + 1 + reach; ++i) {
      for (int j = j0 + 1 - reach; j <= j0 + 1 + reach; ++j) {
        if (cell(i, j).exteriorDistance(p2) >= radius) continue;
        if (!(std::fabs(at(i, j) - *floor) <= band)) return false;  // missing, or out of the band
      }
    }
    return true;
  }
};

TriangleMesh randomTileFloor(std::mt19937& rng, TileFloor& floor) {
  const double kMissing = std::numeric_limits<double>::quiet_NaN();
  // Heights (m) chosen so that no difference lies within 1.5 mm of a band below.
  const std::array<double, 5> other = {3.0 / 128, 8.0 / 128, -6.0 / 128, 20.0 / 128, kMissing};
  std::uniform_int_distribution<size_t> pick(0, 59);  // 55 in 60 at 0, 1 in 60 each of the others
  TriangleMesh mesh;
  for (int i = 0; i < TileFloor::kCells; ++i) {
    for (int j = 0; j < TileFloor::kCells; ++j) {
      const size_t choice = pick(rng);
      floor.z[i][j] = choice < other.size() ? other[choice] : 0.0;
      const Eigen::AlignedBox2d c = floor.cell(i, j);
      if (!std::isnan(floor.z[i][j])) {
        addFloor(mesh, c.min().x(), c.max().x(), c.min().y(), c.max().y(), floor.z[i][j]);
      }
      if (i > 0 && !std::isnan(floor.z[i][j] + floor.z[i - 1][j])) {  // a riser: never floor
        addQuad(mesh, Vec3(c.min().x(), c.min().y(), floor.z[i - 1][j]),
                Vec3(c.min().x(), c.max().y(), floor.z[i - 1][j]),
                Vec3(c.min().x(), c.max().y(), floor.z[i][j]),
                Vec3(c.min().x(), c.min().y(), floor.z[i][j]));
      }
    }
  }
  // Furniture above any band: not floor.
  std::uniform_real_distribution<double> centre(-0.8, 0.8), size(0.05, 0.3);
  for (int k = 0; k < 3; ++k) {
    const Vec3 c(centre(rng), centre(rng), 0.6);
    addBox(mesh, c - Vec3(size(rng), size(rng), 0), c + Vec3(size(rng), size(rng), 0.1));
  }
  return mesh;
}

// The first unsupported foot point must be one where the footprint truly overlaps a gap (or a
// tile out of the band), after points where no gap reaches 1 cm (the sample spacing) into it.
// 30 seeds of 8 floors, 5 walks each.
TEST(MeshCollisionOracle, FloorSupportAgreesWithTheExactTileAnswerOnRandomTileFloors) {
  int unsupported = 0, midway = 0, supported = 0;
  for (int seed = 0; seed < 30; ++seed) {
    std::mt19937 rng(77 + seed);
    std::uniform_real_distribution<double> xy(-0.8, 0.8), radius(0.05, 0.2), length(0, 1.0),
        heading(-kPi, kPi);
    std::uniform_int_distribution<int> band_index(0, 2);
    for (int f = 0; f < 8; ++f) {
      TileFloor floor;
      const MeshCollisionOracle oracle(randomTileFloor(rng, floor));
      for (int w = 0; w < 5; ++w) {
        const double r = radius(rng), h = std::array{0.02, 0.05, 0.1}[band_index(rng)];
        const double th = heading(rng);
        const Vec3 a(xy(rng), xy(rng), 0);
        const Vec3 b = a + length(rng) * Vec3(std::cos(th), std::sin(th), 0);
        const auto first = oracle.firstUnsupported(a, b, r, h);
        const double n = std::max(1.0, std::ceil((b - a).norm() / 0.01));
        bool found = false;
        double k = 0;
        for (; k <= n && !found; ++k) {
          const Vec3 p = a + (k / n) * (b - a);
          found = first.has_value() && (*first - p).norm() < 1e-12;
          if (found) {
            ASSERT_FALSE(floor.supported(p, r + 1e-6, h))
                << "seed " << seed << " floor " << f << ": reported unsupported at "
                << p.transpose() << " radius " << r << " band " << h;
          } else {
            ASSERT_TRUE(floor.supported(p, r - 0.01, h))
                << "seed " << seed << " floor " << f << ": missed the unsupported point "
                << p.transpose() << " radius " << r << " band " << h;
          }
        }
        ASSERT_EQ(found, first.has_value()) << "seed " << seed << ": not a walked foot point";
        unsupported += first.has_value();
        midway += first.has_value() && k > 1;
        supported += !first.has_value();
      }
    }
  }
  EXPECT_GT(unsupported, 200);
  EXPECT_GT(midway, 100);
  EXPECT_GT(supported, 200);
}

}  // namespace
}  // namespace aonav::sim
