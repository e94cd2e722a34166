// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for scene meshes (what `--scene FILE` / sim.scene load, through the same
// checks as loadMesh, from memory): the first byte picks the format (PLY, OFF, OBJ, STL, GLB), the rest
// is the file. Any bytes must give a sane mesh or an InvalidArgument, never a crash, hang or
// sanitizer report. Limits are lowered so that one input stays fast. An accepted mesh has finite
// vertices within kMaxSceneCoordinate, in-range indices, and an extent of at least kMinSceneExtent.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/sim/mesh_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const kExtensions[] = {".ply", ".off", ".obj", ".stl", ".glb"};
  const std::string extension = kExtensions[data[0] % 5];
  const std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  aonav::sim::MeshLoadParams params;
  params.max_file_bytes = 1 << 20;
  params.max_vertices = 100000;
  params.max_triangles = 100000;
  aonav::sim::TriangleMesh mesh;
  try {
    mesh = aonav::sim::loadMeshFromMemory(bytes, extension, "fuzz" + extension, params);
  } catch (const aonav::InvalidArgument&) {
    return 0;
  }
  if (mesh.triangles.empty() || mesh.vertices.size() > params.max_vertices ||
      mesh.triangles.size() > params.max_triangles) {
    __builtin_trap();
  }
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite() || v.cast<double>().cwiseAbs().maxCoeff() > aonav::sim::kMaxSceneCoordinate * 1.0001) {
      __builtin_trap();
    }
  }
  for (const auto& t : mesh.triangles) {
    for (auto i : t) {
      if (i >= mesh.vertices.size()) __builtin_trap();
    }
  }
  if (!(mesh.bounds().sizes().maxCoeff() >= aonav::sim::kMinSceneExtent * 0.9999)) __builtin_trap();
  return 0;
}
