// SPDX-License-Identifier: Apache-2.0
// PLY: the header's element counts and the whole body are checked before assimp reads it
// (assimp 5.2 reads past the end of a truncated binary PLY and trusts every count and index).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
#include <sstream>
#include <tuple>
#include <vector>

#include "aonav/common/text.hpp"
#include "mesh_checks.hpp"

namespace aonav::sim::internal {
namespace {

struct PlyProperty {
  std::string name;
  bool is_list = false;
  int count_type = 0;  // byte size of the list count (lists only)
  int type = 0;        // byte size of the scalar or of each list item
  bool count_signed = false, type_signed = false, type_float = false;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

bool plyType(const std::string& name, int& size, bool& is_signed, bool& is_float) {
  static const std::map<std::string, std::tuple<int, bool, bool>> kTypes = {
      {"char", {1, true, false}},    {"int8", {1, true, false}},    {"uchar", {1, false, false}},
      {"uint8", {1, false, false}},  {"short", {2, true, false}},   {"int16", {2, true, false}},
      {"ushort", {2, false, false}}, {"uint16", {2, false, false}}, {"int", {4, true, false}},
      {"int32", {4, true, false}},   {"uint", {4, false, false}},   {"uint32", {4, false, false}},
      {"float", {4, true, true}},    {"float32", {4, true, true}},  {"double", {8, true, true}},
      {"float64", {8, true, true}}};
  const auto it = kTypes.find(name);
  if (it == kTypes.end()) return false;
  std::tie(size, is_signed, is_float) = it->second;
  return true;
}

class PlyChecker {
 public:
  PlyChecker(const std::string& bytes, const std::string& source, const MeshLoadParams& params)
      : bytes_(bytes), source_(source), params_(params) {}

  void check() {
    parseHeader();
    checkClaimedCounts();
    checkFaceElements();
    if (format_ == "ascii") {
      AsciiData data(*this);
      walk(data);
    } else {
      BinaryData data(*this);
      walk(data);
    }
    requireAtMost(triangles_, params_.max_triangles, "triangles", "sim.max_mesh_triangles", source_);
  }

 private:
  void parseHeader() {
    size_t at = 0;
    bool first = true;
    while (true) {
      const size_t end = bytes_.find('\n', at);
      if (end == std::string::npos || end > kMaxHeaderBytes) refuse(source_, "PLY header without end_header");
      std::string line = bytes_.substr(at, end - at);
      // The header is text: assimp ends a word at NUL and other control bytes where this check
      // would not (a property named "\0...y" crashed assimp's post-processing), so both readers
      // must see the same words.
      for (size_t i = 0; i < line.size(); ++i) {
        const auto c = static_cast<unsigned char>(line[i]);
        if (isControlByte(c, i + 1 == line.size() ? "\t\r" : "\t")) {
          refuse(source_, "the PLY header is text, but byte " + std::to_string(at + i) + " is the control byte " +
                              hexByte(c));
        }
      }
      at = end + 1;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      std::istringstream words(line);
      std::string keyword;
      words >> keyword;
      if (first) {
        if (keyword != "ply") refuse(source_, "not a PLY file (first line \"" + shortPrefix(line) + "\")");
        first = false;
        continue;
      }
      if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
      if (keyword == "end_header") break;
      if (keyword == "format") {
        std::string version;
        words >> format_ >> version;
        if (format_ != "ascii" && format_ != "binary_little_endian" && format_ != "binary_big_endian") {
          refuse(source_, "PLY format \"" + shortPrefix(format_) + "\" (expected ascii or binary_*_endian)");
        }
      } else if (keyword == "element") {
        PlyElement element;
        std::string count;
        words >> element.name >> count;
        const std::optional<std::uint64_t> instances = parseCount(count);
        if (!instances) {
          refuse(source_, "PLY element " + shortPrefix(element.name) + " count \"" + shortPrefix(count) +
                              "\" is not a count");
        }
        element.count = *instances;
        elements_.push_back(element);
      } else if (keyword == "property") {
        if (elements_.empty()) refuse(source_, "PLY property before any element");
        PlyProperty property;
        std::string type;
        words >> type;
        bool ok = true;
        if (type == "list") {
          std::string count_type, item_type;
          words >> count_type >> item_type >> property.name;
          bool count_float = false;
          property.is_list = true;
          ok = plyType(count_type, property.count_type, property.count_signed, count_float) && !count_float &&
               plyType(item_type, property.type, property.type_signed, property.type_float);
        } else {
          words >> property.name;
          ok = plyType(type, property.type, property.type_signed, property.type_float);
        }
        if (!ok || property.name.empty()) refuse(source_, "PLY property \"" + shortPrefix(line) + "\" not understood");
        elements_.back().properties.push_back(property);
      } else {
        refuse(source_, "PLY header line \"" + shortPrefix(line) + "\" not understood");
      }
    }
    if (format_.empty()) refuse(source_, "PLY header without a format line");
    for (const PlyElement& element : elements_) {
      if (element.count > 0 && element.properties.empty()) {
        refuse(source_, "PLY element " + shortPrefix(element.name) + " has " + std::to_string(element.count) +
                            " instances but no properties");
      }
    }
    body_ = at;
    for (size_t e = 0; e < elements_.size(); ++e) {
      if (elements_[e].name == "vertex") vertex_count_ = elements_[e].count;
    }
  }

