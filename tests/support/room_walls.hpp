// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>

#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::testing {

/// The four walls (2.5 m high, 0.1 m thick, standing on z = 0) around the 6 x 6 m square
/// [-3, 3] x [-3, 3] (W, m) of the tests' small rooms, as boxes of object `wall`.
inline void addSixMetreRoomWalls(sim::TriangleMesh& mesh, std::uint16_t wall, const sim::Rgb& rgb) {
  mesh.addBox({-3.1, -3.1, 0}, {-3, 3.1, 2.5}, wall, rgb);
  mesh.addBox({3, -3.1, 0}, {3.1, 3.1, 2.5}, wall, rgb);
  mesh.addBox({-3, -3.1, 0}, {3, -3, 2.5}, wall, rgb);
  mesh.addBox({-3, 3, 0}, {3, 3.1, 2.5}, wall, rgb);
}

}  // namespace aonav::testing
