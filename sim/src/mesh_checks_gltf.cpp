// SPDX-License-Identifier: Apache-2.0
// glTF 2: a GLB's header and chunk lengths, then the JSON's node graph (a .gltf file, or a GLB's
// JSON chunk), before assimp reads them.
#include <algorithm>
#include <cctype>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/common/text.hpp"
#include "mesh_checks.hpp"

namespace aonav::sim::internal {

// ---- GLB (binary glTF 2): a 12-byte header ("glTF", version 2, total length) and chunks of
// (length, type, data). Assimp 5.2 trusts the lengths: a 40-byte file claiming a 900 MB JSON chunk
// hung it. The header and each chunk header are checked against the file's real length here;
// `read(offset, n)` gives n bytes at offset (from memory or from the file, so a 300 MB scene is
// not read twice).
std::pair<std::uint64_t, std::uint64_t> checkGlb(std::uint64_t file_bytes, const ReadBytes& read,
                                                 const std::string& source) {
  auto u32 = [](const std::string& b, size_t at) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 8 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 16 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3])) << 24;
  };
  if (file_bytes < 20) refuse(source, "GLB of " + std::to_string(file_bytes) + " bytes: shorter than its headers");
  const std::string header = read(0, 12);
  if (header.compare(0, 4, "glTF") != 0) refuse(source, "not a GLB file (no \"glTF\" magic)");
  if (u32(header, 4) != 2) refuse(source, "GLB version " + std::to_string(u32(header, 4)) + " (expected 2)");
  if (u32(header, 8) != file_bytes) {
    refuse(source, "the GLB header says " + std::to_string(u32(header, 8)) + " bytes, the file holds " +
                       std::to_string(file_bytes) + " (truncated or a false header)");
  }
  std::uint64_t at = 12;
  std::pair<std::uint64_t, std::uint64_t> json_chunk{20, 0};
  for (int chunk = 0; at < file_bytes; ++chunk) {
    if (file_bytes - at < 8) refuse(source, "GLB chunk " + std::to_string(chunk) + ": its header is cut");
    const std::string chunk_header = read(at, 8);
    const std::uint64_t length = u32(chunk_header, 0);
    if (length > file_bytes - at - 8) {
      refuse(source, "GLB chunk " + std::to_string(chunk) + " claims " + std::to_string(length) + " bytes, " +
                         std::to_string(file_bytes - at - 8) + " remain (truncated or a false header)");
    }
    if (chunk == 0 && chunk_header.compare(4, 4, "JSON") != 0) refuse(source, "GLB chunk 0 is not JSON");
    if (chunk == 0) json_chunk = {at + 8, length};
    at += 8 + length;
  }
  return json_chunk;
}

// ---- glTF node graph. Assimp 5.2 copies a node once per reference, so nodes that list a child
// twice at each of D levels (a DAG, 1-2 KB of JSON) expand to 2^D instances: 2.5 GB at D = 20,
// std::bad_alloc beyond. The glTF JSON (a .gltf, or a GLB's JSON chunk, already bounded by
// sim.max_mesh_bytes) is walked here first, each node once (memoised, so linear in nodes and
// child references), counting what assimp would build with multiplicity and saturating.
namespace {

using nlohmann::json;

std::uint64_t addSaturating(std::uint64_t a, std::uint64_t b) {
  return a > std::numeric_limits<std::uint64_t>::max() - b ? std::numeric_limits<std::uint64_t>::max() : a + b;
}

std::string countText(std::uint64_t n) {
  return n == std::numeric_limits<std::uint64_t>::max() ? "at least " + std::to_string(n) : std::to_string(n);
}

// What a node and every instance below it make: node instances, mesh instances (one object per
// triangle primitive) and triangles; `height` is the longest chain of children below it.
struct GltfCount {
  std::uint64_t nodes = 0, objects = 0, triangles = 0;
  unsigned height = 0;
  void add(const GltfCount& other) {
    nodes = addSaturating(nodes, other.nodes);
    objects = addSaturating(objects, other.objects);
    triangles = addSaturating(triangles, other.triangles);
  }
};

// The glTF document's parts as the walk reads them: each refusal names the file and where.
class GltfWalk {
 public:
  GltfWalk(const json& doc, const std::string& source, const MeshLoadParams& params)
      : source_(source), params_(params) {
    if (!doc.is_object()) refuse(source_, "the glTF JSON is not an object");
    doc_ = &doc;
    nodes_ = &array(doc, "nodes", "");
    meshes_ = &array(doc, "meshes", "");
    accessors_ = &array(doc, "accessors", "");
  }

  void check() {
    countMeshes();
    countNodes();
    for (const std::vector<size_t>& roots : sceneRoots()) checkScene(roots);
  }

 private:
  const json& array(const json& parent, const char* key, const std::string& where) const {
    static const json kEmpty = json::array();
    const auto it = parent.find(key);
    if (it == parent.end()) return kEmpty;
    if (!it->is_array()) refuse(source_, "glTF " + where + "\"" + key + "\" is not an array");
    return *it;
  }