  // Before walking: every instance takes at least some bytes, so a header's counts cannot exceed
  // what the file holds (a 1 KB file claiming 10^9 vertices is refused here, before any allocation).
  void checkClaimedCounts() const {
    requireAtMost(vertex_count_, params_.max_vertices, "vertices (PLY header)", "sim.max_mesh_vertices", source_);
    const std::uint64_t body_bytes = bytes_.size() - body_;
    long double needed = 0;
    for (const PlyElement& element : elements_) {
      if (element.name == "face") {
        requireAtMost(element.count, params_.max_triangles, "faces (PLY header)", "sim.max_mesh_triangles", source_);
      }
      std::uint64_t min_bytes = 0;
      for (const PlyProperty& p : element.properties) {
        min_bytes += format_ == "ascii" ? 2 : static_cast<std::uint64_t>(p.is_list ? p.count_type : p.type);
      }
      needed += static_cast<long double>(element.count) * static_cast<long double>(min_bytes);
    }
    if (needed > static_cast<long double>(body_bytes)) {
      std::ostringstream why;
      why << "the PLY header's element counts (";
      for (size_t e = 0; e < elements_.size(); ++e) {
        why << (e ? ", " : "") << elements_[e].count << " " << shortPrefix(elements_[e].name);
      }
      why << ") need at least " << static_cast<double>(needed) << " bytes, the file holds " << body_bytes
          << " after its header (truncated or a false header)";
      refuse(source_, why.str());
    }
  }

  // Assimp's names for a face's vertex indices (EST_VertexIndex) and texture coordinates.
  static bool isIndexList(const PlyElement& element, const PlyProperty& p) {
    return element.name == "face" && p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index");
  }
  static bool isTexcoordList(const PlyElement& element, const PlyProperty& p) {
    return element.name == "face" && p.is_list && p.name == "texcoord";
  }
  // A tristrips element's strip: its first list, whatever its name, as assimp reads it.
  static bool isStrip(const PlyElement& element, const PlyProperty& p) {
    if (element.name != "tristrips" || !p.is_list) return false;
    for (const PlyProperty& q : element.properties) {
      if (q.is_list) return &q == &p;
    }
    return false;
  }

  void countFace(const PlyElement& element, const PlyProperty& p, std::uint64_t items) {
    if (isIndexList(element, p) || isStrip(element, p)) triangles_ += items >= 3 ? items - 2 : 0;
  }

  // Assimp 5.2 sizes its one array of faces by the first element with instances that gives faces
  // (a face element with vertex indices or texture coordinates, a tristrips element with a list)
  // and writes every later one into it unchecked: a second such element overran the heap (SIGSEGV,
  // "munmap_chunk(): invalid pointer"). A face element with texture coordinates but no vertex
  // indices made faces without vertices (SIGSEGV reading them).
  void checkFaceElements() const {
    const PlyElement* first = nullptr;
    for (const PlyElement& element : elements_) {
      bool indices = false, texcoords = false, strip = false;
      for (const PlyProperty& p : element.properties) {
        indices = indices || isIndexList(element, p);
        texcoords = texcoords || isTexcoordList(element, p);
        strip = strip || isStrip(element, p);
      }
      if (element.count == 0 || !(indices || texcoords || strip)) continue;
      if (texcoords && !indices) {
        refuse(source_, "PLY element face has a texcoord list but no vertex_indices list (assimp 5.2 crashes on it)");
      }
      if (first != nullptr) {
        refuse(source_, "PLY elements " + shortPrefix(first->name) + " and " + shortPrefix(element.name) +
                            " both give faces: assimp 5.2 writes the second into the first's array (past its "
                            "end when it is longer: a heap overrun)");
      }
      first = &element;
    }
  }

