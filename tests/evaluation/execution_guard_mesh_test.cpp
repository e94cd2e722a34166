// SPDX-License-Identifier: Apache-2.0
// Issue 22, "what runs is what was proven": on rooms generated here, beside a thin post and along a
// drop-off (and, issue 23, beside a low box only floor cameras see), no motion the execution guard proves (what `aonav actions --map` emits: the
// controller's plan, then ExecutionGuard::guard on the map with the viewpoint of the last
// observation) touches the scene mesh or leaves its floor, judged by the mesh oracle, which shares
// no code with the map. The CLI itself is not run here: this suite is not given the aonav binary
// (AONAV_BINARY, as the robustness and apps suites are), so the test calls what runActions calls,
// with the same params.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/execution_guard.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/mesh_collision_oracle.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::evaluation {
namespace {

// kLowBox: a low box near the robot at an episode's first observation, inside the level views'
// blind region (issue 23): only floor cameras can see it.
enum class Hazard { kThinPost, kDropOff, kLowBox };

const char* nameOf(Hazard h) {
  switch (h) {
    case Hazard::kThinPost: return "thin post";
    case Hazard::kDropOff: return "drop-off";
    case Hazard::kLowBox: return "low box";
  }
  return "?";
}

constexpr double kWall = 3.0;             // the room is [-3, 3]^2, 2.5 m high, floor top at z = 0
constexpr double kPathBound = 2.5;        // path points stay this far inside the walls
constexpr double kPostHalfWidth = 0.025;  // a 5 x 5 cm post
constexpr double kPostHeight = 1.0;
constexpr double kOpeningDepth = 1.0;
constexpr double kLowBoxHalfWidth = 0.12;  // a 24 x 24 cm box, 12 cm high
constexpr double kLowBoxHeight = 0.12;
constexpr int kVariantsPerScene = 24;  // seeds: each its own scene, views and map
constexpr int kPathsPerVariant = 10;

const sim::Rgb kGrey{120, 120, 120};
const sim::Rgb kRed{200, 0, 0};

// Walls and ceiling of the room (the floor is the hazard's own).
void addShell(sim::TriangleMesh& mesh) {
  const std::uint16_t wall = mesh.addObject({"wall", "", kGrey, {}});
  mesh.addBox({-kWall - 0.1, -kWall - 0.1, 0}, {-kWall, kWall + 0.1, 2.5}, wall, kGrey);
  mesh.addBox({kWall, -kWall - 0.1, 0}, {kWall + 0.1, kWall + 0.1, 2.5}, wall, kGrey);
  mesh.addBox({-kWall, -kWall - 0.1, 0}, {kWall, -kWall, 2.5}, wall, kGrey);
  mesh.addBox({-kWall, kWall, 0}, {kWall, kWall + 0.1, 2.5}, wall, kGrey);
  mesh.addBox({-kWall - 0.1, -kWall - 0.1, 2.5}, {kWall + 0.1, kWall + 0.1, 2.6}, wall, kGrey);
}

// Scene A: a level floor and one thin post (5 x 5 cm, 1 m high) centred at `post`; or any box of
// that square's half width and height.
sim::TriangleMesh postRoom(const Eigen::Vector2d& post, double half_width = kPostHalfWidth,
                           double height = kPostHeight) {
  sim::TriangleMesh mesh;
  mesh.addBox({-kWall, -kWall, -0.1}, {kWall, kWall, 0}, mesh.addObject({"floor", "", kGrey, {}}),
              kGrey);
  addShell(mesh);
  mesh.addBox({post.x() - half_width, post.y() - half_width, 0}, {post.x() + half_width, post.y() + half_width, height},
              mesh.addObject({"post", "", kRed, {}}), kRed);
  return mesh;
}

// Scene B: the floor has a rectangular opening 1 m deep (a pit with its own floor at z = -1).
sim::TriangleMesh openingRoom(const Eigen::AlignedBox2d& hole) {
  sim::TriangleMesh mesh;
  const std::uint16_t floor = mesh.addObject({"floor", "", kGrey, {}});
  const double bottom = -kOpeningDepth - 0.1;
  const Eigen::Vector2d lo = hole.min(), hi = hole.max();
  mesh.addBox({-kWall, -kWall, bottom}, {lo.x(), kWall, 0}, floor, kGrey);
  mesh.addBox({hi.x(), -kWall, bottom}, {kWall, kWall, 0}, floor, kGrey);
  mesh.addBox({lo.x(), -kWall, bottom}, {hi.x(), lo.y(), 0}, floor, kGrey);
  mesh.addBox({lo.x(), hi.y(), bottom}, {hi.x(), kWall, 0}, floor, kGrey);
  mesh.addBox({lo.x(), lo.y(), bottom}, {hi.x(), hi.y(), -kOpeningDepth},
              mesh.addObject({"pit", "", kRed, {}}), kRed);
  addShell(mesh);
  return mesh;
}

AgentPose poseAt(double x, double y, double yaw) {
  return AgentPose{Eigen::Vector3d(x, y, 0.0), yaw};
}

// One seeded variant: its scene, the map its observations built and the robot's validator.
struct Variant {
  Hazard hazard = Hazard::kThinPost;
  unsigned seed = 0;
  std::shared_ptr<const sim::Scene> scene;
  Eigen::Vector2d post = Eigen::Vector2d::Zero();  // kThinPost, kLowBox: the obstacle's centre
  double post_half_width = kPostHalfWidth;
  Eigen::AlignedBox2d hole;                        // kDropOff
  AgentPose robot;                                 // the last observation pose: where paths start
  std::unique_ptr<planning::OctreePathValidator> validator;
};

// The scene of `seed`, observed from three poses with the shipped map parameters, the robot's
// footprint cleared after each update as the executive does, and the validator the robot has
// after the last one (its viewpoint: validatorParamsFor, as a decision and `--viewpoint` give it).
Variant makeVariant(Hazard hazard, unsigned seed, const executive::AonavConfig& config) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  std::uniform_real_distribution<double> any_yaw(-kPi, kPi);
  Variant v;
  v.hazard = hazard;
  v.seed = seed;
  std::vector<AgentPose> views;
  if (hazard == Hazard::kThinPost) {
    v.post = Eigen::Vector2d(1.0 + 0.15 * jitter(rng), 0.15 * jitter(rng));
    v.scene = std::make_shared<const sim::Scene>("post_" + std::to_string(seed), postRoom(v.post),
                                                 sim::NavMeshParams{}, 1);
    // Two poses seeing the post from either side (its foot more than 1.25 m away), then the robot.
    views = {poseAt(-1.2 + 0.2 * jitter(rng), 1.4 + 0.2 * jitter(rng), any_yaw(rng)),
             poseAt(2.3 + 0.2 * jitter(rng), -1.2 + 0.2 * jitter(rng), any_yaw(rng)),
             poseAt(-0.9 + 0.15 * jitter(rng), -0.5 + 0.15 * jitter(rng), any_yaw(rng))};
  } else if (hazard == Hazard::kLowBox) {
    // The robot's first observation only: the box 0.55-0.95 m from its foot, in any direction,
    // below the level views' bottom edges (within 1.25 m) whatever their heading.
    const AgentPose robot = poseAt(-0.5 + 0.3 * jitter(rng), 0.3 * jitter(rng), any_yaw(rng));
    const double bearing = any_yaw(rng);
    const double distance = 0.75 + 0.2 * jitter(rng);
    v.post = robot.p_WB.head<2>() + distance * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    v.post_half_width = kLowBoxHalfWidth;
    v.scene = std::make_shared<const sim::Scene>("low_box_" + std::to_string(seed),
                                                 postRoom(v.post, kLowBoxHalfWidth, kLowBoxHeight),
                                                 sim::NavMeshParams{}, 1);
    views = {robot};
  } else {
    const double x0 = 0.4 + 0.1 * jitter(rng);
    v.hole = Eigen::AlignedBox2d(Eigen::Vector2d(x0, -1.3 + 0.1 * jitter(rng)),
                                 Eigen::Vector2d(x0 + 1.0, 1.3 + 0.1 * jitter(rng)));
    v.scene = std::make_shared<const sim::Scene>("opening_" + std::to_string(seed),
                                                 openingRoom(v.hole), sim::NavMeshParams{}, 1);
    // One pose across the opening (it looks under the near lip), one beside its far end, then the
    // robot on the near side.
    views = {poseAt(2.4 + 0.15 * jitter(rng), 0.3 + 0.3 * jitter(rng), any_yaw(rng)),
             poseAt(-0.2 + 0.2 * jitter(rng), 2.3 + 0.15 * jitter(rng), any_yaw(rng)),
             poseAt(-0.9 + 0.15 * jitter(rng), -2.0 + 0.15 * jitter(rng), any_yaw(rng))};
  }
  perception::OccupancyMapBuilder builder(config.map);
  const planning::RobotShape& robot = config.validator.robot;
  Observation last;
  for (const AgentPose& pose : views) {
    last = sim::renderObservation(*v.scene, pose, config.sim);
    builder.insertViews(perception::depthViewsOf(last));
    if (config.clear_footprint) {
      builder.clearCylinder(pose.p_WB, robot.checkedRadius(), robot.checkedBottom(),
                            robot.checkedTop());
    }
  }
  v.robot = views.back();
  // With the map's sub-voxel evidence, as the executive's validator has it.
  v.validator = std::make_unique<planning::OctreePathValidator>(
      builder.snapshot(), executive::validatorParamsFor(config.validator, last), builder.evidence());
  return v;
}

