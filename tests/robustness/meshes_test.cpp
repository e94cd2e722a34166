// SPDX-License-Identifier: Apache-2.0
// Robustness: meshes. Hostile scene files (PLY, STL, OBJ, OFF, GLB) given to the commands that load a
// scene (`render --scene`, `episodes --scene`, `run --set sim.scene=`) must be refused with exit 2
// naming the file, never a native crash, within a time limit and a 2 GiB address-space cap.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <sstream>

#include "command_runner.hpp"

namespace aonav::testing {
namespace {

CommandLimits meshLimits() { return CommandLimits{30.0, 2ull << 30, 0}; }

// A closed box room of 6 x 5 x 2.5 m (in file units times `unit`): 8 corners, 12 triangles.
struct Room {
  std::vector<std::array<double, 3>> vertices;
  std::vector<std::array<int, 3>> triangles;
};

Room boxRoom(double unit = 1.0) {
  Room room;
  for (int i = 0; i < 8; ++i) {
    room.vertices.push_back({(i & 1 ? 6.0 : 0.0) * unit, (i & 2 ? 5.0 : 0.0) * unit, (i & 4 ? 2.5 : 0.0) * unit});
  }
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& f : faces) {
    room.triangles.push_back({f[0], f[1], f[2]});
    room.triangles.push_back({f[0], f[2], f[3]});
  }
  return room;
}

std::string asciiPly(const Room& room) {
  std::ostringstream s;
  s << "ply\nformat ascii 1.0\nelement vertex " << room.vertices.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << room.triangles.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : room.vertices) s << v[0] << " " << v[1] << " " << v[2] << "\n";
  for (const auto& t : room.triangles) s << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return s.str();
}

std::string binaryPly(const Room& room) {
  std::ostringstream s;
  s << "ply\nformat binary_little_endian 1.0\nelement vertex " << room.vertices.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << room.triangles.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string text = s.str();
  auto put = [&text](const void* p, size_t n) { text.append(static_cast<const char*>(p), n); };
  for (const auto& v : room.vertices) {
    for (double c : v) {
      const float f = static_cast<float>(c);
      put(&f, 4);
    }
  }
  for (const auto& t : room.triangles) {
    const std::uint8_t n = 3;
    put(&n, 1);
    for (int i : t) {
      const std::int32_t index = i;
      put(&index, 4);
    }
  }
  return text;
}

std::string obj(const Room& room) {
  std::ostringstream s;
  s.precision(17);
  for (const auto& v : room.vertices) s << "v " << v[0] << " " << v[1] << " " << v[2] << "\n";
  for (const auto& t : room.triangles) s << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  return s.str();
}

std::string asciiStl(const Room& room, const std::string& first_coordinate = "") {
  std::ostringstream s;
  s << "solid room\n";
  bool first = true;
  for (const auto& t : room.triangles) {
    s << " facet normal 0 0 1\n  outer loop\n";
    for (int i : t) {
      const auto& v = room.vertices[static_cast<size_t>(i)];
      s << "   vertex " << (first && !first_coordinate.empty() ? first_coordinate : std::to_string(v[0])) << " "
        << v[1] << " " << v[2] << "\n";
      first = false;
    }
    s << "  endloop\n endfacet\n";
  }
  s << "endsolid room\n";
  return s.str();
}

class Meshes : public ::testing::Test {
 protected:
  CommandResult render(const std::string& scene, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args{"render", "--scene", scene, "--out", dir_ / "views", "--view-size", "32"};
    args.insert(args.end(), extra.begin(), extra.end());
    return runAonav(args, meshLimits());
  }
  // A y-up GLB's four views from (3, 3), the floor's middle.
  CommandResult renderGlb(const std::string& file, const CommandLimits& limits = meshLimits()) {
    return runAonav({"render", "--scene", file, "--agent-pose", "3 3 0 0", "--out", dir_ / "views", "--view-size",
                     "32", "--up", "y"},
                    limits);
  }
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string file = dir_ / name;
    writeWholeFile(file, bytes);
    return file;
  }
  ScratchDirectory dir_;
};

