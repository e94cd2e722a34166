// SPDX-License-Identifier: Apache-2.0
// The mesh loader's checks on hostile files: before assimp (sizes, PLY header and body, OFF
// counts) and after (limits, indices, finite coordinates, extent).
#include "aonav/sim/mesh_loader.hpp"

#include <cmath>
#include <cstdint>
#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/embree_renderer.hpp"
#include "aonav/sim/mesh_collision_oracle.hpp"
#include "aonav/sim/nav_mesh.hpp"
#include "support/shared_data.hpp"
#include "support/textured_scenes.hpp"

namespace aonav::sim {
namespace {

// A closed 6 x 5 x 2.5 m box: 8 corners, 12 triangles, binary little-endian PLY.
std::string boxPly(bool binary, float first_x = 0.0f, int bad_index = -1) {
  std::ostringstream header;
  header << "ply\nformat " << (binary ? "binary_little_endian" : "ascii")
         << " 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 12\nproperty list uchar int vertex_indices\nend_header\n";
  std::string text = header.str();
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  std::ostringstream ascii;
  for (int i = 0; i < 8; ++i) {
    const float v[3] = {i == 0 ? first_x : (i & 1 ? 6.0f : 0.0f), i & 2 ? 5.0f : 0.0f, i & 4 ? 2.5f : 0.0f};
    if (binary) {
      text.append(reinterpret_cast<const char*>(v), sizeof(v));
    } else {
      ascii << v[0] << " " << v[1] << " " << v[2] << "\n";
    }
  }
  int triangle = 0;
  for (const auto& f : faces) {
    for (const std::array<std::int32_t, 3>& t : {std::array<std::int32_t, 3>{f[0], f[1], f[2]},
                                                 std::array<std::int32_t, 3>{f[0], f[2], f[3]}}) {
      std::array<std::int32_t, 3> out = t;
      if (triangle++ == 7 && bad_index != -1) out[2] = bad_index;
      if (binary) {
        text.push_back('\3');
        text.append(reinterpret_cast<const char*>(out.data()), 12);
      } else {
        ascii << "3 " << out[0] << " " << out[1] << " " << out[2] << "\n";
      }
    }
  }
  return binary ? text : text + ascii.str();
}

// The same box as Wavefront OBJ (no counts in the header: the limits apply after assimp).
std::string boxObj() {
  std::ostringstream s;
  for (int i = 0; i < 8; ++i) s << "v " << (i & 1 ? 6 : 0) << " " << (i & 2 ? 5 : 0) << " " << (i & 4 ? 2.5 : 0) << "\n";
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& f : faces) s << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << " " << f[3] + 1 << "\n";
  return s.str();
}

std::string errorOf(const std::string& bytes, const std::string& ext, const MeshLoadParams& params = {}) {
  try {
    loadMeshFromMemory(bytes, ext, "test" + ext, params);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

// ---- glTF whose nodes form a DAG: node i (i < depth) lists node i + 1 twice as a child, node
// `depth` holds mesh 0 (one triangle of 1 m), so the scene expands to 2^depth instances.
std::string triangleBuffer() {
  std::string bin;
  const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const std::uint16_t indices[4] = {0, 1, 2, 0};  // the last is padding to 4 bytes
  bin.append(reinterpret_cast<const char*>(positions), sizeof(positions));
  bin.append(reinterpret_cast<const char*>(indices), sizeof(indices));
  return bin;  // 44 bytes
}

std::string base64(const std::string& bytes) {
  static const char* const kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t v = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 2]);
    out += kDigits[(v >> 18) & 63];
    out += kDigits[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kDigits[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kDigits[v & 63] : '=';
  }
  return out;
}

// The glTF JSON; `uri` empty for a GLB (the buffer is its BIN chunk), else the buffer's uri.
std::string dagJson(int depth, const std::string& uri) {
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[)";
  for (int i = 0; i < depth; ++i) s << R"({"children":[)" << i + 1 << "," << i + 1 << "]},";
  s << R"({"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},)"
    << R"({"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],)"
    << R"("buffers":[{"byteLength":44)" << (uri.empty() ? "" : R"(,"uri":")" + uri + "\"") << "}]}";
  return s.str();
}

std::string dagGlb(int depth) {
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  std::string json = dagJson(depth, "");
  while (json.size() % 4 != 0) json += ' ';
  const std::string bin = triangleBuffer();
  const auto total = static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size());
  return "glTF" + u32(2) + u32(total) + u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json +
         u32(static_cast<std::uint32_t>(bin.size())) + std::string("BIN\0", 4) + bin;
}

std::string dagGltf(int depth) {
  return dagJson(depth, "data:application/octet-stream;base64," + base64(triangleBuffer()));
}