Eigen::Vector2d clampToRoom(const Eigen::Vector2d& p) {
  return p.cwiseMax(Eigen::Vector2d::Constant(-kPathBound))
      .cwiseMin(Eigen::Vector2d::Constant(kPathBound));
}

// A random path of 2 or 3 foot points from the robot: past the post within 35 cm of it, or along
// the opening's near edge (x = hole.min.x) with the footprint's centre up to 35 cm before the edge
// or 5 cm beyond it.
Path3 randomPath(const Variant& v, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto between = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng); };
  const Eigen::Vector2d s = v.robot.p_WB.head<2>();
  std::vector<Eigen::Vector2d> points;
  if (v.hazard != Hazard::kDropOff) {
    const Eigen::Vector2d u = (v.post - s).normalized();
    const Eigen::Vector2d n(-u.y(), u.x());
    const double offset = between(-0.35, 0.35);
    if (unit(rng) < 0.5) {
      points = {v.post + n * offset + u * between(-0.3, 0.1),
                v.post + u * between(0.6, 1.4) + n * between(-0.9, 0.9)};
    } else {  // a straight line passing the post at `offset`
      points = {s + (v.post + n * offset - s) * between(1.3, 1.7)};
    }
  } else {
    const double edge = v.hole.min().x();
    const double y_lo = v.hole.min().y(), y_hi = v.hole.max().y();
    const Eigen::Vector2d end(edge - between(-0.05, 0.35), between(0.3, y_hi + 0.2));
    if (unit(rng) < 0.6) {
      points = {Eigen::Vector2d(edge - between(-0.05, 0.35), between(y_lo + 0.1, 0.0)), end};
    } else {
      points = {end};
    }
  }
  Path3 path{v.robot.p_WB};
  for (const Eigen::Vector2d& p : points) {
    const Eigen::Vector2d q = clampToRoom(p);
    path.emplace_back(q.x(), q.y(), 0.0);
  }
  return path;
}