// The control: the hand-written rooms load, so a refusal below is about what was broken.
TEST_F(Meshes, TheHandWrittenRoomsLoad) {
  for (const auto& [name, bytes] : {std::pair{"room.ply", asciiPly(boxRoom())}, std::pair{"bin.ply", binaryPly(boxRoom())},
                                    std::pair{"room.obj", obj(boxRoom())}, std::pair{"room.stl", asciiStl(boxRoom())}}) {
    const CommandResult r = render(write(name, bytes));
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.describe();
  }
}

TEST_F(Meshes, ATruncatedAsciiPlyIsRefused) {
  const std::string whole = asciiPly(boxRoom());
  const size_t body = whole.find("end_header\n") + 11;
  for (size_t keep : {body, body + 20, whole.size() - 12}) {
    const std::string file = write("cut" + std::to_string(keep) + ".ply", whole.substr(0, keep));
    EXPECT_REFUSED(render(file), file);
  }
}

TEST_F(Meshes, ATruncatedBinaryPlyIsRefused) {
  const std::string whole = binaryPly(boxRoom());
  const size_t body = whole.find("end_header\n") + 11;
  for (size_t keep : {body, body + 7, body + 96, whole.size() - 3}) {
    const std::string file = write("cut" + std::to_string(keep) + ".ply", whole.substr(0, keep));
    EXPECT_REFUSED(render(file), file);
  }
}

TEST_F(Meshes, APlyHeaderClaimingABillionVerticesIsRefusedBeforeReading) {
  std::string text = binaryPly(boxRoom());
  text.replace(text.find("element vertex 8"), 16, "element vertex 1000000000");
  const std::string file = write("billion.ply", text);
  const CommandResult r = render(file);
  EXPECT_REFUSED(r, file);
  EXPECT_REFUSED(r, "1000000000");
  std::string ascii = asciiPly(boxRoom());
  ascii.replace(ascii.find("element face 12"), 15, "element face 1000000000");
  const std::string ascii_file = write("billion_faces.ply", ascii);
  EXPECT_REFUSED(render(ascii_file), ascii_file);
}

TEST_F(Meshes, APlyFaceIndexOutOfRangeIsRefused) {
  Room room = boxRoom();
  room.triangles[5][1] = 999;
  const std::string file = write("index.ply", binaryPly(room));
  EXPECT_REFUSED(render(file), file);
  const std::string negative = write("negative.ply", [] {
    Room r = boxRoom();
    r.triangles[0][0] = -5;
    return asciiPly(r);
  }());
  EXPECT_REFUSED(render(negative), negative);
}

// The box room's vertices and `lists` (each list's indices, any number of them) as the `element`
// ("face" or "tristrips") of a PLY in `format`: ascii, binary_little_endian or binary_big_endian.
std::string plyWithLists(const std::string& format, const std::vector<std::vector<int>>& lists,
                         const std::string& element = "face") {
  std::ostringstream s;
  s << "ply\nformat " << format << " 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
    << "element " << element << " " << lists.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string text = s.str();
  std::ostringstream ascii;
  auto put = [&](const void* p, size_t n) {
    if (format == "ascii") return;
    std::string bytes(static_cast<const char*>(p), n);
    if (format == "binary_big_endian") std::reverse(bytes.begin(), bytes.end());
    text += bytes;
  };
  for (const auto& v : boxRoom().vertices) {
    for (double c : v) {
      const float f = static_cast<float>(c);
      put(&f, 4);
      ascii << c << " ";
    }
    ascii << "\n";
  }
  for (const auto& list : lists) {
    const auto n = static_cast<std::uint8_t>(list.size());
    put(&n, 1);
    ascii << list.size();
    for (const int i : list) {
      const std::int32_t index = i;
      put(&index, 4);
      ascii << " " << i;
    }
    ascii << "\n";
  }
  return format == "ascii" ? text + ascii.str() : text;
}

std::vector<std::vector<int>> roomFaces() {
  std::vector<std::vector<int>> faces;
  for (const auto& t : boxRoom().triangles) faces.push_back({t[0], t[1], t[2]});
  return faces;
}

const char* const kPlyFormats[] = {"ascii", "binary_little_endian", "binary_big_endian"};

