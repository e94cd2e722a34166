// SPDX-License-Identifier: Apache-2.0
// The mesh loader's checks on hostile files: before assimp (sizes, PLY header and body, OFF
// counts) and after (limits, indices, finite coordinates, extent).
#include "aonav/sim/mesh_loader.hpp"

#include <cmath>
#include <cstdint>
#include <array>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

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

TEST(MeshLoaderChecks, EveryTruncatedOffIsRefused) {
  std::ostringstream s;
  s << "OFF\n# a box\n8 6 0\n";
  for (int i = 0; i < 8; ++i) s << (i & 1 ? 6 : 0) << " " << (i & 2 ? 5 : 0) << " " << (i & 4 ? 2.5 : 0) << "\n";
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& f : faces) s << "4 " << f[0] << " " << f[1] << " " << f[2] << " " << f[3] << "\n";
  const std::string whole = s.str();
  EXPECT_EQ(errorOf(whole, ".off"), "");
  for (size_t keep = 0; keep + 1 < whole.size(); ++keep) {
    EXPECT_FALSE(errorOf(whole.substr(0, keep), ".off").empty()) << keep;
  }
  EXPECT_NE(errorOf(whole + "4 0 1 2 3\n", ".off").find("goes on after"), std::string::npos);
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

}  // namespace
}  // namespace aonav::sim