// A 1-2 KB file of 2^depth instances made assimp 5.2 expand them all: 2.5 GB at depth 20,
// std::bad_alloc at 24, 13 s at 60. The node graph is counted before assimp reads it.
TEST(MeshLoaderChecks, AGltfNodeDagIsCountedBeforeAssimp) {
  for (const std::string ext : {".glb", ".gltf"}) {
    for (const int depth : {20, 60}) {
      const std::string bytes = ext == ".glb" ? dagGlb(depth) : dagGltf(depth);
      EXPECT_LT(bytes.size(), 3000u);
      const auto start = std::chrono::steady_clock::now();
      const std::string error = errorOf(bytes, ext);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      EXPECT_LT(seconds, 0.5) << ext << " depth " << depth;
      EXPECT_EQ(error.rfind("test" + ext + ": ", 0), 0u) << error;
      if (depth == 20) {  // 2^20 triangles are within sim.max_mesh_triangles; the objects are not
        EXPECT_NE(error.find("1048576 mesh instances"), std::string::npos) << error;
        EXPECT_NE(error.find("65534 objects"), std::string::npos) << error;
      } else {
        EXPECT_NE(error.find("exceed sim.max_mesh_triangles = 50000000"), std::string::npos) << error;
      }
    }
    // The triangle limit counts every instance: 2^10 of them.
    MeshLoadParams params;
    params.max_triangles = 1000;
    const std::string error = errorOf(ext == ".glb" ? dagGlb(10) : dagGltf(10), ext, params);
    EXPECT_NE(error.find("1024 triangles"), std::string::npos) << error;
    EXPECT_NE(error.find("sim.max_mesh_triangles = 1000"), std::string::npos) << error;
  }
}

TEST(MeshLoaderChecks, ASmallGltfNodeDagLoadsEveryInstance) {
  for (const std::string ext : {".glb", ".gltf"}) {
    const TriangleMesh mesh = loadMeshFromMemory(ext == ".glb" ? dagGlb(2) : dagGltf(2), ext, "dag" + ext, {});
    EXPECT_EQ(mesh.triangles.size(), 4u) << ext;
    EXPECT_EQ(mesh.objects.size(), 4u) << ext;
  }
}

TEST(MeshLoaderChecks, AGltfNodeCycleOrBadIndexIsRefused) {
  std::string cycle = dagGltf(3);
  cycle.replace(cycle.find(R"({"children":[3,3]})"), 18, R"({"children":[1,3]})");
  EXPECT_NE(errorOf(cycle, ".gltf").find("cycle"), std::string::npos) << errorOf(cycle, ".gltf");
  std::string child = dagGltf(3);
  child.replace(child.find(R"({"children":[3,3]})"), 18, R"({"children":[9,3]})");
  EXPECT_NE(errorOf(child, ".gltf").find("node 9"), std::string::npos) << errorOf(child, ".gltf");
  std::string mesh = dagGltf(3);
  mesh.replace(mesh.find(R"({"mesh":0})"), 10, R"({"mesh":7})");
  EXPECT_NE(errorOf(mesh, ".gltf").find("mesh 7"), std::string::npos) << errorOf(mesh, ".gltf");
  // Without a mesh below them the node copies alone are refused; so is a chain too deep for assimp.
  std::string empty = dagGltf(40);
  empty.replace(empty.find(R"({"mesh":0})"), 10, "{}");
  EXPECT_NE(errorOf(empty, ".gltf").find("node instances"), std::string::npos) << errorOf(empty, ".gltf");
  std::ostringstream chain;
  chain << R"({"asset":{"version":"2.0"},"nodes":[)";
  for (int i = 0; i < 100000; ++i) chain << R"({"children":[)" << i + 1 << "]},";
  chain << "{}]}";
  EXPECT_NE(errorOf(chain.str(), ".gltf").find("nest deeper than 256"), std::string::npos);
  std::string deep(100000, '[');
  EXPECT_NE(errorOf(R"({"asset":{"version":"2.0"},"extras":)" + deep, ".gltf").find("nest"), std::string::npos);
}

TEST(MeshLoaderChecks, TheBoxLoadsInBothPlyEncodings) {
  for (bool binary : {true, false}) {
    const TriangleMesh mesh = loadMeshFromMemory(boxPly(binary), ".ply", "box.ply", {});
    EXPECT_EQ(mesh.triangles.size(), 12u);
    EXPECT_NEAR(mesh.bounds().sizes().x(), 6.0, 1e-6);
  }
}

// Every prefix of the file is refused, never read as a smaller mesh or past its end.
TEST(MeshLoaderChecks, EveryTruncatedPlyIsRefused) {
  for (bool binary : {true, false}) {
    const std::string whole = boxPly(binary);
    const size_t body = whole.find("end_header\n") + 11;
    // An ASCII file may lose its final newline and stay whole.
    const size_t longest = binary ? whole.size() - 1 : whole.size() - 2;
    for (size_t keep = 0; keep <= longest; ++keep) {
      if (keep < body && keep % 7 != 0) continue;  // the header: a sample suffices
      EXPECT_FALSE(errorOf(whole.substr(0, keep), ".ply").empty()) << (binary ? "binary" : "ascii") << " " << keep;
    }
  }
}