  size_t index(const json& value, size_t size, const std::string& what, const std::string& where) const {
    if (!value.is_number_unsigned() || value.get<std::uint64_t>() >= size) {
      refuse(source_, "glTF " + where + "names " + what + " " + shortPrefix(value.dump()) +
                          ", which does not exist (" + std::to_string(size) + " defined)");
    }
    return static_cast<size_t>(value.get<std::uint64_t>());
  }

  const json& object(const json& value, const std::string& what) const {
    if (!value.is_object()) refuse(source_, "glTF " + what + " is not an object");
    return value;
  }

  // The vertex count of a primitive's indices (else its positions) accessor; 0 without.
  std::uint64_t primitiveCount(const json& primitive, const std::string& at) const {
    const json* accessor = nullptr;
    if (const auto it = primitive.find("indices"); it != primitive.end()) {
      accessor = &*it;
    } else if (const auto attributes = primitive.find("attributes"); attributes != primitive.end()) {
      if (const auto position = object(*attributes, at + " attributes").find("POSITION");
          position != attributes->end()) {
        accessor = &*position;
      }
    }
    std::uint64_t count = 0;
    if (accessor != nullptr) {
      const json& a = object((*accessors_)[index(*accessor, accessors_->size(), "accessor", at + " ")], "accessor");
      const auto it = a.find("count");
      if (it != a.end()) {
        if (!it->is_number_unsigned()) {
          refuse(source_, "glTF accessor of " + at + " has count " + shortPrefix(it->dump()));
        }
        count = it->get<std::uint64_t>();
      }
    }
    return count;
  }

  // Assimp 5.2 closes an indexed line loop (mode 2) with the first index of the first line it kept:
  // a single index wrote a second line past its array (ai_assert in CheckValidFacesIndices, an
  // abort), a bad first index pair left none to read (SIGSEGV); the indices are in the buffer, which
  // this check does not read, and lines are no scene geometry, so an indexed line loop is refused.
  // It counts a line strip's lines (mode 3) as count - 1, a triangle strip's or fan's (5, 6)
  // triangles as count - 2, in 32 bits: fewer vertices ask for 2^32 faces (64 GB).
  void checkPrimitive(const json& primitive, std::uint64_t mode, const std::string& at) const {
    if (mode == 2 && primitive.contains("indices")) {
      refuse(source_, "glTF " + at + " is a line loop (mode 2) with indices, which assimp 5.2 crashes on when " +
                          "they are short or bad (lines are no scene geometry: give it mode 1 or 3, or drop it)");
    }
    const std::uint64_t least = mode == 3 ? 1 : mode == 5 || mode == 6 ? 2 : 0;
    if (least == 0) return;
    const std::uint64_t count = primitiveCount(primitive, at);
    if (count < least) {
      refuse(source_, "glTF " + at + " (mode " + std::to_string(mode) + ") has " + std::to_string(count) +
                          " vertices, fewer than " + std::to_string(least) +
                          " (assimp 5.2 would allocate 2^32 faces for it)");
    }
  }

  // Each mesh: one object per triangle primitive, its triangles from the accessor counts.
  void countMeshes() {
    const json& meshes = *meshes_;
    per_mesh_.assign(meshes.size(), GltfCount{});
    for (size_t m = 0; m < meshes.size(); ++m) {
      const std::string where = "mesh " + std::to_string(m);
      const json& primitives = array(object(meshes[m], where), "primitives", where + " ");
      for (size_t p = 0; p < primitives.size(); ++p) {
        const std::string at = where + " primitive " + std::to_string(p);
        const json& primitive = object(primitives[p], at);
        std::uint64_t mode = 4;  // triangles
        if (const auto it = primitive.find("mode"); it != primitive.end()) {
          if (!it->is_number_unsigned()) refuse(source_, "glTF " + at + " has mode " + shortPrefix(it->dump()));
          mode = it->get<std::uint64_t>();
        }
        checkPrimitive(primitive, mode, at);
        if (mode < 4) continue;  // points and lines: assimp drops them
        const std::uint64_t count = primitiveCount(primitive, at);
        per_mesh_[m].objects = addSaturating(per_mesh_[m].objects, 1);
        per_mesh_[m].triangles =
            addSaturating(per_mesh_[m].triangles, mode == 4 ? count / 3 : count >= 3 ? count - 2 : 0);
      }
    }
  }

  const json& children(size_t n) const {
    return array(object((*nodes_)[n], "node " + std::to_string(n)), "children", "node " + std::to_string(n) + " ");
  }

  void open(size_t n) {
    const std::string where = "node " + std::to_string(n) + " ";
    const json& node = object((*nodes_)[n], where);
    GltfCount& count = per_node_[n];
    count.nodes = 1;
    if (const auto it = node.find("mesh"); it != node.end()) {
      const GltfCount& mesh = per_mesh_[index(*it, meshes_->size(), "mesh", where)];
      count.objects = mesh.objects;
      count.triangles = mesh.triangles;
    }
    state_[n] = kOpen;
  }

