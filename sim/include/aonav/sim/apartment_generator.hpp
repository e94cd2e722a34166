// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "aonav/sim/box_scene.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

struct ApartmentParams {
  unsigned seed = 1;            ///< layout seed (builtin:K uses seed K)
  int rooms_per_row = 0;        ///< rooms on each side of the corridor, 0 = 2 or 3 from the seed
  double corridor_width = 1.4;  ///< (m), in [1.0, 4]
  double wall_height = 2.6;     ///< (m), in [2, 5]
  double door_width = 0.9;      ///< (m), in [0.6, 2]
  double door_height = 2.1;     ///< (m), in [1.8, wall_height)

  /// @throws InvalidArgument naming the bad field ("apartment.<field>").
  void validate() const;
};

/// A room of a generated apartment.
struct Room {
  std::string name;                    ///< "kitchen", "hallway", ...
  Eigen::AlignedBox2d area;            ///< interior floor area in W (m)
  std::vector<Eigen::Vector2d> doors;  ///< door centres on its walls
};

struct Apartment {
  BoxScene scene;
  std::vector<Room> rooms;
  /// The room containing a point, or nullptr.
  const Room* roomAt(const Eigen::Vector2d& p) const;
};

/// A seeded apartment: two rows of rooms on either side of a corridor, doors from every room to the
/// corridor and some between neighbours, floors labelled by room, a ceiling, and furniture chosen by
/// room type (sofas, tables with thin legs and overhanging tops, chairs, beds, shelves, counters,
/// fridges, plants...), each object labelled with its category and a distinct colour. The floor is
/// at z = 0; x and y start at 0.
Apartment generateApartment(const ApartmentParams& params);

/// Triangulates a box scene: one semantic object per BoxObject; ceilings keep only their
/// downward face.
TriangleMesh toMesh(const BoxScene& scene);

}  // namespace aonav::sim
