// SPDX-License-Identifier: Apache-2.0
#include "furniture.hpp"

#include <map>

namespace aonav::sim::internal {

std::array<std::uint8_t, 3> categoryColour(const std::string& category) {
  static const std::map<std::string, std::array<std::uint8_t, 3>> kPalette = {
      {"floor", {150, 120, 90}},   {"wall", {228, 228, 222}},   {"ceiling", {245, 245, 245}},
      {"door frame", {120, 90, 60}}, {"table", {140, 90, 40}}, {"chair", {60, 120, 200}},
      {"sofa", {170, 40, 50}},     {"bed", {235, 225, 170}},    {"shelf", {100, 70, 50}},
      {"counter", {90, 90, 100}},  {"fridge", {210, 230, 240}}, {"plant", {40, 150, 60}},
      {"tv stand", {30, 30, 30}},  {"toilet", {250, 250, 250}}, {"bathtub", {180, 220, 230}},
      {"cabinet", {160, 120, 200}}, {"desk", {200, 160, 90}},   {"armchair", {220, 120, 40}},
      {"nightstand", {120, 60, 90}}, {"sink", {200, 200, 210}}, {"wardrobe", {80, 50, 30}},
  };
  const auto it = kPalette.find(category);
  return it == kPalette.end() ? std::array<std::uint8_t, 3>{200, 200, 200} : it->second;
}

namespace {
Eigen::Vector3d lift(const Eigen::Vector2d& p, double z) { return {p.x(), p.y(), z}; }

// The strip of a footprint along one side, `depth` deep.
void sideStrip(const Eigen::Vector2d& c, const Eigen::Vector2d& h, Side side, double depth,
               Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
  lo = c - h;
  hi = c + h;
  switch (side) {
    case Side::kPlusX: lo.x() = hi.x() - depth; break;
    case Side::kMinusX: hi.x() = lo.x() + depth; break;
    case Side::kPlusY: lo.y() = hi.y() - depth; break;
    case Side::kMinusY: hi.y() = lo.y() + depth; break;
  }
}

// An upright board along one side of a block: a sofa's back, a bed's headboard.
struct Board {
  Side side;
  double depth;  // m, into the block's footprint
  double top;    // m, its top above the floor (it stands on the block)
  std::array<std::uint8_t, 3> colour;
};

// A block `height` high over the footprint `centre` +- `half`, with `board` standing on it.
void addBlockWithBoard(BoxScene& scene, const std::string& category, const std::string& room,
                       const Eigen::Vector2d& centre, const Eigen::Vector2d& half, double height,
                       const Board& board) {
  const int id = scene.addObject(category, room, categoryColour(category));
  scene.addPart(id, lift(centre - half, 0.0), lift(centre + half, height));
  Eigen::Vector2d lo, hi;
  sideStrip(centre, half, board.side, board.depth, lo, hi);
  scene.addPart(id, lift(lo, height), lift(hi, board.top), board.colour);
}
}  // namespace

void addTable(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre,
              const Eigen::Vector2d& half, double height) {
  const int id = scene.addObject("table", room, categoryColour("table"));
  scene.addPart(id, lift(centre - half, height - 0.04), lift(centre + half, height));
  // Thin legs set in from the edges: the top overhangs them.
  const double inset = std::min(0.12, 0.3 * std::min(half.x(), half.y()));
  const double leg = 0.025;
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      const Eigen::Vector2d p = centre + Eigen::Vector2d(sx * (half.x() - inset), sy * (half.y() - inset));
      scene.addPart(id, lift(p.array() - leg, 0.0), lift(p.array() + leg, height - 0.04),
                    {120, 75, 30});
    }
  }
}

void addChair(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre, Side back) {
  const int id = scene.addObject("chair", room, categoryColour("chair"));
  const Eigen::Vector2d half(0.22, 0.22);
  scene.addPart(id, lift(centre - half, 0.42), lift(centre + half, 0.46));
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      const Eigen::Vector2d p = centre + Eigen::Vector2d(sx * 0.19, sy * 0.19);
      scene.addPart(id, lift(p.array() - 0.015, 0.0), lift(p.array() + 0.015, 0.42), {50, 100, 180});
    }
  }
  Eigen::Vector2d lo, hi;
  sideStrip(centre, half, back, 0.04, lo, hi);
  scene.addPart(id, lift(lo, 0.46), lift(hi, 0.92));
}

void addSofa(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre,
             const Eigen::Vector2d& half, Side back) {
  addBlockWithBoard(scene, "sofa", room, centre, half, 0.45, Board{back, 0.2, 0.85, {150, 30, 40}});
}

void addBed(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre,
            const Eigen::Vector2d& half, Side head) {
  addBlockWithBoard(scene, "bed", room, centre, half, 0.5, Board{head, 0.06, 1.0, {110, 70, 40}});
}

void addPlant(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre) {
  const int id = scene.addObject("plant", room, categoryColour("plant"));
  scene.addPart(id, lift(centre.array() - 0.15, 0.0), lift(centre.array() + 0.15, 0.35),
                {110, 80, 60});
  scene.addPart(id, lift(centre.array() - 0.22, 0.35), lift(centre.array() + 0.22, 1.2));
}

void addBlock(BoxScene& scene, const std::string& category, const std::string& room,
              const Eigen::Vector2d& centre, const Eigen::Vector2d& half, double height) {
  const int id = scene.addObject(category, room, categoryColour(category));
  scene.addPart(id, lift(centre - half, 0.0), lift(centre + half, height));
}

}  // namespace aonav::sim::internal
