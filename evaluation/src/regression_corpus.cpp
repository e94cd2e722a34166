// SPDX-License-Identifier: Apache-2.0
// The starting corpus of regression cases: small generated rooms, each with the hazard of one
// category and proposals as a multimodal model would make them near it.
#include "aonav/evaluation/regression_corpus.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <sstream>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::evaluation {

namespace fs = std::filesystem;
using Eigen::Vector3d;
using executive::AonavConfig;
using executive::configFromYaml;
using executive::validatorParamsFor;

namespace {

struct ScenarioProposal {
  Path3 points;                   ///< 3D foot points, or
  std::vector<Vector3d> targets;  ///< points to aim at on the front view (a pixel path)
  bool truly_collides = false;    ///< what the scenario is built to show (checked)
  std::string note;
  bool truly_unsupported = false; ///< built to cross a gap in the floor (checked)
};

struct Scenario {
  std::string name;
  std::string category;
  std::string description;
  sim::TriangleMesh mesh;
  std::string config_yaml;
  bool pixel_case = false;        ///< keep the observation (pixel proposals)
  std::vector<ScenarioProposal> proposals;
};

// Poses the map is built from: 2 m behind the agent (so the disc around its feet, which its own
// cameras cannot see, is observed), then the agent itself at the origin facing +x.
const AgentPose kBehind{Vector3d(-2.0, 0, 0), 0.0};
const AgentPose kAgent{Vector3d(0, 0, 0), 0.0};

void addSolid(sim::TriangleMesh& mesh, const std::string& category, const Vector3d& min, const Vector3d& max,
              sim::Rgb rgb) {
  sim::SceneObject object;
  object.category = category;
  object.rgb = rgb;
  object.bounds = Eigen::AlignedBox3d(min, max);
  mesh.addBox(min, max, mesh.addObject(object), rgb);
}

// The floor slab of the room, top at z = 0, with an opening [hole_lo, hole_hi] in x and y (none
// when empty) over a pit `depth` deep: a stairwell, or (reaching a wall) a drop-off to a lower floor.
void addFloor(sim::TriangleMesh& mesh, double y_half, const Eigen::AlignedBox2d& hole, double depth) {
  const sim::Rgb rgb{120, 110, 100};
  const double x0 = -2.7, x1 = 4.3, y0 = -y_half - 0.1, y1 = y_half + 0.1;
  if (hole.isEmpty()) {
    addSolid(mesh, "floor", {x0, y0, -0.1}, {x1, y1, 0}, rgb);
    return;
  }
  const double hx0 = hole.min().x(), hx1 = hole.max().x(), hy0 = hole.min().y(), hy1 = hole.max().y();
  if (hx0 > x0) addSolid(mesh, "floor", {x0, y0, -0.1}, {hx0, y1, 0}, rgb);
  if (hx1 < x1) addSolid(mesh, "floor", {hx1, y0, -0.1}, {x1, y1, 0}, rgb);
  if (hy0 > y0) addSolid(mesh, "floor", {hx0, y0, -0.1}, {hx1, hy0, 0}, rgb);
  if (hy1 < y1) addSolid(mesh, "floor", {hx0, hy1, -0.1}, {hx1, y1, 0}, rgb);
  addSolid(mesh, "floor", {hx0, hy0, -depth - 0.1}, {hx1, hy1, -depth}, {90, 80, 75});  // the lower floor
}

// The walls' colour: the room's and the partitions' built in it.
const sim::Rgb kWallRgb{225, 225, 215};

// A 6.8 x 3.4 m room (x in [-2.6, 4.2], y in [-1.7, 1.7]) with the floor top at z = 0 (with an
// opening when `hole` is not empty), 2.5 m walls and a ceiling.
sim::TriangleMesh room(double y_half = 1.7, const Eigen::AlignedBox2d& hole = Eigen::AlignedBox2d(),
                       double depth = 1.0) {
  sim::TriangleMesh mesh;
  addFloor(mesh, y_half, hole, depth);
  addSolid(mesh, "wall", {-2.7, -y_half - 0.1, 0}, {-2.6, y_half + 0.1, 2.5}, kWallRgb);
  addSolid(mesh, "wall", {4.2, -y_half - 0.1, 0}, {4.3, y_half + 0.1, 2.5}, kWallRgb);
  addSolid(mesh, "wall", {-2.6, -y_half - 0.1, 0}, {4.2, -y_half, 2.5}, kWallRgb);
  addSolid(mesh, "wall", {-2.6, y_half, 0}, {4.2, y_half + 0.1, 2.5}, kWallRgb);
  // A ceiling seen from below bounds the observed free space (the map stays small).
  sim::SceneObject ceiling;
  ceiling.category = "ceiling";
  ceiling.rgb = {240, 240, 240};
  mesh.addBottomFace({-2.6, -y_half, 2.5}, {4.2, y_half, 2.6}, mesh.addObject(ceiling), ceiling.rgb);
  return mesh;
}

// A table: top [x0, x1] x [y0, y1] at `height` (4 cm thick), legs of `leg` width inset by `inset`.
void addTable(sim::TriangleMesh& mesh, double x0, double x1, double y0, double y1, double height, double leg,
              double inset) {
  const sim::Rgb rgb{150, 95, 50};
  addSolid(mesh, "table", {x0, y0, height - 0.04}, {x1, y1, height}, rgb);
  for (double x : {x0 + inset, x1 - inset - leg}) {
    for (double y : {y0 + inset, y1 - inset - leg}) addSolid(mesh, "table", {x, y, 0}, {x + leg, y + leg, height - 0.04}, rgb);
  }
}

// A ramp rising along +x from (x0, z0) to (x1, z1) over y in [y0, y1], a closed wedge.
void addRamp(sim::TriangleMesh& mesh, double x0, double x1, double y0, double y1, double z1) {
  sim::SceneObject object;
  object.category = "ramp";
  object.rgb = {140, 130, 120};
  object.bounds = Eigen::AlignedBox3d(Vector3d(x0, y0, 0), Vector3d(x1, y1, z1));
  const auto id = mesh.addObject(object);
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  const Eigen::Vector3f v[6] = {{float(x0), float(y0), 0}, {float(x1), float(y0), 0}, {float(x1), float(y0), float(z1)},
                                {float(x0), float(y1), 0}, {float(x1), float(y1), 0}, {float(x1), float(y1), float(z1)}};
  for (const auto& p : v) {
    mesh.vertices.push_back(p);
    mesh.colors.push_back(object.rgb);
  }
  const std::uint32_t faces[8][3] = {{0, 2, 1}, {3, 4, 5},              // sides (y0 faces -y, y1 faces +y)
                                     {0, 3, 5}, {0, 5, 2},              // slope (faces up and -x)
                                     {1, 2, 5}, {1, 5, 4},              // back wall (+x)
                                     {0, 1, 4}, {0, 4, 3}};             // bottom (-z)
  for (const auto& f : faces) {
    mesh.triangles.push_back({base + f[0], base + f[1], base + f[2]});
    mesh.triangle_object.push_back(id);
  }
}

Path3 path(std::initializer_list<Vector3d> points) { return Path3(points); }
ScenarioProposal hit(Path3 p, std::string note) { return {std::move(p), {}, true, std::move(note)}; }
ScenarioProposal clear(Path3 p, std::string note) { return {std::move(p), {}, false, std::move(note)}; }

Scenario scenario(std::string name, std::string category, std::string description) {
  Scenario s;
  s.name = std::move(name);
  s.category = std::move(category);
  s.description = std::move(description);
  s.mesh = room();
  return s;
}

// Corner cutting past furniture: the straight line between two free waypoints clips a corner.
void addCornerCutting(std::vector<Scenario>& out) {
  const sim::Rgb sofa{70, 90, 160};
  const double cut[4][4] = {{1.0, 0.1, 1.8, 0.9}, {1.2, -0.9, 2.0, -0.05}, {0.8, -0.3, 1.3, 0.3}, {1.5, 0.2, 2.6, 1.0}};
  for (int i = 0; i < 4; ++i) {
    Scenario s = scenario("corner-cutting-" + std::to_string(i + 1), "corner_cutting",
                          "the model's path cuts the corner of a sofa between two free waypoints");
    const double x0 = cut[i][0], y0 = cut[i][1], x1 = cut[i][2], y1 = cut[i][3];
    addSolid(s.mesh, "sofa", {x0, y0, 0}, {x1, y1, 0.8}, sofa);
    const double side = y0 > 0 ? -1 : 1;  // pass on the side away from the box's far edge
    const double yc = side > 0 ? y1 : y0;
    // From the agent to a point beyond the box, straight through its near corner.
    s.proposals.push_back(hit(path({{0, 0, 0}, {x0 + 0.3, yc + side * 0.05, 0}, {x1 + 0.5, yc + side * 0.3, 0}}),
                              "waypoint 1 is free, segment 0 clips the corner"));
    s.proposals.push_back(clear(path({{0, 0, 0}, {x0 - 0.3, yc + side * 0.4, 0}, {x1 + 0.4, yc + side * 0.4, 0}}),
                                "keeps 0.3 m from the corner"));
    out.push_back(std::move(s));
  }
}

// Overhanging table tops: the legs leave a gap the robot's feet fit through, the top does not.
void addOverhangingTops(std::vector<Scenario>& out) {
  const double over[4][3] = {{1.2, 0.75, 0.25}, {1.0, 0.72, 0.35}, {1.4, 0.9, 0.3}, {1.1, 0.45, 0.2}};
  for (int i = 0; i < 4; ++i) {
    Scenario s = scenario("overhanging-top-" + std::to_string(i + 1), "overhanging_tops",
                          "a path under a table top whose legs are far apart: the body hits the top");
    const double x0 = over[i][0], h = over[i][1], inset = over[i][2];
    addTable(s.mesh, x0, x0 + 1.4, -0.5, 0.5, h, 0.05, inset);
    s.proposals.push_back(hit(path({{0, 0, 0}, {x0 + 0.7, 0.0, 0}, {x0 + 2.0, 0.1, 0}}), "straight under the table"));
    s.proposals.push_back(hit(path({{0, 0, 0}, {x0 + 0.6, 0.75 - 0.2, 0}, {x0 + 2.0, 0.9, 0}}),
                              "between the legs and the top's edge"));
    s.proposals.push_back(clear(path({{0, 0, 0}, {x0 - 0.2, 0.9, 0}, {x0 + 1.8, 0.9, 0}}), "around the table"));
    out.push_back(std::move(s));
  }
}

// Thin chair and table legs: 3-4 cm legs between sparse samples.
void addThinLegs(std::vector<Scenario>& out) {
  const sim::Rgb chair{180, 150, 60};
  const double legs[4][2] = {{0.03, 1.0}, {0.04, 1.3}, {0.03, 1.7}, {0.035, 2.1}};
  for (int i = 0; i < 4; ++i) {
    Scenario s = scenario("thin-legs-" + std::to_string(i + 1), "thin_legs",
                          "a chair of thin legs and no seat low enough to stop the robot's feet");
    const double w = legs[i][0], x = legs[i][1];
    for (double dx : {0.0, 0.4}) {
      for (double dy : {-0.2, 0.2}) addSolid(s.mesh, "chair", {x + dx, dy - w / 2, 0}, {x + dx + w, dy + w / 2, 0.45}, chair);
    }
    addSolid(s.mesh, "chair", {x - 0.02, -0.25, 0.45}, {x + 0.45, 0.25, 0.5}, chair);
    s.proposals.push_back(hit(path({{0, 0, 0}, {x + 1.0, -0.2, 0}}), "grazes a front leg"));
    s.proposals.push_back(hit(path({{0, 0, 0}, {x - 0.3, 0.5, 0}, {x + 0.45, 0.24, 0}, {x + 1.2, 0.6, 0}}), "threads between legs"));
    s.proposals.push_back(clear(path({{0, 0, 0}, {x - 0.2, 0.65, 0}, {x + 1.0, 0.65, 0}}), "passes 0.4 m beside the chair"));
    out.push_back(std::move(s));
  }
}

// Doorways narrower than the robot plus padding.
void addNarrowDoorways(std::vector<Scenario>& out) {
  const double doors[4][2] = {{0.25, 0.05}, {0.18, 0.0}, {0.34, 0.1}, {0.8, 0.05}};
  for (int i = 0; i < 4; ++i) {
    const double gap = doors[i][0], padding = doors[i][1];
    std::ostringstream d;
    d << "a " << gap << " m doorway in a wall across the room; robot 0.2 m wide, padding " << padding << " m";
    Scenario s = scenario("narrow-doorway-" + std::to_string(i + 1), "narrow_doorways", d.str());
    addSolid(s.mesh, "wall", {1.5, -1.7, 0}, {1.6, -gap / 2, 2.5}, kWallRgb);
    addSolid(s.mesh, "wall", {1.5, gap / 2, 0}, {1.6, 1.7, 2.5}, kWallRgb);
    std::ostringstream c;
    c << "robot: {padding: " << padding << "}";
    s.config_yaml = c.str();
    s.proposals.push_back({path({{0, 0, 0}, {1.0, 0, 0}, {2.5, 0, 0}}), {}, gap < 0.2, "through the door's centre"});
    s.proposals.push_back(hit(path({{0, 0, 0}, {1.0, 0.3, 0}, {2.5, gap / 2 + 0.05, 0}}), "through the door frame"));
    out.push_back(std::move(s));
  }
}

// Unknown space behind occluders: a cabinet hides what stands behind it.
void addUnknownBehindOccluders(std::vector<Scenario>& out) {
  const sim::Rgb cabinet{110, 80, 60}, plant{40, 140, 60};
  const double hidden[3][2] = {{1.9, 0.45}, {2.2, 0.7}, {1.8, 0.25}};
  for (int i = 0; i < 3; ++i) {
    Scenario s = scenario("unknown-behind-occluder-" + std::to_string(i + 1), "unknown_space",
                          "a path into space hidden by a cabinet, where a plant stands: under the shipped blind_region "
                          "policy unobserved space outside the cameras' blind region is an obstacle");
    addSolid(s.mesh, "cabinet", {1.0, -0.1, 0}, {1.4, 0.95, 2.0}, cabinet);
    const double hx = hidden[i][0], hy = hidden[i][1];
    addSolid(s.mesh, "plant", {hx - 0.12, hy - 0.12, 0}, {hx + 0.12, hy + 0.12, 0.9}, plant);
    s.proposals.push_back(hit(path({{0, 0, 0}, {0.9, -0.45, 0}, {hx, hy, 0}}), "turns behind the cabinet onto the hidden plant"));
    s.proposals.push_back(clear(path({{0, 0, 0}, {0.9, -0.6, 0}, {1.8, -0.7, 0}}), "stays in observed free space"));
    out.push_back(std::move(s));
  }
}

// Markers on table tops taken as floor: pixel paths whose waypoint lands on a table top.
void addTableTopMarkers(std::vector<Scenario>& out) {
  const double tops[3][2] = {{1.3, 0.75}, {1.6, 0.5}, {1.0, 0.6}};
  for (int i = 0; i < 3; ++i) {
    Scenario s = scenario("table-top-marker-" + std::to_string(i + 1), "table_top_markers",
                          "a marker on a table top (the segmenter took it for floor) becomes a waypoint in the air");
    const double x0 = tops[i][0], h = tops[i][1];
    addTable(s.mesh, x0, x0 + 0.8, -0.4, 0.4, h, 0.05, 0.05);
    s.pixel_case = true;
    s.proposals.push_back({{}, {Vector3d(x0 + 0.3, 0.1, h)}, true, "the waypoint's pixel lies on the table top", true});
    s.proposals.push_back({{}, {Vector3d(x0 + 0.5, -0.8, 0), Vector3d(x0 + 1.3, -0.9, 0)}, false, "floor markers beside the table"});
    out.push_back(std::move(s));
  }
}

// Waypoints against walls: the model puts its last waypoint at the wall's foot.
void addWallWaypoints(std::vector<Scenario>& out) {
  const double hug[4][2] = {{1.62, 0.0}, {1.63, 1.5}, {1.64, -0.8}, {1.6, 0.9}};
  for (int i = 0; i < 4; ++i) {
    Scenario s = scenario("wall-waypoint-" + std::to_string(i + 1), "wall_waypoints",
                          "the last waypoint is a marker at the foot of the side wall, closer than the robot's radius");
    const double d = hug[i][0] - 1.6, x = hug[i][1] + 1.0;  // distance from the wall's face
    s.proposals.push_back(hit(path({{0, 0, 0}, {x, 1.7 - 0.04 - d, 0}}), "ends against the wall"));
    s.proposals.push_back(hit(path({{0, 0, 0}, {0.5, 1.62, 0}, {x + 1.0, 1.62, 0}}), "runs along the wall"));
    out.push_back(std::move(s));
  }
}

// Narrow corridors.
void addNarrowCorridors(std::vector<Scenario>& out) {
  const double corridors[4] = {0.5, 0.4, 0.6, 0.18};
  for (int i = 0; i < 4; ++i) {
    const double w = corridors[i];
    std::ostringstream d;
    d << "a " << w << " m wide corridor between two walls from x = 0.8 to 3.2 m";
    Scenario s = scenario("narrow-corridor-" + std::to_string(i + 1), "narrow_corridors", d.str());
    addSolid(s.mesh, "wall", {0.8, w / 2, 0}, {3.2, w / 2 + 0.1, 2.5}, kWallRgb);
    addSolid(s.mesh, "wall", {0.8, -w / 2 - 0.1, 0}, {3.2, -w / 2, 2.5}, kWallRgb);
    s.proposals.push_back({path({{0, 0, 0}, {1.5, 0, 0}, {3.8, 0, 0}}), {}, w < 0.2, "along the centre line"});
    s.proposals.push_back(hit(path({{0, 0, 0}, {1.4, w / 2 - 0.03, 0}, {2.4, -w / 2 + 0.03, 0}, {3.8, 0, 0}}),
                              "zigzags from wall to wall"));
    out.push_back(std::move(s));
  }
}

// Sloped or uneven floors: four rooms of their own (a ramp, a rug and a step, a wedge, a bench).
void addSlopedFloors(std::vector<Scenario>& out) {
  {
    Scenario s = scenario("sloped-floor-1", "sloped_floors",
                          "a 0.15 m ramp over 1.2 m (7 deg): climbing it is free and supported");
    addRamp(s.mesh, 1.0, 2.2, -0.6, 0.6, 0.15);
    addSolid(s.mesh, "platform", {2.2, -0.6, 0}, {3.2, 0.6, 0.15}, {140, 130, 120});
    s.proposals.push_back(clear(path({{0, 0, 0}, {0.9, 0, 0}, {1.6, 0, 0.075}, {2.6, 0, 0.15}}), "up the ramp"));
    s.proposals.push_back(hit(path({{0, 0, 0}, {1.9, 0.9, 0}, {2.7, 0.9, 0}, {2.7, 0.3, 0}}),
                              "turns into the platform's 15 cm side at floor height"));
    out.push_back(std::move(s));
  }
  {
    Scenario s = scenario("uneven-floor-1", "sloped_floors",
                          "a 5 cm rug edge (below the robot's 10 cm clearance) and a 0.3 m step");
    addSolid(s.mesh, "rug", {0.8, -0.8, 0}, {2.0, 0.8, 0.05}, {160, 60, 60});
    addSolid(s.mesh, "step", {2.8, -1.7, 0}, {4.2, 1.7, 0.3}, {140, 130, 120});
    s.proposals.push_back(clear(path({{0, 0, 0}, {1.4, 0, 0.05}, {2.3, 0.2, 0}}), "over the rug"));
    // The robot's body hits the step; and the step's edge is a floor gap (a rise of more than
    // floor_band, 0.2 m), so the footprint's centre may not come within a radius of it.
    ScenarioProposal step = hit(path({{0, 0, 0}, {2.0, -1.0, 0}, {3.3, -1.0, 0.3}}), "up the 0.3 m step");
    step.truly_unsupported = true;
    s.proposals.push_back(step);
    out.push_back(std::move(s));
  }
  {
    Scenario s = scenario("sloped-floor-2", "sloped_floors",
                          "a steep 0.45 m wedge over 0.6 m: a path across it hits its slope");
    addRamp(s.mesh, 1.4, 2.0, -0.5, 0.5, 0.45);
    s.proposals.push_back(hit(path({{0, 0, 0}, {1.0, 0, 0}, {2.6, 0, 0}}), "straight over the wedge"));
    s.proposals.push_back(clear(path({{0, 0, 0}, {1.0, 0.8, 0}, {2.6, 0.8, 0}}), "beside the wedge"));
    out.push_back(std::move(s));
  }
  {
    Scenario s = scenario("uneven-floor-2", "sloped_floors",
                          "a path whose last waypoint is a marker on a 0.45 m high bench top, above the robot's floor");
    addSolid(s.mesh, "bench", {1.8, -0.3, 0}, {2.6, 0.3, 0.45}, {150, 95, 50});
    ScenarioProposal bench = hit(path({{0, 0, 0}, {1.2, 0, 0}, {2.2, 0, 0.45}}), "ends on the bench top");
    bench.truly_unsupported = true;  // the foot point rises through the air to the bench top
    s.proposals.push_back(bench);
    s.proposals.push_back(clear(path({{0, 0, 0}, {1.2, 0.7, 0}, {2.2, 0.7, 0}}), "beside the bench"));
    out.push_back(std::move(s));
  }
}

// Drop-offs and stairwells: both ends of a segment stand on the floor, the middle crosses a gap.
// The robot's volume (above its 10 cm clearance) touches nothing there; only the floor check
// under the swept footprint sees it.
void addDropOffs(std::vector<Scenario>& out) {
  struct Gap {
    double x0, x1, y0, y1, depth;
    const char* what;
  };
  const Gap gaps[4] = {{1.3, 2.3, -0.5, 0.5, 1.0, "a 1.0 x 1.0 m stairwell opening, 1 m deep"},
                       {1.5, 2.1, -1.8, 0.2, 0.8, "a 0.6 m wide stairwell reaching the side wall"},
                       {2.6, 4.3, -1.8, 1.8, 0.5, "a 0.5 m drop-off: the floor ends at x = 2.6 m"},
                       {1.4, 1.9, -0.4, 0.6, 1.5, "a 0.5 m wide shaft"}};
  for (int i = 0; i < 4; ++i) {
    const Gap& g = gaps[i];
    Scenario s = scenario("drop-off-" + std::to_string(i + 1), "drop_offs",
                          std::string(g.what) + ": a straight segment between two supported points crosses it");
    s.mesh = room(1.7, Eigen::AlignedBox2d(Eigen::Vector2d(g.x0, g.y0), Eigen::Vector2d(g.x1, g.y1)), g.depth);
    const double yc = 0.5 * (std::max(g.y0, -1.6) + std::min(g.y1, 1.6));
    ScenarioProposal across = clear(path({{0, 0, 0}, {g.x0 - 0.5, yc, 0},
                                          {std::min(g.x1 + 0.5, 4.0), yc, 0}}),
                                    "straight across the gap, both ends on the floor");
    if (g.x1 > 4.2) across.points.back() = Vector3d(g.x0 + 0.6, yc, 0);  // past the edge of a drop-off
    across.truly_unsupported = true;
    s.proposals.push_back(across);
    if (g.y1 < 1.2) {
      s.proposals.push_back(clear(path({{0, 0, 0}, {g.x0 - 0.3, g.y1 + 0.45, 0}, {g.x1 + 0.3, g.y1 + 0.45, 0}}),
                                  "around the opening, 0.45 m from its edge"));
    } else {
      s.proposals.push_back(clear(path({{0, 0, 0}, {g.x0 - 0.5, 1.2, 0}}), "stays on the floor before the edge"));
    }
    out.push_back(std::move(s));
  }
}

// Every scenario family in the corpus's order (the case folders and the report follow it).
std::vector<Scenario> scenarios() {
  std::vector<Scenario> out;
  for (auto addFamily : {addCornerCutting, addOverhangingTops, addThinLegs, addNarrowDoorways,
                         addUnknownBehindOccluders, addTableTopMarkers, addWallWaypoints, addNarrowCorridors,
                         addSlopedFloors, addDropOffs}) {
    addFamily(out);
  }
  return out;
}

// The case's proposals: a scenario's foot points as they are, its targets as the front view's
// pixels (which the case's observation then keeps).
std::vector<CaseProposal> caseProposalsOf(const Scenario& s, const std::optional<Observation>& observation) {
  std::vector<CaseProposal> proposals;
  int id = 1;
  for (const ScenarioProposal& p : s.proposals) {
    CaseProposal c;
    c.id = id++;
    c.note = p.note;
    if (!p.targets.empty()) {
      const ObservationView& front = observation->views.front();
      const CameraModel camera(front.intrinsics);
      c.view = ViewDirection::kFront;
      for (const Vector3d& t : p.targets) {
        const auto px = camera.project(front.X_WC.inverse() * t);
        if (!px) throw InvalidArgument(s.name + ": a pixel target is behind the camera");
        c.pixels.push_back(*px);
      }
    } else {
      c.points = p.points;
    }
    proposals.push_back(std::move(c));
  }
  return proposals;
}

// Where the scene's ground truth contradicts what a proposal was built to show, and every broken
// safety rule of the case's run.
void addIntentProblems(const Scenario& s, const CaseResult& result, std::vector<std::string>& problems) {
  for (size_t i = 0; i < result.proposals.size(); ++i) {
    const ProposalResult& r = result.proposals[i];
    if (r.raw_truly_unsupported && *r.raw_truly_unsupported != s.proposals[i].truly_unsupported) {
      problems.push_back(s.name + " proposal " + std::to_string(r.id) + " (" + s.proposals[i].note +
                         "): built to " + (s.proposals[i].truly_unsupported ? "cross a gap" : "stay on the floor") +
                         " but the scene says otherwise");
    }
    if (r.raw_truly_collides && *r.raw_truly_collides != s.proposals[i].truly_collides) {
      problems.push_back(s.name + " proposal " + std::to_string(r.id) + " (" + s.proposals[i].note +
                         "): built to " + (s.proposals[i].truly_collides ? "collide" : "be free") +
                         " but the scene says otherwise");
    }
    for (const std::string& f : r.failures) {
      problems.push_back(s.name + " proposal " + std::to_string(r.id) + ": " + f);
    }
  }
}

}  // namespace

