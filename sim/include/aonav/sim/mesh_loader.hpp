// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <Eigen/Geometry>

#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// Which axis of a scene file points up.
enum class UpAxis {
  kY,  ///< Habitat / MP3D GLB, glTF
  kZ,  ///< scans such as Replica, SketchUp/COLLADA exports
};

/// Parses "y" | "z". @throws InvalidArgument.
UpAxis parseUpAxis(const std::string& name);

struct MeshLoadParams {
  UpAxis up = UpAxis::kZ;
  double scale = 1.0;  ///< file units to metres (0.0254 for inches, 0.01 for cm), in (0, 1000]
  void validate() const;
};

/// The transform from the scene file's own frame to W (z up, metres): scale, then y-up to z-up
/// when up is y.
Eigen::Affine3d fileToWorld(const MeshLoadParams& params);

/// Loads any triangle mesh assimp reads (PLY with vertex colours, OBJ, glTF/GLB, COLLADA...).
/// Node transforms are applied and coordinates stay in the file's own frame (`params.up` decides),
/// vertex colours are used when present, else the material's diffuse colour. Each assimp mesh
/// becomes one object, named after its node or material.
/// @throws InvalidArgument naming the file when it cannot be read or holds no triangles.
TriangleMesh loadMesh(const std::string& filename, const MeshLoadParams& params);

/// Writes a mesh in W (z up, metres) as Wavefront OBJ with assimp's exporter (FILE.obj and a
/// FILE.mtl of object colours). Each object becomes one group named after its category, so
/// loadMesh(filename, {z, 1}) gives the same triangles and objects back.
/// @throws InvalidArgument naming the file for another extension or a failed write.
void writeMesh(const TriangleMesh& mesh, const std::string& filename);

/// The mesh of a scene source: "builtin:K" (the generated apartment) or a mesh file.
/// @throws InvalidArgument naming the source.
TriangleMesh loadSceneMesh(const std::string& source, const MeshLoadParams& params);

}  // namespace aonav::sim
