// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/apartment_generator.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "aonav/common/errors.hpp"
#include "furniture.hpp"

namespace aonav::sim {

using internal::Side;

void ApartmentParams::validate() const {
  requireParam(rooms_per_row == 0 || (rooms_per_row >= 1 && rooms_per_row <= 6),
               "apartment.rooms_per_row", rooms_per_row, "must be 0 (from the seed) or in [1, 6]");
  requireParam(corridor_width >= 1.0 && corridor_width <= 4.0, "apartment.corridor_width",
               corridor_width, "must be in [1, 4] m");
  requireParam(wall_height >= 2.0 && wall_height <= 5.0, "apartment.wall_height", wall_height,
               "must be in [2, 5] m");
  requireParam(door_width >= 0.6 && door_width <= 2.0, "apartment.door_width", door_width,
               "must be in [0.6, 2] m");
  requireParam(door_height >= 1.8 && door_height < wall_height, "apartment.door_height",
               door_height, "must be in [1.8, wall_height) m");
}

const Room* Apartment::roomAt(const Eigen::Vector2d& p) const {
  for (const Room& r : rooms) {
    if (r.area.contains(p)) return &r;
  }
  return nullptr;
}

namespace {

constexpr double kWall = 0.1;

struct Gap {
  double from;
  double to;
};

// A wall along x (axis 0) or y (axis 1) at `at`, from `from` to `to`, with door gaps and lintels.
void addWall(BoxScene& scene, int wall, int axis, double at, double from, double to,
             std::vector<Gap> gaps, const ApartmentParams& p) {
  std::sort(gaps.begin(), gaps.end(), [](const Gap& a, const Gap& b) { return a.from < b.from; });
  auto box = [&](double a, double b, double z0, double z1) {
    if (b - a < 1e-6) return;
    if (axis == 0) {
      scene.addPart(wall, {a, at - kWall / 2, z0}, {b, at + kWall / 2, z1});
    } else {
      scene.addPart(wall, {at - kWall / 2, a, z0}, {at + kWall / 2, b, z1});
    }
  };
  double cursor = from;
  for (const Gap& g : gaps) {
    box(cursor, g.from, 0.0, p.wall_height);
    box(g.from, g.to, p.door_height, p.wall_height);
    cursor = g.to;
  }
  box(cursor, to, 0.0, p.wall_height);
}

class Placer {
 public:
  Placer(const Room& room, std::mt19937& rng) : room_(room), rng_(rng) {}

  // A footprint of `along` x `depth` against a random wall; returns false when none fits.
  bool againstWall(double along, double depth, Eigen::Vector2d& centre, Eigen::Vector2d& half,
                   Side& back) {
    const Eigen::Vector2d lo = room_.area.min().array() + 0.02;
    const Eigen::Vector2d hi = room_.area.max().array() - 0.02;
    for (int attempt = 0; attempt < 60; ++attempt) {
      const int side = std::uniform_int_distribution<int>(0, 3)(rng_);
      const bool along_x = side == 1 || side == 3;
      half = along_x ? Eigen::Vector2d(along / 2, depth / 2) : Eigen::Vector2d(depth / 2, along / 2);
      const int free_axis = along_x ? 0 : 1;
      const double a = lo[free_axis] + half[free_axis];
      const double b = hi[free_axis] - half[free_axis];
      if (b < a) continue;
      centre[free_axis] = std::uniform_real_distribution<double>(a, b)(rng_);
      switch (side) {
        case 0: centre.x() = hi.x() - half.x(); back = Side::kPlusX; break;
        case 1: centre.y() = hi.y() - half.y(); back = Side::kPlusY; break;
        case 2: centre.x() = lo.x() + half.x(); back = Side::kMinusX; break;
        default: centre.y() = lo.y() + half.y(); back = Side::kMinusY; break;
      }
      if (fits(centre, half)) {
        taken_.emplace_back(centre - half, centre + half);
        return true;
      }
    }
    return false;
  }