  // Assimp 5.2 makes a face of no vertices for an empty face, and for a strip that makes no triangle
  // (no run of 3 indices between its -1 restarts; a strip gives one face, its last triangle), and
  // its triangulation then aborts the process (ai_assert numOut != pMesh->mNumFaces,
  // TriangulateProcess.cpp:238). Faces of 1 or 2 vertices (points, lines) are read, and dropped by
  // the loader. A face's texcoord list of 6 to 8 values is read as the u, v of its vertex indices
  // 0 to 3: past the end of a shorter index list.
  [[noreturn]] void refuseEmptyFace(std::uint64_t instance) const {
    refuse(source_, "PLY face " + std::to_string(instance) +
                        " has 0 vertex indices (a face needs at least 1; assimp 5.2 aborts on an empty face)");
  }

  [[noreturn]] void refuseStripWithoutTriangle(std::uint64_t instance, std::uint64_t items) const {
    refuse(source_, "PLY tristrips " + std::to_string(instance) + " makes no triangle: its " + std::to_string(items) +
                        " vertex indices hold no run of 3 between -1 restarts (assimp 5.2 aborts on such a strip)");
  }

  void checkTexcoords(std::uint64_t instance, std::uint64_t corners, std::uint64_t texcoords) const {
    if (texcoords >= 6 && texcoords <= 8 && corners <= (texcoords - 1) / 2) {
      refuse(source_, "PLY face " + std::to_string(instance) + " has " + std::to_string(texcoords) +
                          " texcoord values for its " + std::to_string(corners) +
                          " vertex indices (assimp 5.2 reads one vertex index for each u, v pair)");
    }
  }

  [[noreturn]] void refuseTruncated(const PlyElement& element, std::uint64_t instance) const {
    refuse(source_, "truncated PLY: the data ends in " + shortPrefix(element.name) + " " + std::to_string(instance) +
                        " of " + std::to_string(element.count));
  }

  void checkIndex(const PlyElement& element, std::uint64_t instance, long double index) const {
    if (!(index >= 0 && index < static_cast<long double>(vertex_count_)) || index != std::floor(index)) {
      std::ostringstream why;
      why << "PLY " << shortPrefix(element.name) << " " << instance << " has vertex index "
          << static_cast<double>(index) << ", outside [0, " << vertex_count_ << ")";
      refuse(source_, why.str());
    }
  }

  // The body, element by element, instance by instance, property by property, read by `data`
  // (AsciiData or BinaryData): each list's length is a count, each face has a vertex index and each
  // names a vertex, each strip makes a triangle, and nothing follows the last element.
  template <typename Data>
  void walk(Data& data) {
    for (const PlyElement& element : elements_) {
      for (std::uint64_t i = 0; i < element.count; ++i) {
        std::uint64_t corners = 0, texcoords = 0;
        for (const PlyProperty& p : element.properties) {
          if (!p.is_list) {
            data.scalar(p, element, i);
            continue;
          }
          const std::uint64_t items = data.listLength(p, element, i);
          countFace(element, p, items);
          if (isIndexList(element, p)) {
            if (items == 0) refuseEmptyFace(i);
            corners = items;
            for (std::uint64_t k = 0; k < items; ++k) checkIndex(element, i, data.scalar(p, element, i));
          } else if (isStrip(element, p)) {
            std::uint64_t run = 0, longest = 0;
            for (std::uint64_t k = 0; k < items; ++k) {
              run = data.scalar(p, element, i) == -1 ? 0 : run + 1;
              longest = std::max(longest, run);
            }
            if (longest < 3) refuseStripWithoutTriangle(i, items);
          } else {
            if (isTexcoordList(element, p)) texcoords = items;
            data.skipItems(p, element, i, items);
          }
        }
        if (element.name == "face") checkTexcoords(i, corners, texcoords);
      }
    }
    data.end();
  }

  // ASCII: whitespace-separated tokens, one per scalar, a count then its items per list.
  class AsciiData {
   public:
    explicit AsciiData(const PlyChecker& ply) : ply_(ply), at_(ply.body_) {}
    long double scalar(const PlyProperty&, const PlyElement& element, std::uint64_t instance) {
      return next(element, instance);
    }
    std::uint64_t listLength(const PlyProperty&, const PlyElement& element, std::uint64_t instance) {
      const long double n = next(element, instance);
      if (!(n >= 0 && n <= 1e9) || n != std::floor(n)) {
        refuse(ply_.source_, "PLY " + shortPrefix(element.name) + " " + std::to_string(instance) + ": list length " +
                                 std::to_string(static_cast<double>(n)) + " is not a count");
      }
      return static_cast<std::uint64_t>(n);
    }
    void skipItems(const PlyProperty&, const PlyElement& element, std::uint64_t instance, std::uint64_t items) {
      for (std::uint64_t k = 0; k < items; ++k) next(element, instance);
    }
    void end() {
      skipSpace();
      if (at_ != bytes().size()) {
        refuse(ply_.source_, "PLY data goes on after its last element (at byte " + std::to_string(at_) + ")");
      }
    }

