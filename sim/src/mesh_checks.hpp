// SPDX-License-Identifier: Apache-2.0
#pragma once

// The checks a scene file passes before assimp reads it (private to sim/src). Assimp 5.2 trusts a
// file's counts, lengths and indices; each format's check reads what its header claims against the
// limits (MeshLoadParams) and the file's real length, and refuses, naming the file, what assimp
// would crash on, hang on or allocate without bound for. One file a format (mesh_checks_ply.cpp,
// mesh_checks_off.cpp, mesh_checks_obj.cpp, mesh_checks_gltf.cpp); the helpers they share and the
// dispatch by extension in mesh_checks.cpp.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "aonav/sim/mesh_loader.hpp"

namespace aonav::sim::internal {

// ---- Shared by the checks and the loader.

/// Throws InvalidArgument "<source>: <why>".
[[noreturn]] void refuse(const std::string& source, const std::string& why);

/// Refuses "<count> <what> exceed <key> = <limit>" when count > limit.
void requireAtMost(std::uint64_t count, std::uint64_t limit, const char* what, const char* key,
                   const std::string& source);

/// A count as a header states it: 1 to 19 decimal digits (so it fits in 64 bits) and nothing else.
std::optional<std::uint64_t> parseCount(const std::string& token);

/// A whole token read as a number (strtod / strtold); none when the token is empty or anything
/// follows the number (a NUL inside ends c_str() early, so it is refused too).
std::optional<double> parseDouble(const std::string& token);
std::optional<long double> parseLongDouble(const std::string& token);

/// An ASCII control byte (below 0x20, or DEL) other than those in `allowed`. Text formats refuse
/// them where assimp would split words or lines differently from the check.
bool isControlByte(unsigned char c, std::string_view allowed);
/// "0x%02x".
std::string hexByte(unsigned char c);

/// Node nesting convertScene accepts (and the glTF check refuses beyond).
constexpr unsigned kMaxNodeDepth = 256;
/// TriangleMesh::addObject holds at most 65534 objects; convertScene makes one per mesh instance.
constexpr std::uint64_t kMaxSceneObjects = 65534;
/// Node instances (with or without meshes) assimp may build: each aiNode is over 1 KB, so this
/// bounds the node tree to a few hundred MB; real scenes have thousands.
constexpr std::uint64_t kMaxNodeInstances = 1u << 18;

// ---- Dispatch by extension (lower case, with its dot), in mesh_checks.cpp.

/// Whether loadMesh reads a file of this extension into memory once and hands assimp the bytes
/// (self-contained formats whose headers state counts), rather than the file name (formats with
/// companion files assimp resolves: .mtl, .bin, textures).
bool checkedInMemory(const std::string& extension);

/// A file's bytes: their size against max_file_bytes, then the check of their format, if any.
void precheck(const std::string& bytes, const std::string& extension, const std::string& source,
              const MeshLoadParams& params);

/// The check of a file assimp reads by name (not checkedInMemory), reading only what it needs
/// (a GLB's headers and JSON chunk, not its buffers). `file_bytes`: its size, already within
/// max_file_bytes.
void precheckFile(const std::string& filename, std::uint64_t file_bytes, const std::string& extension,
                  const MeshLoadParams& params);

// ---- One check a format.

/// PLY (mesh_checks_ply.cpp): the header, its counts against the limits and the file length, then
/// the whole body (truncation, list lengths, vertex indices, triangles against max_triangles).
void checkPly(const std::string& bytes, const std::string& source, const MeshLoadParams& params);

/// OFF (mesh_checks_off.cpp): text only, the header counts, every vertex and face line.
void checkOff(const std::string& bytes, const std::string& source, const MeshLoadParams& params);

/// OBJ (mesh_checks_obj.cpp): every f, l, p index names a v, vt, vn the file defines.
void checkObj(const std::string& bytes, const std::string& source);

/// n bytes at an offset of a file (from memory, or read from the file).
using ReadBytes = std::function<std::string(std::uint64_t at, size_t n)>;

/// GLB (mesh_checks_gltf.cpp): the 12-byte header and each chunk header against the file's real
/// length. Returns where the JSON chunk (chunk 0) lies: its offset and length.
std::pair<std::uint64_t, std::uint64_t> checkGlb(std::uint64_t file_bytes, const ReadBytes& read,
                                                 const std::string& source);

/// glTF (mesh_checks_gltf.cpp; `text`: a .gltf file or a GLB's JSON chunk): the JSON parses, and
/// its node graph, walked from its scenes' roots counting every instance, stays within the limits.
void checkGltfNodes(std::string text, const std::string& source, const MeshLoadParams& params);

}  // namespace aonav::sim::internal