  // Node n's children are all counted: its count adds every reference (a child listed twice twice).
  void close(size_t n, const json& kids) {
    for (const json& kid : kids) {
      const GltfCount& child = per_node_[kid.get<std::uint64_t>()];
      per_node_[n].add(child);
      per_node_[n].height = std::max(per_node_[n].height, child.height + 1);
    }
    if (per_node_[n].height > kMaxNodeDepth) {
      refuse(source_, "glTF nodes nest deeper than " + std::to_string(kMaxNodeDepth) + " (below node " +
                          std::to_string(n) + ")");
    }
    state_[n] = kDone;
  }

  // Each node, children first (an explicit stack: a chain of 100 000 nodes must not recurse).
  void countNodes() {
    const size_t node_count = nodes_->size();
    state_.assign(node_count, kNew);
    has_parent_.assign(node_count, false);
    per_node_.assign(node_count, GltfCount{});
    std::vector<std::pair<size_t, size_t>> stack;  // (node, next child to visit)
    for (size_t start = 0; start < node_count; ++start) {
      if (state_[start] != kNew) continue;
      open(start);
      stack.emplace_back(start, 0);
      while (!stack.empty()) {
        const size_t n = stack.back().first;
        const json& kids = children(n);
        if (stack.back().second < kids.size()) {
          const size_t c =
              index(kids[stack.back().second++], node_count, "child node", "node " + std::to_string(n) + " ");
          has_parent_[c] = true;
          if (state_[c] == kOpen) {
            refuse(source_, "glTF node " + std::to_string(n) + " has child node " + std::to_string(c) +
                                ", its own ancestor (a cycle)");
          }
          if (state_[c] == kNew) {
            open(c);
            stack.emplace_back(c, 0);
          }
          continue;
        }
        close(n, kids);
        stack.pop_back();
      }
    }
  }

  // The scenes' root nodes (assimp reads one scene; each is checked), else every parentless node.
  std::vector<std::vector<size_t>> sceneRoots() const {
    std::vector<std::vector<size_t>> scenes;
    const json& scene_list = array(*doc_, "scenes", "");
    for (size_t s = 0; s < scene_list.size(); ++s) {
      const std::string where = "scene " + std::to_string(s) + " ";
      scenes.emplace_back();
      for (const json& root : array(object(scene_list[s], where), "nodes", where)) {
        scenes.back().push_back(index(root, nodes_->size(), "node", where));
      }
    }
    if (scenes.empty()) {
      scenes.emplace_back();
      for (size_t n = 0; n < nodes_->size(); ++n) {
        if (!has_parent_[n]) scenes.back().push_back(n);
      }
    }
    return scenes;
  }

  void checkScene(const std::vector<size_t>& roots) const {
    GltfCount total;
    for (size_t root : roots) total.add(per_node_[root]);
    if (total.triangles > params_.max_triangles) {
      refuse(source_, countText(total.triangles) + " triangles (every instance of the glTF nodes) exceed " +
                          "sim.max_mesh_triangles = " + std::to_string(params_.max_triangles));
    }
    if (total.objects > kMaxSceneObjects) {
      refuse(source_, countText(total.objects) + " mesh instances (every instance of the glTF nodes) exceed the " +
                          std::to_string(kMaxSceneObjects) + " objects a scene holds");
    }
    if (total.nodes > kMaxNodeInstances) {
      refuse(source_, countText(total.nodes) + " node instances (every instance of the glTF nodes) exceed " +
                          std::to_string(kMaxNodeInstances));
    }
  }

  enum : std::uint8_t { kNew, kOpen, kDone };
  const std::string& source_;
  const MeshLoadParams& params_;
  const json* doc_ = nullptr;
  const json* nodes_ = nullptr;
  const json* meshes_ = nullptr;
  const json* accessors_ = nullptr;
  std::vector<GltfCount> per_mesh_, per_node_;
  std::vector<std::uint8_t> state_;
  std::vector<bool> has_parent_;
};

}  // namespace

// `text`: a .gltf file or a GLB's JSON chunk.
void checkGltfNodes(std::string text, const std::string& source, const MeshLoadParams& params) {
  // A GLB pads its JSON chunk with spaces (some writers with NULs).
  while (!text.empty() && (text.back() == '\0' || std::isspace(static_cast<unsigned char>(text.back())))) {
    text.pop_back();
  }
  requireJsonNesting(text, source);
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    refuse(source, "the glTF JSON does not parse: " + shortPrefix(e.what(), 200));
  }
  try {
    GltfWalk(doc, source, params).check();
  } catch (const nlohmann::json::exception& e) {
    refuse(source, "malformed glTF JSON: " + shortPrefix(e.what(), 200));
  }
}

}  // namespace aonav::sim::internal