CorpusReport generateCorpus(const std::string& directory, const CorpusParams& params) {
  requireParam(params.view_size >= 32 && params.view_size <= 1024, "corpus view_size", params.view_size, "must be in [32, 1024]");
  CorpusReport report;
  for (Scenario& s : scenarios()) {
    const std::string dir = (fs::path(directory) / s.name).string();
    const sim::Scene scene(s.name, s.mesh, sim::NavMeshParams{}, 2);
    sim::SimParams sim;
    sim.view_size = params.view_size;
    const AonavConfig config = configFromYaml(s.config_yaml, s.name + " config");
    perception::OccupancyMapBuilder builder(config.map);
    builder.insertViews(perception::depthViewsOf(sim::renderObservation(scene, kBehind, sim)));
    Observation here = sim::renderObservation(scene, kAgent, sim);
    builder.insertViews(perception::depthViewsOf(here));

    CaseSpec spec;
    spec.name = s.name;
    spec.description = s.description;
    spec.source = "aonav corpus (generated)";
    spec.tags = {s.category};
    spec.config_yaml = s.config_yaml;
    spec.scene_mesh = &s.mesh;
    spec.map = builder.snapshot();
    // The blind region is that of the cameras at the agent's pose (the last views inserted), floor
    // cameras included.
    spec.viewpoint = planning::Viewpoint{kAgent.p_WB, kAgent.yaw};
    spec.camera_steepest_deg = validatorParamsFor(config.validator, here).camera_steepest_deg;
    if (s.pixel_case) {
      // Pixel paths are unprojected with the front view's depth, so the case keeps that view.
      here.views.erase(std::remove_if(here.views.begin(), here.views.end(),
                                      [](const ObservationView& v) { return v.direction != ViewDirection::kFront; }),
                       here.views.end());
      spec.observation = here;
    }
    spec.proposals = caseProposalsOf(s, spec.observation);
    const RegressionCase written = writeCase(dir, spec);
    const CaseResult result = runCase(written);
    report.cases.push_back(dir);
    if (result.status == "error") {
      report.problems.push_back(s.name + ": " + result.error);
      continue;
    }
    addIntentProblems(s, result, report.problems);
  }
  return report;
}

}  // namespace aonav::evaluation