// boxPly(binary) with face `face` cut to its first `corners` vertex indices.
std::string boxPlyWithShortFace(bool binary, int face, int corners) {
  std::string bytes = boxPly(binary);
  const size_t body = bytes.find("end_header\n") + 11;
  if (binary) {
    const size_t at = body + 8 * 12 + 13 * static_cast<size_t>(face);
    const std::string kept =
        std::string(1, static_cast<char>(corners)) + bytes.substr(at + 1, 4 * static_cast<size_t>(corners));
    return bytes.replace(at, 13, kept);
  }
  size_t at = body;
  for (int line = 0; line < 8 + face; ++line) at = bytes.find('\n', at) + 1;
  const size_t end = bytes.find('\n', at);
  std::istringstream words(bytes.substr(at, end - at));
  int n = 0;
  words >> n;
  std::string kept = std::to_string(corners);
  for (int k = 0; k < corners; ++k) {
    int index = 0;
    words >> index;
    kept += " " + std::to_string(index);
  }
  return bytes.replace(at, end - at, kept);
}

// A face of 0 vertex indices passed the check and assimp 5.2's triangulation aborted the process
// (ai_assert numOut != pMesh->mNumFaces, TriangulateProcess.cpp:238), in both encodings, from memory
// as from a file (Meshes.APlyFaceWithoutVertexIndicesIsRefusedNamingTheFace runs the CLI on it).
// A face of 1 or 2 (a point, a line) loads, dropped: the box keeps its other 11 triangles.
TEST(MeshLoaderChecks, APlyFaceWithoutVertexIndicesIsRefused) {
  for (bool binary : {true, false}) {
    for (int face : {0, 7, 11}) {
      EXPECT_NE(errorOf(boxPlyWithShortFace(binary, face, 0), ".ply")
                    .find("test.ply: PLY face " + std::to_string(face) + " has 0 vertex indices"),
                std::string::npos)
          << (binary ? "binary" : "ascii") << " face " << face;
    }
    for (int corners : {1, 2}) {
      const TriangleMesh mesh = loadMeshFromMemory(boxPlyWithShortFace(binary, 4, corners), ".ply", "short.ply", {});
      EXPECT_EQ(mesh.triangles.size(), 11u) << (binary ? "binary" : "ascii") << " " << corners;
    }
  }
}

std::string boxOff() {
  std::ostringstream s;
  s << "OFF\n# a box\n8 6 0\n";
  for (int i = 0; i < 8; ++i) s << (i & 1 ? 6 : 0) << " " << (i & 2 ? 5 : 0) << " " << (i & 4 ? 2.5 : 0) << "\n";
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& f : faces) s << "4 " << f[0] << " " << f[1] << " " << f[2] << " " << f[3] << "\n";
  return s.str();
}

TEST(MeshLoaderChecks, EveryTruncatedOffIsRefused) {
  const std::string whole = boxOff();
  EXPECT_EQ(errorOf(whole, ".off"), "");
  for (size_t keep = 0; keep + 1 < whole.size(); ++keep) {
    EXPECT_FALSE(errorOf(whole.substr(0, keep), ".off").empty()) << keep;
  }
  EXPECT_NE(errorOf(whole + "4 0 1 2 3\n", ".off").find("goes on after"), std::string::npos);
}

// Found by the mesh fuzzer: NUL bytes after a coordinate ("2.5\0\0\n") passed the check, which
// read the token through c_str(), while assimp ended the line there, lost count of its faces and
// aborted the process (an ai_assert in its triangulation). A carriage return splits a line for
// assimp too, so it must split it here.
TEST(MeshLoaderChecks, OffControlBytesAndCarriageReturnsCannotDesynchroniseTheCheck) {
  const std::string whole = boxOff();
  const size_t sixth_vertex = whole.find("6 0 2.5\n") + 7;
  std::string nul = whole;
  nul.insert(sixth_vertex, std::string(12, '\0'));
  EXPECT_NE(errorOf(nul, ".off").find("control byte 0x00"), std::string::npos) << errorOf(nul, ".off");
  for (char c : {'\f', '\v', '\x01', '\x7f'}) {
    std::string other = whole;
    other.insert(sixth_vertex, 1, c);
    EXPECT_NE(errorOf(other, ".off").find("control byte"), std::string::npos) << static_cast<int>(c);
  }
  std::string split = whole;  // "6 0\r2.5": two short lines for both readers
  split[sixth_vertex - 4] = '\r';
  EXPECT_NE(errorOf(split, ".off").find("fewer than 3 coordinates"), std::string::npos) << errorOf(split, ".off");
  std::string crlf = whole;  // Windows line ends stay fine
  for (size_t at = crlf.find('\n'); at != std::string::npos; at = crlf.find('\n', at + 2)) crlf.insert(at, 1, '\r');
  EXPECT_EQ(errorOf(crlf, ".off"), "");
}