   private:
    const std::string& bytes() const { return ply_.bytes_; }
    void skipSpace() {
      while (at_ < bytes().size() && std::isspace(static_cast<unsigned char>(bytes()[at_]))) ++at_;
    }
    long double next(const PlyElement& element, std::uint64_t instance) {
      skipSpace();
      if (at_ >= bytes().size()) ply_.refuseTruncated(element, instance);
      const size_t start = at_;
      while (at_ < bytes().size() && !std::isspace(static_cast<unsigned char>(bytes()[at_]))) ++at_;
      const std::string token = bytes().substr(start, at_ - start);
      const std::optional<long double> value = parseLongDouble(token);
      if (!value) {
        refuse(ply_.source_, "PLY " + shortPrefix(element.name) + " " + std::to_string(instance) + ": \"" +
                                 shortPrefix(token) + "\" is not a number");
      }
      return *value;
    }

    const PlyChecker& ply_;
    size_t at_;
  };

  // Binary: each scalar in its type's bytes (little or big endian), a list's count in its count type.
  class BinaryData {
   public:
    explicit BinaryData(const PlyChecker& ply) : ply_(ply), at_(ply.body_) {}
    long double scalar(const PlyProperty& p, const PlyElement& element, std::uint64_t instance) {
      return read(p.type, p.type_signed, p.type_float, element, instance);
    }
    std::uint64_t listLength(const PlyProperty& p, const PlyElement& element, std::uint64_t instance) {
      const long double n = read(p.count_type, p.count_signed, false, element, instance);
      if (n < 0) {
        refuse(ply_.source_, "PLY " + shortPrefix(element.name) + " " + std::to_string(instance) +
                                 ": negative list length");
      }
      return static_cast<std::uint64_t>(n);
    }
    void skipItems(const PlyProperty& p, const PlyElement& element, std::uint64_t instance, std::uint64_t items) {
      if ((bytes().size() - at_) / static_cast<size_t>(p.type) < items) ply_.refuseTruncated(element, instance);
      at_ += static_cast<size_t>(items) * static_cast<size_t>(p.type);
    }
    void end() const {
      if (at_ != bytes().size()) {
        refuse(ply_.source_, std::to_string(bytes().size() - at_) + " bytes after the PLY's last element (at byte " +
                                 std::to_string(at_) + ")");
      }
    }

   private:
    const std::string& bytes() const { return ply_.bytes_; }
    long double read(int size, bool is_signed, bool is_float, const PlyElement& element, std::uint64_t instance) {
      if (bytes().size() - at_ < static_cast<size_t>(size)) ply_.refuseTruncated(element, instance);
      unsigned char raw[8];
      std::memcpy(raw, bytes().data() + at_, static_cast<size_t>(size));
      at_ += static_cast<size_t>(size);
      if (ply_.format_ == "binary_big_endian") std::reverse(raw, raw + size);
      if (is_float) {
        if (size == 4) {
          float f;
          std::memcpy(&f, raw, 4);
          return f;
        }
        double d;
        std::memcpy(&d, raw, 8);
        return d;
      }
      std::uint64_t u = 0;
      for (int b = size - 1; b >= 0; --b) u = (u << 8) | raw[b];
      if (is_signed && size < 8 && (u >> (8 * size - 1)) != 0) {
        return static_cast<long double>(static_cast<std::int64_t>(u) - (static_cast<std::int64_t>(1) << (8 * size)));
      }
      return static_cast<long double>(u);
    }

    const PlyChecker& ply_;
    size_t at_;
  };

  static constexpr size_t kMaxHeaderBytes = 1 << 20;
  const std::string& bytes_;
  const std::string& source_;
  const MeshLoadParams& params_;
  std::string format_;
  std::vector<PlyElement> elements_;
  size_t body_ = 0;
  std::uint64_t vertex_count_ = 0;
  std::uint64_t triangles_ = 0;
};

}  // namespace

void checkPly(const std::string& bytes, const std::string& source, const MeshLoadParams& params) {
  PlyChecker(bytes, source, params).check();
}

}  // namespace aonav::sim::internal