  // A free-standing footprint away from the walls (with room around it for chairs).
  bool freeStanding(const Eigen::Vector2d& half, double margin, Eigen::Vector2d& centre) {
    const Eigen::Vector2d lo = room_.area.min() + half + Eigen::Vector2d::Constant(margin);
    const Eigen::Vector2d hi = room_.area.max() - half - Eigen::Vector2d::Constant(margin);
    if ((hi - lo).minCoeff() < 0) return false;
    for (int attempt = 0; attempt < 60; ++attempt) {
      centre = Eigen::Vector2d(std::uniform_real_distribution<double>(lo.x(), hi.x())(rng_),
                               std::uniform_real_distribution<double>(lo.y(), hi.y())(rng_));
      const Eigen::Vector2d grown = half + Eigen::Vector2d::Constant(margin * 0.8);
      if (fits(centre, grown)) {
        taken_.emplace_back(centre - grown, centre + grown);
        return true;
      }
    }
    return false;
  }

  bool reserve(const Eigen::Vector2d& centre, const Eigen::Vector2d& half) {
    if (!room_.area.contains(Eigen::AlignedBox2d(centre - half, centre + half)) ||
        !fitsIgnoring(centre, half, taken_.size())) {
      return false;
    }
    taken_.emplace_back(centre - half, centre + half);
    return true;
  }

  void markTaken(const Eigen::AlignedBox2d& box) { taken_.push_back(box); }

 private:
  bool fits(const Eigen::Vector2d& centre, const Eigen::Vector2d& half) const {
    return fitsIgnoring(centre, half, taken_.size());
  }
  bool fitsIgnoring(const Eigen::Vector2d& centre, const Eigen::Vector2d& half, size_t n) const {
    const Eigen::AlignedBox2d box(centre - half - Eigen::Vector2d::Constant(0.1),
                                  centre + half + Eigen::Vector2d::Constant(0.1));
    for (size_t i = 0; i < n; ++i) {
      if (box.intersects(taken_[i])) return false;
    }
    for (const Eigen::Vector2d& door : room_.doors) {
      // Keep a square of 1.1 m in front of every door free.
      if (box.intersects(Eigen::AlignedBox2d(door.array() - 1.1, door.array() + 1.1))) return false;
    }
    return true;
  }