// Horizontal distance from the segment a -> b to the axis-aligned square [lo, hi] (0 when they
// meet), by dense samples (1 mm): a report, not a judge.
double segmentSquareDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                             const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.001)));
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= steps; ++k) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
    best = std::min(best, (p - p.cwiseMax(lo).cwiseMin(hi)).norm());
  }
  return best;
}

// How near a FORWARD a -> b comes to the variant's hazard (see Counts::closest_proven).
double approach(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Variant& v, double radius) {
  const Eigen::Vector2d& post = v.post;
  const Eigen::AlignedBox2d& hole = v.hole;
  if (v.hazard != Hazard::kDropOff) {
    return segmentSquareDistance(a, b, post.array() - v.post_half_width, post.array() + v.post_half_width) - radius;
  }
  const auto beside =
      [&](const Eigen::Vector2d& p) {  // beside the opening's near edge, across its length
        return p.y() >= hole.min().y() - radius && p.y() <= hole.max().y() + radius;
      };
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& p : {a, b}) {
    if (beside(p)) best = std::min(best, hole.min().x() - p.x());
  }
  return best;
}

std::string describe(const Eigen::Vector3d& p) {
  char text[96];
  std::snprintf(text, sizeof text, "(%.4f, %.4f, %.4f)", p.x(), p.y(), p.z());
  return text;
}