TEST(MeshLoaderChecks, AsciiPlyNumbersWithANulInsideAreRefused) {
  std::string ply = boxPly(false);
  const size_t body = ply.find("end_header\n") + 11;
  const size_t first_space = ply.find(' ', body);
  ply.insert(first_space, std::string("\0\0", 2));
  EXPECT_NE(errorOf(ply, ".ply").find("is not a number"), std::string::npos) << errorOf(ply, ".ply");
}

// Found by the mesh fuzzer: a binary PLY whose property name held a run of NUL bytes
// ("property float \0\0...\0y") passed the header check, which read the name as one word, and
// crashed assimp (SEGV in its post-processing). Control bytes in the header are refused; CRLF
// line ends stay fine.
TEST(MeshLoaderChecks, PlyHeaderControlBytesAreRefused) {
  for (bool binary : {true, false}) {
    const std::string whole = boxPly(binary);
    const size_t name = whole.find("property float y") + 15;
    for (char c : {'\0', '\f', '\v', '\x01', '\x7f'}) {
      std::string bad = whole;
      bad.insert(name, std::string(c == '\0' ? 40 : 1, c));
      EXPECT_NE(errorOf(bad, ".ply").find("control byte"), std::string::npos) << binary << " " << static_cast<int>(c);
    }
    std::string crlf = whole;
    const size_t end = crlf.find("end_header\n") + 10;
    for (size_t at = crlf.find('\n'); at != std::string::npos && at <= end; at = crlf.find('\n', at + 2)) {
      crlf.insert(at, 1, '\r');
    }
    if (!binary) {
      EXPECT_EQ(errorOf(crlf, ".ply"), "") << "CRLF header";
    }
  }
}

// Found by the mesh fuzzer: an OBJ with a group ("g...") and a face index past its vertices made
// assimp 5.2 throw after allocating the group's mesh, which leaked (LeakSanitizer). OBJ indices are
// checked first: positive against the file's counts, negative against those defined before.
TEST(MeshLoaderChecks, ObjIndicesOutOfRangeAreRefusedBeforeAssimp) {
  const std::string box = "v 0 0 0\nv 6 0 0\nv 0 5 0\nv 6 5 0\nv 0 0 2.5\nv 6 0 2.5\nv 0 5 2.5\nv 6 5 2.5\n"
                          "vn 0 0 1\nvt 0 0\n";
  const std::string faces = "f 1 2 4 3\ng wall\nf 5/1 6/1 8/1 7/1\nf 1//1 5//1 6//1\nf -8 -7 -6\n";
  EXPECT_EQ(errorOf(box + faces, ".obj"), "");
  EXPECT_NE(errorOf(box + "f 1 2 3\nglTF7 8 6\nf 2 658 4\n", ".obj").find("line 13: vertex index 658 is past the file's 8"),
            std::string::npos)
      << errorOf(box + "f 1 2 3\nglTF7 8 6\nf 2 658 4\n", ".obj");
  EXPECT_NE(errorOf(box + "f 1 2 0\n", ".obj").find("vertex index \"0\""), std::string::npos);
  EXPECT_NE(errorOf(box + "f 1 2 x\n", ".obj").find("vertex index \"x\""), std::string::npos);
  EXPECT_NE(errorOf("v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", ".obj").find("vertex index \"-3\""), std::string::npos);
  EXPECT_NE(errorOf(box + "f 1/2 2/1 3/1\n", ".obj").find("texture coordinate index 2"), std::string::npos);
  EXPECT_NE(errorOf(box + "f 1//3 2//1 3//1\n", ".obj").find("normal index 3"), std::string::npos);
  EXPECT_NE(errorOf(box + "f 1 2 3\ng x\nf\xff\xff\n", ".obj").find("is not an f, l or p statement"), std::string::npos);
}

TEST(MeshLoaderChecks, BadIndicesAndCoordinatesAreRefused) {
  for (bool binary : {true, false}) {
    EXPECT_NE(errorOf(boxPly(binary, 0.0f, 8), ".ply").find("vertex index 8"), std::string::npos);
    EXPECT_NE(errorOf(boxPly(binary, 0.0f, -1000), ".ply").find("vertex index -1000"), std::string::npos);
    if (binary) {  // ASCII "nan" is a token assimp reads as 0; binary carries the NaN itself
      EXPECT_NE(errorOf(boxPly(binary, std::numeric_limits<float>::quiet_NaN()), ".ply").find("not finite"),
                std::string::npos);
    }
    EXPECT_NE(errorOf(boxPly(binary, 1e20f), ".ply").find("farther than"), std::string::npos);
  }
  MeshLoadParams tiny;
  tiny.scale = 1e-6;
  EXPECT_NE(errorOf(boxPly(true), ".ply", tiny).find("smaller than"), std::string::npos);
  tiny.scale = 0.02;  // 12 cm: the smallest scene still above kMinSceneExtent loads
  EXPECT_EQ(errorOf(boxPly(true), ".ply", tiny), "");
}