// A face of 0 vertex indices passed the check, and assimp 5.2's triangulation then aborted the
// whole process (ai_assert numOut != pMesh->mNumFaces, TriangulateProcess.cpp:238), in every
// encoding. Faces of 1 and 2 indices (a point, a line) are dropped by the loader: the room loads.
TEST_F(Meshes, APlyFaceWithoutVertexIndicesIsRefusedNamingTheFace) {
  for (const std::string format : kPlyFormats) {
    std::vector<std::vector<int>> faces = roomFaces();
    faces[3].resize(1);
    faces[5].resize(2);
    const std::string points = write(format + "_point_and_line.ply", plyWithLists(format, faces));
    const CommandResult loads = render(points);
    EXPECT_EQ(loads.exit_code, 0) << format << ": " << loads.describe();
    for (const int empty : {0, 11}) {
      faces = roomFaces();
      faces[static_cast<size_t>(empty)].clear();
      const std::string file = write(format + "_empty" + std::to_string(empty) + ".ply", plyWithLists(format, faces));
      EXPECT_REFUSED(render(file), file + ": PLY face " + std::to_string(empty) + " has 0 vertex indices");
    }
  }
}

// The same abort from a triangle strip that makes no triangle: fewer than 3 indices, or no run of 3
// between its -1 restarts. Strips with one such run load (assimp keeps a strip's last triangle).
TEST_F(Meshes, APlyTriangleStripWithoutATriangleIsRefused) {
  const std::vector<int> floor{1, 0, 3, 2};
  for (const std::string format : kPlyFormats) {
    const std::string good =
        write(format + "_strips.ply", plyWithLists(format, {floor, {4, 5, -1, 4, 5, 6}}, "tristrips"));
    const CommandResult loads = render(good);
    EXPECT_EQ(loads.exit_code, 0) << format << ": " << loads.describe();
    int k = 0;
    for (const std::vector<int>& strip : std::vector<std::vector<int>>{{}, {4}, {4, 5}, {-1}, {4, 5, -1, 6, 7}}) {
      const std::string file =
          write(format + "_strip" + std::to_string(k++) + ".ply", plyWithLists(format, {floor, strip}, "tristrips"));
      EXPECT_REFUSED(render(file), file + ": PLY tristrips 1 makes no triangle");
    }
  }
}

// Assimp 5.2 writes the faces of every element that gives them into one array sized by the first:
// a second such element overran the heap (SIGSEGV or "munmap_chunk(): invalid pointer"); a face
// element with texture coordinates but no vertex indices crashed reading faces without vertices,
// and 6 texcoord values for 2 vertex indices read past the index list.
TEST_F(Meshes, APlyWhoseFacesAssimpWouldOverrunIsRefused) {
  std::ostringstream vertices, faces;
  for (const auto& v : boxRoom().vertices) vertices << v[0] << " " << v[1] << " " << v[2] << "\n";
  for (const auto& t : boxRoom().triangles) faces << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string face12 = "element face 12\nproperty list uchar int vertex_indices\n";
  const std::string strip = "element tristrips 1\nproperty list uchar int vertex_indices\n";
  const std::string strips_first = write("strips_first.ply", header + strip + face12 + "end_header\n" + vertices.str() +
                                                                 "4 1 0 3 2\n" + faces.str());
  EXPECT_REFUSED(render(strips_first), strips_first + ": PLY elements tristrips and face both give faces");
  const std::string two = write("two_faces.ply", header + "element face 2\nproperty list uchar int vertex_indices\n" +
                                                     face12 + "end_header\n" + vertices.str() + "3 0 1 2\n3 0 2 3\n" +
                                                     faces.str());
  EXPECT_REFUSED(render(two), two + ": PLY elements face and face both give faces");
  std::string uvs;
  for (int f = 0; f < 12; ++f) uvs += "6 0 0 1 0 1 1\n";
  const std::string only_uvs = write("only_uvs.ply", header + "element face 12\nproperty list uchar float texcoord\n" +
                                                         "end_header\n" + vertices.str() + uvs);
  EXPECT_REFUSED(render(only_uvs), only_uvs + ": PLY element face has a texcoord list but no vertex_indices list");
  std::string faces_uvs;
  for (const auto& t : boxRoom().triangles) {
    faces_uvs += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) +
                 " 6 0 0 1 0 1 1\n";
  }
  const std::string textured_header = header + "element face 12\nproperty list uchar int vertex_indices\n" +
                                      "property list uchar float texcoord\nend_header\n" + vertices.str();
  const std::string textured = write("textured.ply", textured_header + faces_uvs);
  const CommandResult loads = render(textured);  // the control: 6 values for 3 vertex indices
  EXPECT_EQ(loads.exit_code, 0) << loads.describe();
  const std::string first_eleven = faces_uvs.substr(0, faces_uvs.rfind('\n', faces_uvs.size() - 2) + 1);
  const std::string line_uvs = write("line_uvs.ply", textured_header + first_eleven +
                                                         "2 1 7 6 0 0 1 0 1 1\n");
  EXPECT_REFUSED(render(line_uvs), line_uvs + ": PLY face 11 has 6 texcoord values for its 2 vertex indices");
}

