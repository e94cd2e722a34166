// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <Eigen/Geometry>

#include "aonav/common/scene_loading.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

// The load parameters are common's (the runtime's configuration holds them), under their names here.
using aonav::MeshLoadParams;
using aonav::parseUpAxis;
using aonav::UpAxis;

/// A loaded scene's coordinates in W stay within this distance of the origin (m): floats keep
/// millimetres out to 10 km, and a room scaled to 1e30 is a mistake.
inline constexpr double kMaxSceneCoordinate = 1e4;
/// A loaded scene's bounding box is at least this long on its longest side (m), the robot's radius:
/// a room scaled to micrometres is a mistake.
inline constexpr double kMinSceneExtent = 0.1;

/// The transform from the scene file's own frame to W (z up, metres): scale, then y-up to z-up
/// when up is y.
Eigen::Affine3d fileToWorld(const MeshLoadParams& params);

/// Loads any triangle mesh assimp reads (PLY with vertex colours, OBJ, glTF/GLB, COLLADA...).
/// Node transforms are applied and coordinates stay in the file's own frame (`params.up` decides),
/// vertex colours are used when present, else the material's diffuse colour. Each assimp mesh
/// becomes one object, named after its node or material.
/// Textures: a mesh with texture coordinates whose material has a base colour (glTF) or diffuse
/// (OBJ map_Kd, ...) texture is textured (TriangleMesh::materials), with the material's base colour
/// factor (glTF) or diffuse colour (Kd) as the factor. PNG and JPEG images are read, embedded (a GLB's
/// buffer views, data URIs) or as files relative to the scene file. A texture file that is missing, an
/// image that is neither PNG nor JPEG or does not decode, or a textured mesh without coordinates is a
/// warning (`params.warn`), and that mesh keeps its vertex or material colour. Each image's size is read
/// from its header and counted against max_texture_pixels before it is decoded; a texture file larger
/// than max_file_bytes is refused.
/// Before assimp: the file size against max_file_bytes; a PLY's header counts against the limits
/// and the file length, then its whole body (truncation, list lengths, vertex indices); an OFF's
/// header counts; a GLB's header and chunk lengths; a glTF's (.gltf, or a GLB's JSON chunk) node
/// graph, walked from its scenes' roots counting every instance (a node listed as a child twice
/// counts twice): its triangles against max_triangles, its mesh instances against the 65534
/// objects a scene holds, its node instances, nesting, cycles and node/mesh/accessor indices.
/// After: the vertex and triangle totals, face indices, every vertex finite and
/// within kMaxSceneCoordinate in W, the extent at least kMinSceneExtent, at least one triangle.
/// @throws InvalidArgument naming the file and what is wrong (a limit by its config key).
TriangleMesh loadMesh(const std::string& filename, const MeshLoadParams& params);

/// loadMesh for a file's bytes; `extension` (".ply", ".obj", ...) tells assimp the format.
/// Companion files (.mtl, glTF buffers, texture files: a warning each) are not resolved; embedded
/// textures are read. @throws InvalidArgument naming `source`.
TriangleMesh loadMeshFromMemory(const std::string& bytes, const std::string& extension, const std::string& source,
                                const MeshLoadParams& params);

/// Writes a mesh in W (z up, metres) as Wavefront OBJ with assimp's exporter (FILE.obj and a
/// FILE.mtl of object colours). Each object becomes one group named after its category, so
/// loadMesh(filename, {z, 1}) gives the same triangles and objects back.
/// @throws InvalidArgument naming the file for another extension or a failed write.
void writeMesh(const TriangleMesh& mesh, const std::string& filename);

/// The mesh of a scene source: "builtin:K" (the generated apartment) or a mesh file.
/// @throws InvalidArgument naming the source.
TriangleMesh loadSceneMesh(const std::string& source, const MeshLoadParams& params);

}  // namespace aonav::sim