  const Room& room_;
  std::mt19937& rng_;
  std::vector<Eigen::AlignedBox2d> taken_;
};

void chairsAround(BoxScene& scene, Placer& placer, const std::string& room,
                  const Eigen::Vector2d& table, const Eigen::Vector2d& half, int count) {
  const Eigen::Vector2d offsets[4] = {{0, -(half.y() + 0.3)}, {0, half.y() + 0.3},
                                      {-(half.x() + 0.3), 0}, {half.x() + 0.3, 0}};
  const Side backs[4] = {Side::kMinusY, Side::kPlusY, Side::kMinusX, Side::kPlusX};
  for (int i = 0; i < count && i < 4; ++i) {
    const Eigen::Vector2d c = table + offsets[i];
    if (placer.reserve(c, Eigen::Vector2d(0.22, 0.22))) internal::addChair(scene, room, c, backs[i]);
  }
}

void furnish(BoxScene& scene, const Room& room, std::mt19937& rng) {
  Placer placer(room, rng);
  Eigen::Vector2d c, h;
  Side back = Side::kPlusX;
  const std::string type = room.name.substr(0, room.name.find(" 2"));
  auto wallBlock = [&](const std::string& category, double along, double depth, double height) {
    if (placer.againstWall(along, depth, c, h, back)) {
      internal::addBlock(scene, category, room.name, c, h, height);
    }
  };
  auto plant = [&] {
    if (placer.againstWall(0.45, 0.45, c, h, back)) internal::addPlant(scene, room.name, c);
  };
  if (type == "living room") {
    if (placer.againstWall(2.0, 0.9, c, h, back)) internal::addSofa(scene, room.name, c, h, back);
    if (placer.freeStanding({0.5, 0.3}, 0.5, c)) internal::addTable(scene, room.name, c, {0.5, 0.3}, 0.45);
    wallBlock("tv stand", 1.2, 0.4, 0.5);
    wallBlock("armchair", 0.8, 0.8, 0.8);
    plant();
  } else if (type == "kitchen") {
    wallBlock("counter", 2.0, 0.6, 0.9);
    wallBlock("fridge", 0.7, 0.7, 1.8);
    const Eigen::Vector2d half(0.6, 0.4);
    if (placer.freeStanding(half, 0.55, c)) {
      internal::addTable(scene, room.name, c, half, 0.75);
      chairsAround(scene, placer, room.name, c, half, 2);
    }
  } else if (type == "bedroom") {
    if (placer.againstWall(1.5, 2.0, c, h, back)) internal::addBed(scene, room.name, c, h, back);
    wallBlock("nightstand", 0.45, 0.4, 0.55);
    wallBlock("wardrobe", 1.2, 0.6, 2.0);
    plant();
  } else if (type == "office") {
    if (placer.againstWall(1.4, 0.7, c, h, back)) {
      internal::addTable(scene, room.name, c, h, 0.75);
      Eigen::Vector2d out = Eigen::Vector2d::Zero();
      switch (back) {
        case Side::kPlusX: out.x() = -(h.x() + 0.3); break;
        case Side::kMinusX: out.x() = h.x() + 0.3; break;
        case Side::kPlusY: out.y() = -(h.y() + 0.3); break;
        case Side::kMinusY: out.y() = h.y() + 0.3; break;
      }
      if (placer.reserve(c + out, {0.22, 0.22})) internal::addChair(scene, room.name, c + out, back);
    }
    wallBlock("shelf", 1.0, 0.35, 1.9);
    plant();
  } else if (type == "dining room") {
    const Eigen::Vector2d half(0.8, 0.45);
    if (placer.freeStanding(half, 0.6, c)) {
      internal::addTable(scene, room.name, c, half, 0.75);
      chairsAround(scene, placer, room.name, c, half, 4);
    }
    wallBlock("cabinet", 1.2, 0.45, 0.9);
    plant();
  } else if (type == "bathroom") {
    wallBlock("bathtub", 1.7, 0.75, 0.55);
    wallBlock("toilet", 0.4, 0.6, 0.45);
    wallBlock("sink", 0.6, 0.45, 0.85);
  }
}

}  // namespace

Apartment generateApartment(const ApartmentParams& params) {
  params.validate();
  std::mt19937 rng(params.seed);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const int n = params.rooms_per_row > 0 ? params.rooms_per_row
                                         : std::uniform_int_distribution<int>(2, 3)(rng);
  const double d0 = uniform(3.6, 4.6);
  const double d1 = uniform(3.6, 4.6);
  const double c = params.corridor_width;
  std::vector<double> cuts0{0.0}, cuts1{0.0};
  for (int i = 0; i < n; ++i) cuts0.push_back(cuts0.back() + uniform(3.6, 5.0));
  const double L = cuts0.back();
  {
    std::vector<double> w;
    for (int i = 0; i < n; ++i) w.push_back(uniform(3.6, 5.0));
    double sum = 0;
    for (double x : w) sum += x;
    for (int i = 0; i < n; ++i) cuts1.push_back(cuts1.back() + w[static_cast<size_t>(i)] * L / sum);
    cuts1.back() = L;
  }
  const double y_corridor0 = d0;
  const double y_corridor1 = d0 + c;
  const double W = d0 + c + d1;

  std::vector<std::string> names = {"living room", "kitchen", "bedroom", "office", "dining room",
                                    "bathroom"};
  std::shuffle(names.begin(), names.end(), rng);
  if (2 * n > static_cast<int>(names.size())) {
    for (int i = static_cast<int>(names.size()); i < 2 * n; ++i) names.push_back("bedroom 2");
  }

  Apartment apt;
  BoxScene& scene = apt.scene;
  const double half_wall = kWall / 2;
  // Rooms: row 0 below the corridor, row 1 above it.
  for (int row = 0; row < 2; ++row) {
    const auto& cuts = row == 0 ? cuts0 : cuts1;
    const double y0 = row == 0 ? 0.0 : y_corridor1;
    const double y1 = row == 0 ? y_corridor0 : W;
    for (int i = 0; i < n; ++i) {
      Room room;
      room.name = names[static_cast<size_t>(row * n + i)];
      room.area = Eigen::AlignedBox2d(
          Eigen::Vector2d(cuts[static_cast<size_t>(i)] + half_wall, y0 + half_wall),
          Eigen::Vector2d(cuts[static_cast<size_t>(i) + 1] - half_wall, y1 - half_wall));
      apt.rooms.push_back(room);
    }
  }
  Room hallway;
  hallway.name = "hallway";
  hallway.area = Eigen::AlignedBox2d(Eigen::Vector2d(half_wall, y_corridor0 + half_wall),
                                     Eigen::Vector2d(L - half_wall, y_corridor1 - half_wall));

  const int walls = scene.addObject("wall", "", internal::categoryColour("wall"));
  // Corridor walls with one door per room.
  for (int row = 0; row < 2; ++row) {
    std::vector<Gap> gaps;
    for (int i = 0; i < n; ++i) {
      Room& room = apt.rooms[static_cast<size_t>(row * n + i)];
      const double x = uniform(room.area.min().x() + 0.8, room.area.max().x() - 0.8);
      gaps.push_back({x - params.door_width / 2, x + params.door_width / 2});
      const double y = row == 0 ? y_corridor0 : y_corridor1;
      room.doors.emplace_back(x, y);
      hallway.doors.emplace_back(x, y);
    }
    addWall(scene, walls, 0, row == 0 ? y_corridor0 : y_corridor1, 0.0, L, gaps, params);
  }
  // Partitions, some with a door between neighbours.
  for (int row = 0; row < 2; ++row) {
    const auto& cuts = row == 0 ? cuts0 : cuts1;
    const double y0 = row == 0 ? 0.0 : y_corridor1;
    const double y1 = row == 0 ? y_corridor0 : W;
    for (int i = 1; i < n; ++i) {
      std::vector<Gap> gaps;
      if (uniform(0.0, 1.0) < 0.5) {
        const double y = uniform(y0 + 0.9, y1 - 0.9);
        gaps.push_back({y - params.door_width / 2, y + params.door_width / 2});
        const double x = cuts[static_cast<size_t>(i)];
        apt.rooms[static_cast<size_t>(row * n + i - 1)].doors.emplace_back(x, y);
        apt.rooms[static_cast<size_t>(row * n + i)].doors.emplace_back(x, y);
      }
      addWall(scene, walls, 1, cuts[static_cast<size_t>(i)], y0, y1, gaps, params);
    }
  }
  // Outer walls, floors, ceiling.
  scene.addPart(walls, {-kWall, -kWall, 0.0}, {L + kWall, 0.0, params.wall_height});
  scene.addPart(walls, {-kWall, W, 0.0}, {L + kWall, W + kWall, params.wall_height});
  scene.addPart(walls, {-kWall, 0.0, 0.0}, {0.0, W, params.wall_height});
  scene.addPart(walls, {L, 0.0, 0.0}, {L + kWall, W, params.wall_height});
  apt.rooms.push_back(hallway);
  for (const Room& room : apt.rooms) {
    const int floor = scene.addObject("floor", room.name, internal::categoryColour("floor"));
    scene.addPart(floor, {room.area.min().x() - half_wall, room.area.min().y() - half_wall, -0.1},
                  {room.area.max().x() + half_wall, room.area.max().y() + half_wall, 0.0});
  }
  const int ceiling = scene.addObject("ceiling", "", internal::categoryColour("ceiling"));
  scene.addPart(ceiling, {-kWall, -kWall, params.wall_height},
                {L + kWall, W + kWall, params.wall_height + 0.1});
  for (const Room& room : apt.rooms) {
    if (room.name != "hallway") furnish(scene, room, rng);
  }
  return apt;
}

TriangleMesh toMesh(const BoxScene& scene) {
  TriangleMesh mesh;
  for (const BoxObject& o : scene.objects()) {
    SceneObject object;
    object.category = o.category;
    object.room = o.room;
    object.rgb = o.rgb;
    mesh.addObject(object);
  }
  for (const SceneBox& b : scene.boxes()) {
    const auto id = static_cast<std::uint16_t>(b.object + 1);
    // A ceiling is its underside only: a closed box would give the navmesh a walkable roof.
    if (b.label == "ceiling") {
      mesh.addBottomFace(b.box.min(), b.box.max(), id, b.rgb);
    } else {
      mesh.addBox(b.box.min(), b.box.max(), id, b.rgb);
    }
  }
  return mesh;
}

}  // namespace aonav::sim