TEST_F(Meshes, AnStlWithANanVertexIsRefused) {
  for (const char* bad : {"nan", "inf", "-inf"}) {
    const std::string file = write(std::string("bad_") + bad + ".stl", asciiStl(boxRoom(), bad));
    EXPECT_REFUSED(render(file), file);
  }
  // The same in a binary STL.
  const Room room = boxRoom();
  std::string bin(80, '\0');
  const std::uint32_t n = static_cast<std::uint32_t>(room.triangles.size());
  bin.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : room.triangles) {
    const float normal[3] = {0, 0, 1};
    bin.append(reinterpret_cast<const char*>(normal), 12);
    for (int i : t) {
      float v[3] = {static_cast<float>(room.vertices[static_cast<size_t>(i)][0]),
                    static_cast<float>(room.vertices[static_cast<size_t>(i)][1]),
                    static_cast<float>(room.vertices[static_cast<size_t>(i)][2])};
      if (&t == &room.triangles[3]) v[1] = std::numeric_limits<float>::quiet_NaN();
      bin.append(reinterpret_cast<const char*>(v), 12);
    }
    bin.append(2, '\0');
  }
  const std::string file = write("nan_binary.stl", bin);
  EXPECT_REFUSED(render(file), file);
}

TEST_F(Meshes, ARoomOfAbsurdSizeIsRefused) {
  // Via file coordinates.
  for (double unit : {1e30, 1e-6}) {
    std::ostringstream name;
    name << "room_" << unit << ".obj";
    const std::string file = write(name.str(), obj(boxRoom(unit)));
    EXPECT_REFUSED(render(file), file);
  }
  // Via the CLI scale and the config scale.
  const std::string room = write("room.obj", obj(boxRoom()));
  EXPECT_REFUSED(render(room, {"--scale", "1e-6"}), room);
  EXPECT_REFUSED(render(room, {"--scale", "1e30"}), "scale");
  const CommandResult run = runAonav({"run", "--out", dir_ / "run", "--set", "sim.scene=" + room, "--set",
                                      "sim.scale=1e-6", "--set", "run.episodes=1"},
                                     meshLimits());
  EXPECT_REFUSED(run, room);
}

TEST_F(Meshes, AnOffHeaderClaimingMoreThanTheFileHoldsIsRefused) {
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  const std::string file = write("huge.off", "OFF\n1000000 1000000 0\n" + body);
  EXPECT_REFUSED(render(file), file + ": the OFF header's counts");
  const std::string billion = write("billion.off", "OFF\n1000000000 1 0\n" + body);
  EXPECT_REFUSED(render(billion), billion + ": 1000000000 vertices (OFF header) exceed sim.max_mesh_vertices");
}

std::string off(const Room& room) {
  std::ostringstream s;
  s << "OFF\n" << room.vertices.size() << " " << room.triangles.size() << " 0\n";
  for (const auto& v : room.vertices) s << v[0] << " " << v[1] << " " << v[2] << "\n";
  for (const auto& t : room.triangles) s << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return s.str();
}

// Assimp 5.2 silently dropped a cut last face and read an index of 99 in an 8-vertex file.
TEST_F(Meshes, ATruncatedOffOrOneWithABadIndexIsRefused) {
  const std::string whole = off(boxRoom());
  EXPECT_EQ(render(write("room.off", whole)).exit_code, 0);
  const std::string cut = write("cut.off", whole.substr(0, whole.size() - 3));
  EXPECT_REFUSED(render(cut), cut + ": OFF face 11");
  Room room = boxRoom();
  room.triangles[11][2] = 99;
  const std::string index = write("index.off", off(room));
  EXPECT_REFUSED(render(index), index + ": OFF face 11 has vertex index 99");
}