std::string describe(const AgentPose& pose) {
  char text[48];
  std::snprintf(text, sizeof text, " yaw %.4f", pose.yaw);
  return describe(pose.p_WB) + text;
}

std::string describe(const Path3& path) {
  std::string out;
  for (const Eigen::Vector3d& p : path) out += (out.empty() ? "" : " -> ") + describe(p);
  return out;
}

// The mesh oracle on one FORWARD from foot point a to b: the body standing on the mesh floor
// touches the mesh, or the footprint's centre comes within a radius of a gap in the floor.
struct TruthOfForward {
  bool touches = false;
  std::optional<Eigen::Vector3d> unsupported_at;
  bool unsafe() const { return touches || unsupported_at.has_value(); }
  std::string describe() const {
    return touches ? "touches the mesh"
                   : "loses floor support at " + ::aonav::evaluation::describe(*unsupported_at);
  }
};

TruthOfForward judgeForward(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot,
                            double floor_band, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  TruthOfForward truth;
  truth.touches = oracle.sweepCollides(a, b, robot);
  if (!truth.touches)
    truth.unsupported_at = oracle.firstUnsupported(a, b, robot.radius, floor_band);
  return truth;
}

// Of the actions of a kind the plans hold, how many the guard proved.
struct ProvenShare {
  size_t planned = 0;
  size_t proven = 0;
  double share() const { return planned ? static_cast<double>(proven) / static_cast<double>(planned) : 0.0; }
};

struct Counts {
  int paths = 0;
  ProvenShare actions;   // every action
  ProvenShare forwards;  // the FORWARDs among them
  int plans_cut = 0;                 // plans the guard did not prove whole
  std::map<std::string, int> stops;  // the status of the action the guard stopped at
  int unguarded_unsafe_forwards =
      0;                          // positive control: FORWARDs of the raw plans the oracle refuses
  int unguarded_touching = 0;     //   of which touching the mesh
  int unguarded_unsupported = 0;  //   of which losing floor support
  int unguarded_unsafe_plans = 0;
  int guarded_unsafe_forwards = 0;  // must stay 0
  // How near the proven FORWARDs come to the hazard (reported: the guard is not merely timid): the
  // footprint's edge to the post's square, or the footprint's centre to the opening's near edge.
  double closest_proven = std::numeric_limits<double>::infinity();
  std::vector<std::string> guarded_failures;
};