TEST(MeshLoaderChecks, LimitsAreNamedByTheirConfigKeys) {
  MeshLoadParams params;
  params.max_vertices = 7;
  EXPECT_NE(errorOf(boxPly(true), ".ply", params).find("sim.max_mesh_vertices = 7"), std::string::npos);
  EXPECT_EQ(errorOf(boxObj(), ".obj"), "");
  EXPECT_NE(errorOf(boxObj(), ".obj", params).find("sim.max_mesh_vertices = 7"), std::string::npos);
  params = {};
  params.max_triangles = 11;
  EXPECT_NE(errorOf(boxPly(true), ".ply", params).find("sim.max_mesh_triangles = 11"), std::string::npos);
  params = {};
  params.max_file_bytes = 100;
  EXPECT_NE(errorOf(boxPly(true), ".ply", params).find("sim.max_mesh_bytes = 100"), std::string::npos);
  params = {};
  params.max_vertices = 0;
  EXPECT_THROW(params.validate(), InvalidArgument);
  std::string billion = boxPly(true);
  billion.replace(billion.find("element vertex 8"), 16, "element vertex 40000000");
  EXPECT_NE(errorOf(billion, ".ply").find("need at least"), std::string::npos);
}

// Seeded random byte flips in a binary PLY: each is refused or gives a mesh that passes the
// checks (finite, indices in range); none crashes.
TEST(MeshLoaderChecks, MutatedPlysAreRefusedOrSane) {
  const std::string whole = boxPly(true);
  std::mt19937 rng(21);
  int refused = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = whole;
    for (int k = 0; k < 3; ++k) bytes[rng() % bytes.size()] = static_cast<char>(rng());
    try {
      const TriangleMesh mesh = loadMeshFromMemory(bytes, ".ply", "mutated.ply", {});
      for (const auto& v : mesh.vertices) ASSERT_TRUE(v.allFinite());
      for (const auto& t : mesh.triangles) {
        for (auto i : t) ASSERT_LT(i, mesh.vertices.size());
      }
    } catch (const InvalidArgument&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 0);
}

// ---- Textures (tests/support/textured_scenes.hpp writes the scenes; the expected texels are the
// image written, the expected factors the file's).

using testing::kQuadrantRgb;

MeshLoadParams yUp(std::vector<std::string>* warnings = nullptr) {
  MeshLoadParams params;
  params.up = UpAxis::kY;
  if (warnings != nullptr) params.warn = [warnings](const std::string& w) { warnings->push_back(w); };
  return params;
}

std::filesystem::path freshDirectory(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("aonav_textures_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

std::array<int, 3> texel(const Texture& t, int x, int y) {
  const size_t at = 3 * (static_cast<size_t>(y) * t.width + x);
  return {t.rgb[at], t.rgb[at + 1], t.rgb[at + 2]};
}

// The quad as every loader gives it: one textured material, the image's quadrants as written, and the
// file's corner (-1, 1, 0) (W: (-1, 0, 1) with y up) at the image's top-left, (1, -1, 0) at its bottom-right.
void expectTexturedQuad(const TriangleMesh& mesh, const std::array<float, 3>& factor, int tolerance = 0) {
  ASSERT_EQ(mesh.materials.size(), 1u);
  ASSERT_EQ(mesh.triangle_material, (std::vector<std::int32_t>{0, 0}));
  ASSERT_EQ(mesh.uvs.size(), mesh.vertices.size());
  const Texture& t = *mesh.materials[0].texture;
  ASSERT_EQ(t.width, 64);
  ASSERT_EQ(t.height, 64);
  const int corners[4][2] = {{0, 0}, {63, 0}, {0, 63}, {63, 63}};
  for (int q = 0; q < 4; ++q) {
    const auto got = texel(t, corners[q][0], corners[q][1]);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], kQuadrantRgb[q][c], tolerance) << "quadrant " << q;
  }
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(mesh.materials[0].factor[c], factor[c]);
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Eigen::Vector3f p = mesh.vertices[v];
    const Eigen::Vector2f expected((p.x() + 1.0f) / 2.0f, (1.0f - p.z()) / 2.0f);
    EXPECT_NEAR(mesh.uvs[v].x(), expected.x(), 1e-6) << "vertex " << v;
    EXPECT_NEAR(mesh.uvs[v].y(), expected.y(), 1e-6) << "vertex " << v;
  }
}

