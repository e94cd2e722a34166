// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <string>

#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::testing {

/// The built-in apartment `k` (1..4), as `builtin:k` loads it.
inline std::shared_ptr<const sim::Scene> builtinScene(unsigned k) {
  return sim::Scene::load("builtin:" + std::to_string(k));
}

/// Writes the built-in apartment 1 in centimetres (every vertex times 100, z up) to `file`, a mesh
/// file name (e.g. "apartment_cm.obj"), for the tests of a scene loaded at another scale.
inline void writeApartmentInCentimetres(const std::string& file) {
  sim::TriangleMesh centimetres = builtinScene(1)->mesh();
  for (auto& v : centimetres.vertices) v *= 100.0f;
  sim::writeMesh(centimetres, file);
}

}  // namespace aonav::testing