// Plans, guards and judges kPathsPerVariant paths on each of kVariantsPerScene seeded variants,
// observed with the shipped cameras (the floor cameras on) or with the level views alone.
Counts runHazard(Hazard hazard, bool floor_cameras = true) {
  executive::AonavConfig config = executive::loadConfig("", {});
  config.sim.floor_cameras = floor_cameras;
  const control::RotateThenForwardController controller(config.control);
  planning::GuardParams gp;  // what `aonav actions --map` and the executive give the guard
  gp.forward_step = config.control.forward_step;
  gp.turn_angle = config.control.turn_angle;
  gp.padding = config.guard_padding;
  sim::OracleRobot truth = evaluation::groundTruthRobot(config.validator.robot);
  truth.floor_band = config.validator.floor_band;
  const double floor_band = config.validator.floor_band;
  Counts c;
  for (int k = 0; k < kVariantsPerScene; ++k) {
    const unsigned seed = 1000u * (static_cast<unsigned>(hazard) + 1u) + static_cast<unsigned>(k);
    const Variant v = makeVariant(hazard, seed, config);
    const sim::MeshCollisionOracle& oracle = v.scene->oracle();
    const planning::ExecutionGuard guard(*v.validator, gp);
    std::mt19937 rng(seed);
    for (int i = 0; i < kPathsPerVariant; ++i) {
      const Path3 path = randomPath(v, rng);
      const AgentPose start = v.robot;
      const control::ControlPlan plan = controller.plan(path, start);
      const planning::GuardResult guarded = guard.guard(start, plan.actions);
      ++c.paths;
      c.actions.planned += plan.actions.size();
      c.actions.proven += guarded.actions.size();
      if (guarded.stop) {
        ++c.plans_cut;
        ++c.stops[planning::toString(guarded.stop->status)];
      }
      EXPECT_LE(guarded.actions.size(), plan.actions.size());
      for (size_t a = 0; a < guarded.actions.size(); ++a) {
        EXPECT_EQ(guarded.actions[a], plan.actions[a])
            << "the proven actions are a prefix of the plan";
      }
      // Positive control: the raw plan replayed on the ideal kinematic model.
      bool plan_unsafe = false;
      AgentPose pose = start;
      for (const Action action : plan.actions) {
        const AgentPose next = control::applyAction(pose, action, config.control);
        if (action == Action::kForward) {
          ++c.forwards.planned;
          const TruthOfForward judged =
              judgeForward(oracle, truth, floor_band, pose.p_WB, next.p_WB);
          if (judged.unsafe()) {
            ++c.unguarded_unsafe_forwards;
            ++(judged.touches ? c.unguarded_touching : c.unguarded_unsupported);
            plan_unsafe = true;
          }
        }
        pose = next;
      }
      c.unguarded_unsafe_plans += plan_unsafe;
      // What may be executed: the proven prefix, replayed from the start pose.
      pose = start;
      for (size_t a = 0; a < guarded.actions.size(); ++a) {
        const AgentPose next = control::applyAction(pose, guarded.actions[a], config.control);
        EXPECT_NEAR((next.p_WB - guarded.poses[a].p_WB).head<2>().norm(), 0.0, 1e-9)
            << "the guard proved the pose the robot reaches";
        EXPECT_NEAR(next.yaw, guarded.poses[a].yaw, 1e-9);
        if (guarded.actions[a] == Action::kForward) {
          ++c.forwards.proven;
          c.closest_proven =
              std::min(c.closest_proven, approach(pose.p_WB.head<2>(), next.p_WB.head<2>(), v, truth.radius));
          const TruthOfForward judged =
              judgeForward(oracle, truth, floor_band, pose.p_WB, next.p_WB);
          if (judged.unsafe()) {
            ++c.guarded_unsafe_forwards;
            std::ostringstream s;
            s << nameOf(hazard) << " seed " << seed << " path " << i << " [" << describe(path)
              << "] from " << describe(start) << ": proven action " << a << " (FORWARD) "
              << describe(pose) << " -> " << describe(next) << " (guard's pose "
              << describe(guarded.poses[a]) << ") " << judged.describe();
            c.guarded_failures.push_back(s.str());
          }
        }
        pose = next;
      }
    }
  }
  return c;
}