TEST(MeshLoaderTextures, AGlbBaseColourTextureInABufferViewIsReadWithItsFactor) {
  const std::string glb = testing::texturedQuadGlb(testing::encodeImage(testing::quadrantImage()), {0.5, 1, 0.25});
  std::vector<std::string> warnings;
  const TriangleMesh mesh = loadMeshFromMemory(glb, ".glb", "quad.glb", yUp(&warnings));
  expectTexturedQuad(mesh, {0.5f, 1.0f, 0.25f});
  EXPECT_EQ(mesh.textureBytes(), 3u * 64 * 64);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
}

TEST(MeshLoaderTextures, AGltfImageFileIsReadRelativeToTheSceneFile) {
  const auto dir = freshDirectory("gltf");
  const std::string gltf = testing::writeTexturedQuadGltf(dir, testing::encodeImage(testing::quadrantImage()));
  std::vector<std::string> warnings;
  expectTexturedQuad(loadMesh(gltf, yUp(&warnings)), {1.0f, 1.0f, 1.0f});
  EXPECT_TRUE(warnings.empty());
}

TEST(MeshLoaderTextures, AnObjMapKdJpegIsReadWithKdAsItsFactor) {
  const auto dir = freshDirectory("obj");
  const std::string obj = testing::writeTexturedQuadObj(dir, testing::encodeImage(testing::quadrantImage(), ".jpg"),
                                                        "quadrants.jpg", {0.5, 0.25, 1});
  std::vector<std::string> warnings;
  // JPEG is lossy: the corner texels within a few levels of the image written.
  expectTexturedQuad(loadMesh(obj, yUp(&warnings)), {0.5f, 0.25f, 1.0f}, 6);
  EXPECT_TRUE(warnings.empty());
}

TEST(MeshLoaderTextures, AMissingTextureFileIsAWarningAndTheMaterialColourStays) {
  const auto dir = freshDirectory("missing");
  for (const std::string& file : {testing::writeTexturedQuadGltf(dir / "gltf", "", "gone.png", {0.2, 0.4, 0.6}),
                                  testing::writeTexturedQuadObj(dir / "obj", "", "gone.png", {0.2, 0.4, 0.6})}) {
    std::vector<std::string> warnings;
    const TriangleMesh mesh = loadMesh(file, yUp(&warnings));
    EXPECT_TRUE(mesh.materials.empty()) << file;
    EXPECT_TRUE(mesh.uvs.empty() && mesh.triangle_material.empty()) << file;
    for (const Rgb& c : mesh.colors) EXPECT_EQ(c, (Rgb{51, 102, 153})) << file;  // 0.2, 0.4, 0.6 of 255
    ASSERT_EQ(warnings.size(), 1u) << file;
    EXPECT_NE(warnings[0].find(file + ": texture \"gone.png\""), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[0].find("no such file"), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[0].find("colour is used"), std::string::npos) << warnings[0];
  }
}

TEST(MeshLoaderTextures, CorruptOrForeignImagesAreWarningsNotCrashes) {
  const std::string png = testing::encodeImage(testing::quadrantImage());
  std::string flipped = png;
  for (size_t i = 40; i < flipped.size(); i += 7) flipped[i] = static_cast<char>(~flipped[i]);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {png.substr(0, 60), "does not decode"},       // the header (64 x 64) and a cut stream
      {flipped, "does not decode"},                 // the data scrambled
      {"GIF89a" + std::string(40, '\1'), "not a PNG or JPEG"},
      {std::string("\xFF\xD8\xFF\xDA", 4) + std::string(20, '\0'), "not a PNG or JPEG"},  // scan before frame
  };
  for (const auto& [image, why] : cases) {
    std::vector<std::string> warnings;
    const TriangleMesh mesh = loadMeshFromMemory(testing::texturedQuadGlb(image), ".glb", "bad.glb", yUp(&warnings));
    EXPECT_TRUE(mesh.materials.empty()) << why;
    ASSERT_EQ(warnings.size(), 1u) << why;
    EXPECT_NE(warnings[0].find(why), std::string::npos) << warnings[0];
  }
}

TEST(MeshLoaderTextures, TexelsAreBoundedByTheirConfigKeyBeforeDecoding) {
  const std::string glb = testing::texturedQuadGlb(testing::encodeImage(testing::quadrantImage()));
  MeshLoadParams params = yUp();
  params.max_texture_pixels = 4095;  // one short of 64 x 64
  EXPECT_NE(errorOf(glb, ".glb", params).find("64 x 64 texels"), std::string::npos);
  EXPECT_NE(errorOf(glb, ".glb", params).find("exceed sim.max_texture_pixels = 4095"), std::string::npos);
  params.max_texture_pixels = 4096;
  EXPECT_EQ(errorOf(glb, ".glb", params), "");
  // A PNG header claiming 100000 x 100000 texels over a few bytes: refused from its header (decoding
  // would first allocate 30 GB).
  std::string huge = testing::encodeImage(testing::quadrantImage());
  const unsigned char side[4] = {0x00, 0x01, 0x86, 0xA0};  // 100000, big-endian
  huge.replace(16, 4, reinterpret_cast<const char*>(side), 4);
  huge.replace(20, 4, reinterpret_cast<const char*>(side), 4);
  EXPECT_NE(errorOf(testing::texturedQuadGlb(huge), ".glb", yUp()).find("100000 x 100000 texels"), std::string::npos);
  params.max_texture_pixels = 0;
  EXPECT_THROW(params.validate(), InvalidArgument);
}