// The four little-endian bytes of `v`.
std::string u32(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

// A GLB 2.0 file of a JSON chunk (padded here with spaces) and a BIN chunk (4-byte aligned already).
std::string glbOf(std::string json, const std::string& bin) {
  while (json.size() % 4 != 0) json += ' ';
  const auto total = static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size());
  return "glTF" + u32(2) + u32(total) + u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json +
         u32(static_cast<std::uint32_t>(bin.size())) + std::string("BIN\0", 4) + bin;
}

// A 40-byte GLB whose header claims 1 GB and a 900 MB JSON chunk hung assimp 5.2 past 30 s.
TEST_F(Meshes, AGlbWhoseHeaderClaimsMoreThanTheFileIsRefused) {
  const std::string lie = write("lie.glb", "glTF" + u32(2) + u32(1000000000) + u32(900000000) + "JSON{}  ");
  EXPECT_REFUSED(render(lie), lie + ": the GLB header says 1000000000 bytes");
  const std::string chunk = write("chunk.glb", "glTF" + u32(2) + u32(24) + u32(900000000) + "JSON{}  ");
  EXPECT_REFUSED(render(chunk), chunk + ": GLB chunk 0 claims 900000000 bytes");
}

// A GLB whose nodes form a DAG: node i (i < depth) lists node i + 1 twice as a child, node `depth`
// holds mesh 0, a 6 x 5 m floor of two triangles, so the scene expands to 2^depth instances.
std::string dagGlb(int depth) {
  std::string bin;
  const float positions[12] = {0, 0, 0, 6, 0, 0, 6, 0, 5, 0, 0, 5};  // y up
  const std::uint16_t indices[6] = {0, 2, 1, 0, 3, 2};
  bin.append(reinterpret_cast<const char*>(positions), sizeof(positions));
  bin.append(reinterpret_cast<const char*>(indices), sizeof(indices));
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[)";
  for (int i = 0; i < depth; ++i) s << R"({"children":[)" << i + 1 << "," << i + 1 << "]},";
  s << R"({"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[6,0,5]},)"
    << R"({"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12}],)"
    << R"("buffers":[{"byteLength":60}]})";
  return glbOf(s.str(), bin);
}

// A 1-2 KB GLB of 2^20 instances took assimp 5.2 to 2.5 GB before it refused "more than 65534
// objects"; 2^24 and more ended in std::bad_alloc, 2^60 took 13 s. The node graph is counted
// before assimp reads the file, so it is refused fast under a 1 GiB cap.
TEST_F(Meshes, AGlbWhoseNodesFormADagIsRefusedBeforeAssimpExpandsIt) {
  const CommandLimits tight{10.0, 1ull << 30, 0};
  const std::string small = write("dag2.glb", dagGlb(2));  // the control: 4 instances load
  const CommandResult ok = renderGlb(small, tight);
  EXPECT_EQ(ok.exit_code, 0) << ok.describe();
  for (const int depth : {20, 24, 60}) {
    const std::string bytes = dagGlb(depth);
    EXPECT_LT(bytes.size(), 2048u);
    const std::string file = write("dag" + std::to_string(depth) + ".glb", bytes);
    const CommandResult r = renderGlb(file, tight);
    EXPECT_REFUSED(r, file + ": ");
    EXPECT_REFUSED(r, depth == 60 ? "exceed sim.max_mesh_triangles" : "65534 objects");
    EXPECT_LT(r.seconds, 5.0) << r.describe();
  }
}