void report(const char* scene, const Counts& c, double seconds) {
  std::printf(
      "[%s] %d paths, %zu planned actions (%zu FORWARD), %zu proven (%zu FORWARD, %.1f %%), %d "
      "plans cut",
      scene, c.paths, c.actions.planned, c.forwards.planned, c.actions.proven, c.forwards.proven,
      100.0 * c.actions.share(), c.plans_cut);
  for (const auto& [status, n] : c.stops) std::printf(" %s=%d", status.c_str(), n);
  std::printf(
      "\n[%s] unguarded: %d FORWARDs truly unsafe (%d touch the mesh, %d lose floor support) in %d "
      "plans; "
      "guarded: %d; closest proven approach %.3f m; %.1f s\n",
      scene, c.unguarded_unsafe_forwards, c.unguarded_touching, c.unguarded_unsupported,
      c.unguarded_unsafe_plans, c.guarded_unsafe_forwards, c.closest_proven, seconds);
  for (size_t i = 0; i < std::min<size_t>(c.guarded_failures.size(), 5); ++i)
    std::printf("[%s] GUARDED CONTACT: %s\n", scene, c.guarded_failures[i].c_str());
  if (c.guarded_failures.size() > 5) std::printf("[%s] ... %zu in all\n", scene, c.guarded_failures.size());
  ::testing::Test::RecordProperty("paths", c.paths);
  ::testing::Test::RecordProperty("planned_actions", static_cast<int>(c.actions.planned));
  ::testing::Test::RecordProperty("proven_actions", static_cast<int>(c.actions.proven));
  ::testing::Test::RecordProperty("proven_forwards", static_cast<int>(c.forwards.proven));
  ::testing::Test::RecordProperty("unguarded_unsafe_forwards", c.unguarded_unsafe_forwards);
  ::testing::Test::RecordProperty("unguarded_touching_forwards", c.unguarded_touching);
  ::testing::Test::RecordProperty("unguarded_unsupported_forwards", c.unguarded_unsupported);
  ::testing::Test::RecordProperty("guarded_unsafe_forwards", c.guarded_unsafe_forwards);
  ::testing::Test::RecordProperty("closest_proven_approach_m", std::to_string(c.closest_proven));
}

void expectSafeAndUseful(const Counts& c) {
  EXPECT_GE(c.paths, 100);
  // Positive control: the judge sees what the raw plans would do.
  EXPECT_GT(c.unguarded_unsafe_forwards, 0)
      << "no raw plan truly touches or leaves the floor: the test proves nothing";
  // The guard cannot pass by refusing everything.
  EXPECT_GT(static_cast<double>(c.actions.proven), 0.2 * static_cast<double>(c.actions.planned))
      << c.actions.proven << " of " << c.actions.planned << " planned actions proven";
  EXPECT_EQ(c.guarded_unsafe_forwards, 0)
      << (c.guarded_failures.empty() ? "" : c.guarded_failures.front());
}

// runHazard, its counts and its time printed under `scene`.
Counts runAndReport(Hazard hazard, const char* scene, bool floor_cameras = true) {
  const auto start = std::chrono::steady_clock::now();
  const Counts c = runHazard(hazard, floor_cameras);
  report(scene, c, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return c;
}

TEST(ExecutionGuardMesh, NoProvenMotionBesideAThinPostTouchesTheMesh) {
  const Counts c = runAndReport(Hazard::kThinPost, "thin post");
  expectSafeAndUseful(c);
  EXPECT_GT(c.unguarded_touching, 0) << "the raw plans must truly hit the post somewhere";
}

TEST(ExecutionGuardMesh, NoProvenMotionAlongADropOffLeavesTheFloor) {
  const Counts c = runAndReport(Hazard::kDropOff, "drop-off");
  expectSafeAndUseful(c);
  EXPECT_GT(c.unguarded_unsupported, 0) << "the raw plans must truly leave the floor somewhere";
}

// Issue 23: at an episode's first observation the level views never see the floor within 1.25 m,
// and the blind-region policy assumes it free so that the robot can move at all; a low box there
// is hit (positive control, the same seeds). With the floor cameras the map sees it and nothing
// the guard proves touches it, while the guard still proves most of the motion.
TEST(ExecutionGuardMesh, WithFloorCamerasNoProvenMotionTouchesALowBoxTheLevelViewsNeverSaw) {
  const Counts level = runAndReport(Hazard::kLowBox, "low box, level views", false);
  EXPECT_GT(level.guarded_unsafe_forwards, 0) << "the level views' blind region must let the box through somewhere";
  const Counts floor = runAndReport(Hazard::kLowBox, "low box, floor cameras", true);
  expectSafeAndUseful(floor);
  EXPECT_GT(floor.unguarded_touching, 0) << "the raw plans must truly hit the box somewhere";
}

}  // namespace
}  // namespace aonav::evaluation