TEST(MeshLoaderTextures, AnExternalImageIsNotReadFromMemory) {
  const auto dir = freshDirectory("memory");
  const std::string gltf = testing::writeTexturedQuadGltf(dir, testing::encodeImage(testing::quadrantImage()));
  // A GLB naming an image file: loaded from memory, there is no folder to read it from.
  std::string json = testing::quadGltfJson("", 0, "quadrants.png", {1, 1, 1});
  while (json.size() % 4 != 0) json += ' ';
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string bin = testing::quadBuffer();
  const std::string glb = "glTF" + u32(2) + u32(static_cast<std::uint32_t>(28 + json.size() + bin.size())) +
                          u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json +
                          u32(static_cast<std::uint32_t>(bin.size())) + std::string("BIN\0", 4) + bin;
  std::vector<std::string> warnings;
  const TriangleMesh mesh = loadMeshFromMemory(glb, ".glb", "memory.glb", yUp(&warnings));
  EXPECT_TRUE(mesh.materials.empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("not read when a scene is loaded from memory"), std::string::npos) << warnings[0];
  // The same GLB as a file beside the image reads it.
  testing::writeBytes(dir / "quad.glb", glb);
  warnings.clear();
  expectTexturedQuad(loadMesh((dir / "quad.glb").string(), yUp(&warnings)), {1.0f, 1.0f, 1.0f});
  EXPECT_TRUE(warnings.empty());
}

// Seeded random byte flips in a textured GLB (its JSON, buffer and PNG alike): each is refused or gives a
// mesh whose textures, coordinates and materials are consistent; none crashes.
TEST(MeshLoaderTextures, MutatedTexturedGlbsAreRefusedOrConsistent) {
  const std::string whole = testing::texturedQuadGlb(testing::encodeImage(testing::quadrantImage(16)));
  std::mt19937 rng(33);
  int refused = 0, textured = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = whole;
    for (int k = 0; k < 2; ++k) bytes[rng() % bytes.size()] = static_cast<char>(rng());
    MeshLoadParams params = yUp();
    params.warn = [](const std::string&) {};
    try {
      const TriangleMesh mesh = loadMeshFromMemory(bytes, ".glb", "mutated.glb", params);
      ASSERT_NO_THROW(mesh.validate("mutated.glb"));
      if (!mesh.materials.empty()) {
        ++textured;
        CameraShot shot;  // whatever the coordinates became (NaN, 1e30), sampling stays in the texture
        shot.camera = CameraModel(CameraIntrinsics::fromHfov(16, 16, kPi / 2));
        shot.X_WC = levelCameraPose({0, -2, 0}, kPi / 2);
        EmbreeRenderer(mesh).render(shot);
      }
    } catch (const InvalidArgument&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_GT(textured, 0);
}

}  // namespace
}  // namespace aonav::sim

namespace aonav::sim {
namespace {

TEST(MeshLoader, LoadsTheRealHomeCollada) {
  AONAV_REQUIRE_SHARED_DATA(file, "omplapp/Home_env.dae");
  MeshLoadParams params;
  params.up = UpAxis::kZ;
  params.scale = 0.0254;  // SketchUp inches
  const TriangleMesh mesh = loadMesh(file, params);
  EXPECT_GT(mesh.triangles.size(), 600u);  // 696 triangles; its edge lines are dropped
  const Eigen::AlignedBox3d box = mesh.bounds();
  // OMPL's Home.cfg gives the volume in inches: about 18 x 18 x 3.6 m.
  EXPECT_NEAR(box.sizes().x(), (324.997 + 383.803) * 0.0254, 0.5);
  EXPECT_NEAR(box.sizes().z(), (142.33 + 0.197) * 0.0254, 0.3);
  // Walkable floor exists for the VLN-CE agent, and where it stands the mesh oracle sees no
  // collision for most sampled points (navmesh erosion and the oracle agree).
  const NavMesh nav(mesh, NavMeshParams{});
  EXPECT_GT(nav.polygonCount(), 10u);
  const MeshCollisionOracle oracle(mesh);
  std::mt19937 rng(3);
  int free = 0;
  for (int i = 0; i < 100; ++i) free += !oracle.collidesAt(nav.randomPoint(rng), OracleRobot{});
  EXPECT_GE(free, 90);
}

TEST(MeshLoader, MissingOrBadFilesAreNamedErrors) {
  EXPECT_THROW(loadMesh("/nonexistent/scene.glb", {}), InvalidArgument);
  MeshLoadParams bad;
  bad.scale = 0;
  EXPECT_THROW(bad.validate(), InvalidArgument);
  EXPECT_THROW(parseUpAxis("x"), InvalidArgument);
}


}  // namespace
}  // namespace aonav::sim