// A GLB of a 6 x 5 m floor (mesh 0 primitive 0, y up) and a second primitive of `mode` with
// `indices` (uint16), or without indices and `positions` of the floor's 4 positions.
std::string floorGlbWith(int mode, const std::vector<std::uint16_t>& indices, bool indexed = true, int positions = 4) {
  std::string bin;
  const float corners[12] = {0, 0, 0, 6, 0, 0, 6, 0, 5, 0, 0, 5};
  const std::uint16_t floor[6] = {0, 2, 1, 0, 3, 2};
  bin.append(reinterpret_cast<const char*>(corners), sizeof(corners));
  bin.append(reinterpret_cast<const char*>(floor), sizeof(floor));
  bin.append(reinterpret_cast<const char*>(indices.data()), 2 * indices.size());
  while (bin.size() % 4 != 0) bin += '\0';
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
    << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1},)"
    << (indexed ? R"({"attributes":{"POSITION":0},"indices":2,"mode":)" : R"({"attributes":{"POSITION":3},"mode":)")
    << mode << "}]}],"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[6,0,5]},)"
    << R"({"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"},)"
    << R"({"bufferView":2,"componentType":5123,"count":)" << indices.size() << R"(,"type":"SCALAR"},)"
    << R"({"bufferView":0,"componentType":5126,"count":)" << positions << R"(,"type":"VEC3"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12},)"
    << R"({"buffer":0,"byteOffset":60,"byteLength":)" << 2 * indices.size() << "}],"
    << R"("buffers":[{"byteLength":)" << bin.size() << "}]}";
  return glbOf(s.str(), bin);
}

// Assimp 5.2 closes an indexed line loop (mode 2) with its first line's first index: one index
// wrote a second line past the array (ai_assert, CheckValidFacesIndices, glTF2Importer.cpp:812), a
// bad first index pair left no first line to read (SIGSEGV). It counts a line strip's lines as
// count - 1 and a triangle strip's or fan's triangles as count - 2 in 32 bits: fewer vertices asked
// for 2^32 faces (std::bad_alloc under the 2 GiB cap, 64 GB without). Points, lines and the other
// line primitives are dropped, and the floor loads.
TEST_F(Meshes, AGltfLineLoopWithIndicesOrAStripWithTooFewVerticesIsRefused) {
  int k = 0;
  const auto glb = [&](const std::string& bytes) { return write("prim" + std::to_string(k++) + ".glb", bytes); };
  for (const std::string& control : {glb(floorGlbWith(0, {0, 1})), glb(floorGlbWith(1, {0, 1, 2, 3})),
                                     glb(floorGlbWith(3, {0, 1, 2})), glb(floorGlbWith(2, {}, false)),
                                     glb(floorGlbWith(5, {0, 1, 2})), glb(floorGlbWith(6, {0, 1, 2}))}) {
    const CommandResult r = renderGlb(control);
    EXPECT_EQ(r.exit_code, 0) << control << ": " << r.describe();
  }
  for (const std::vector<std::uint16_t>& loop : std::vector<std::vector<std::uint16_t>>{{0}, {0, 99}, {0, 1, 2}}) {
    const std::string file = glb(floorGlbWith(2, loop));
    EXPECT_REFUSED(renderGlb(file), file + ": glTF mesh 0 primitive 1 is a line loop (mode 2) with indices");
  }
  for (const auto& [mode, count] : std::vector<std::pair<int, int>>{{3, 0}, {5, 0}, {5, 1}, {6, 0}, {6, 1}}) {
    const std::string needle = "glTF mesh 0 primitive 1 (mode " + std::to_string(mode) + ") has " +
                               std::to_string(count) + " vertices";
    const std::string indexed = glb(floorGlbWith(mode, std::vector<std::uint16_t>(static_cast<size_t>(count), 0)));
    EXPECT_REFUSED(renderGlb(indexed), indexed + ": " + needle);
    const std::string direct = glb(floorGlbWith(mode, {}, false, count));
    EXPECT_REFUSED(renderGlb(direct), direct + ": " + needle);
  }
}

TEST_F(Meshes, AMeshOverTheConfiguredLimitsIsRefusedNamingTheKey) {
  const std::string room = write("room.ply", asciiPly(boxRoom()));
  const auto run = [&](const std::string& set) {
    return runAonav({"run", "--out", dir_ / "run", "--set", "sim.scene=" + room, "--set", set, "--set",
                     "run.episodes=1"},
                    meshLimits());
  };
  EXPECT_REFUSED(run("sim.max_mesh_bytes=100"), room + ": " + std::to_string(asciiPly(boxRoom()).size()) +
                                                     " bytes exceed sim.max_mesh_bytes = 100");
  EXPECT_REFUSED(run("sim.max_mesh_vertices=7"), "8 vertices (PLY header) exceed sim.max_mesh_vertices = 7");
  EXPECT_REFUSED(run("sim.max_mesh_triangles=11"), "12 faces (PLY header) exceed sim.max_mesh_triangles = 11");
}

}  // namespace
}  // namespace aonav::testing