namespace aonav::sim {
namespace {

// A y-up PLY (as Habitat/MP3D scenes are) with vertex colours: a red 2 x 1 x 4 block whose
// height (file y) is 1 m.
std::string writeYUpPly() {
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_block.ply").string();
  std::ofstream out(file);
  out << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 12\n"
         "property list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 8; ++i) {
    out << (i & 1 ? 2 : 0) << " " << (i & 2 ? 1 : 0) << " " << (i & 4 ? 4 : 0) << " 255 0 0\n";
  }
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (const auto& f : faces) out << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
  return file;
}

TEST(MeshLoader, YUpFilesTurnIntoZUpWithVertexColoursAndScale) {
  const std::string file = writeYUpPly();
  MeshLoadParams params;
  params.up = UpAxis::kY;
  params.scale = 0.5;
  const TriangleMesh mesh = loadMesh(file, params);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  const Eigen::AlignedBox3d box = mesh.bounds();
  // File (x, y_up, z) -> W (x, -z, y), then scaled by 0.5.
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3d(0, -2, 0), 1e-6)) << box.min().transpose();
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3d(1, 0, 0.5), 1e-6)) << box.max().transpose();
  for (const auto& c : mesh.colors) EXPECT_EQ(c, (Rgb{255, 0, 0}));
  // Faces stay counter-clockwise from outside after the rotation: the top's normal points up.
  int up = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f n = (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    const Eigen::Vector3f centre = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3;
    if (centre.z() > 0.49f) up += n.z() > 0;
  }
  EXPECT_EQ(up, 2);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace aonav::sim

namespace aonav::sim {
namespace {

// Writing a mesh and loading it back keeps its geometry, its objects and what the oracle sees.
TEST(MeshWriter, RoundTripsGeometryObjectsAndCollisions) {
  TriangleMesh mesh;
  const auto floor = mesh.addObject({"floor", "", {90, 90, 90}, {}});
  const auto table = mesh.addObject({"table", "kitchen", {200, 40, 40}, {}});
  mesh.addBox({-2, -2, -0.1}, {2, 2, 0}, floor, {90, 90, 90});
  mesh.addBox({0.5, -0.3, 0.7}, {1.3, 0.3, 0.75}, table, {200, 40, 40});
  mesh.addBox({0.5, -0.3, 0}, {0.54, -0.26, 0.7}, table, {200, 40, 40});
  const MeshCollisionOracle before(mesh);
  for (const std::string ext : {".obj"}) {
    const std::string file = (std::filesystem::temp_directory_path() / ("aonav_written" + ext)).string();
    writeMesh(mesh, file);
    const TriangleMesh back = loadMesh(file, {});
    EXPECT_EQ(back.triangles.size(), mesh.triangles.size()) << ext;
    EXPECT_TRUE(back.bounds().min().isApprox(mesh.bounds().min(), 1e-5)) << ext;
    EXPECT_TRUE(back.bounds().max().isApprox(mesh.bounds().max(), 1e-5)) << ext;
    const MeshCollisionOracle after(back);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d a(u(rng), u(rng), 0), b(u(rng), u(rng), 0);
      ASSERT_EQ(after.sweepCollides(a, b, OracleRobot{}), before.sweepCollides(a, b, OracleRobot{})) << ext;
    }
    ASSERT_EQ(back.objects.size(), 2u);  // objects and their colours survive through the .mtl
    EXPECT_EQ(back.objects[1].category, "table");
    EXPECT_EQ(back.objects[1].rgb, (Rgb{200, 40, 40}));
  }
  EXPECT_THROW(writeMesh(mesh, "/tmp/aonav_written.ply"), InvalidArgument);
  EXPECT_THROW(writeMesh(mesh, "/nonexistent/dir/scene.obj"), InvalidArgument);
}

TEST(MeshWriter, SceneSourcesAreBuiltinApartmentsOrFiles) {
  const TriangleMesh a = loadSceneMesh("builtin:2", {});
  const TriangleMesh b = loadSceneMesh("builtin:2", {});
  EXPECT_GT(a.triangles.size(), 100u);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_THROW(loadSceneMesh("builtin:x", {}), InvalidArgument);
  EXPECT_THROW(loadSceneMesh("/nonexistent.obj", {}), InvalidArgument);
}

}  // namespace
}  // namespace aonav::sim
