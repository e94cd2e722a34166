// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_loader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <array>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <assimp/Exporter.hpp>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/text.hpp"
#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {

UpAxis parseUpAxis(const std::string& name) {
  if (name == "y") return UpAxis::kY;
  if (name == "z") return UpAxis::kZ;
  throwInvalid("up", name, "expected y or z");
}

void MeshLoadParams::validate() const {
  requireParam(std::isfinite(scale) && scale > 0.0 && scale <= 1000.0, "scale", scale,
               "must be in (0, 1000]");
  requireParam(max_file_bytes > 0, "sim.max_mesh_bytes", max_file_bytes, "must be positive");
  requireParam(max_vertices > 0 && max_vertices <= 0xffffffffull, "sim.max_mesh_vertices", max_vertices,
               "must be in [1, 2^32 - 1]");
  requireParam(max_triangles > 0, "sim.max_mesh_triangles", max_triangles, "must be positive");
  requireParam(max_texture_pixels > 0, "sim.max_texture_pixels", max_texture_pixels, "must be positive");
}

Eigen::Affine3d fileToWorld(const MeshLoadParams& params) {
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  if (params.up == UpAxis::kY) T.linear() = yUpToZUpRotation();
  T.linear() *= params.scale;
  return T;
}

namespace {
Rgb toRgb(float r, float g, float b) {
  auto c = [](float x) { return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255.0f)); };
  return {c(r), c(g), c(b)};
}

[[noreturn]] void refuse(const std::string& source, const std::string& why) {
  throw InvalidArgument(source + ": " + why);
}

void requireAtMost(std::uint64_t count, std::uint64_t limit, const char* what, const char* key,
                   const std::string& source) {
  if (count > limit) {
    refuse(source, std::to_string(count) + " " + what + " exceed " + key + " = " + std::to_string(limit));
  }
}

std::string lowerExtension(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// ---- PLY: the header's element counts and the whole body are checked before assimp reads it
// (assimp 5.2 reads past the end of a truncated binary PLY and trusts every count and index).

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
    if (format_ == "ascii") {
      walkAscii();
    } else {
      walkBinary();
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
        if ((c < 0x20 && c != '\t' && !(c == '\r' && i + 1 == line.size())) || c == 0x7f) {
          char hex[8];
          std::snprintf(hex, sizeof hex, "0x%02x", c);
          refuse(source_, "the PLY header is text, but byte " + std::to_string(at + i) + " is the control byte " + hex);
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
        if (count.empty() || count.size() > 19 || count.find_first_not_of("0123456789") != std::string::npos) {
          refuse(source_, "PLY element " + shortPrefix(element.name) + " count \"" + shortPrefix(count) +
                              "\" is not a count");
        }
        element.count = std::stoull(count);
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

  bool isIndexList(const PlyElement& element, const PlyProperty& p) const {
    return element.name == "face" && p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index");
  }

  void countFace(const PlyElement& element, const PlyProperty& p, std::uint64_t items) {
    if (isIndexList(element, p) || (element.name == "tristrips" && p.is_list)) {
      triangles_ += items >= 3 ? items - 2 : 0;
    }
  }

  void checkIndex(const PlyElement& element, std::uint64_t instance, long double index) const {
    if (!(index >= 0 && index < static_cast<long double>(vertex_count_)) || index != std::floor(index)) {
      std::ostringstream why;
      why << "PLY " << shortPrefix(element.name) << " " << instance << " has vertex index "
          << static_cast<double>(index) << ", outside [0, " << vertex_count_ << ")";
      refuse(source_, why.str());
    }
  }

  // ASCII: whitespace-separated tokens, one per scalar, a count then its items per list.
  void walkAscii() {
    size_t at = body_;
    auto next = [&](const PlyElement& element, std::uint64_t instance) {
      while (at < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[at]))) ++at;
      if (at >= bytes_.size()) {
        refuse(source_, "truncated PLY: the data ends in " + shortPrefix(element.name) + " " +
                            std::to_string(instance) + " of " + std::to_string(element.count));
      }
      const size_t start = at;
      while (at < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[at]))) ++at;
      const std::string token = bytes_.substr(start, at - start);
      char* stop = nullptr;
      const long double value = std::strtold(token.c_str(), &stop);
      if (token.empty() || stop != token.c_str() + token.size()) {  // a NUL inside ends c_str() early
        refuse(source_, "PLY " + shortPrefix(element.name) + " " + std::to_string(instance) + ": \"" +
                            shortPrefix(token) + "\" is not a number");
      }
      return value;
    };
    for (const PlyElement& element : elements_) {
      for (std::uint64_t i = 0; i < element.count; ++i) {
        for (const PlyProperty& p : element.properties) {
          if (!p.is_list) {
            next(element, i);
            continue;
          }
          const long double n = next(element, i);
          if (!(n >= 0 && n <= 1e9) || n != std::floor(n)) {
            refuse(source_, "PLY " + shortPrefix(element.name) + " " + std::to_string(i) + ": list length " +
                                std::to_string(static_cast<double>(n)) + " is not a count");
          }
          const auto items = static_cast<std::uint64_t>(n);
          countFace(element, p, items);
          for (std::uint64_t k = 0; k < items; ++k) {
            const long double value = next(element, i);
            if (isIndexList(element, p)) checkIndex(element, i, value);
          }
        }
      }
    }
    while (at < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[at]))) ++at;
    if (at != bytes_.size()) refuse(source_, "PLY data goes on after its last element (at byte " + std::to_string(at) + ")");
  }

  long double readBinary(size_t& at, int size, bool is_signed, bool is_float, const PlyElement& element,
                         std::uint64_t instance) const {
    if (bytes_.size() - at < static_cast<size_t>(size)) {
      refuse(source_, "truncated PLY: the data ends in " + shortPrefix(element.name) + " " + std::to_string(instance) +
                          " of " + std::to_string(element.count));
    }
    unsigned char raw[8];
    std::memcpy(raw, bytes_.data() + at, static_cast<size_t>(size));
    at += static_cast<size_t>(size);
    if (format_ == "binary_big_endian") std::reverse(raw, raw + size);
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

  void walkBinary() {
    size_t at = body_;
    for (const PlyElement& element : elements_) {
      for (std::uint64_t i = 0; i < element.count; ++i) {
        for (const PlyProperty& p : element.properties) {
          if (!p.is_list) {
            readBinary(at, p.type, p.type_signed, p.type_float, element, i);
            continue;
          }
          const long double n = readBinary(at, p.count_type, p.count_signed, false, element, i);
          if (n < 0) {
            refuse(source_, "PLY " + shortPrefix(element.name) + " " + std::to_string(i) + ": negative list length");
          }
          const auto items = static_cast<std::uint64_t>(n);
          countFace(element, p, items);
          if (!isIndexList(element, p)) {
            if ((bytes_.size() - at) / static_cast<size_t>(p.type) < items) {
              refuse(source_, "truncated PLY: the data ends in " + shortPrefix(element.name) + " " +
                                  std::to_string(i) + " of " + std::to_string(element.count));
            }
            at += static_cast<size_t>(items) * static_cast<size_t>(p.type);
            continue;
          }
          for (std::uint64_t k = 0; k < items; ++k) {
            checkIndex(element, i, readBinary(at, p.type, p.type_signed, p.type_float, element, i));
          }
        }
      }
    }
    if (at != bytes_.size()) {
      refuse(source_, std::to_string(bytes_.size() - at) + " bytes after the PLY's last element (at byte " +
                          std::to_string(at) + ")");
    }
  }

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

// ---- OFF: "OFF" (or COFF, NOFF, CNOFF), "vertices faces edges", a line per vertex (x y z, then
// optional normal/colour numbers), a line per face (n, then n vertex indices, then an optional
// colour). Assimp 5.2 silently drops a truncated face and clamps bad indices; the whole file is
// checked here first. Empty lines and # comments are skipped.
void checkOff(const std::string& bytes, const std::string& source, const MeshLoadParams& params) {
  // OFF is text. Assimp ends a line at NUL and form feed and reads other control bytes as part of a
  // word, where this check would split differently: both readers must see the same lines.
  for (size_t i = 0; i < bytes.size(); ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if ((c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      refuse(source, "OFF is a text format, but byte " + std::to_string(i) + " is the control byte " + hex);
    }
  }
  size_t at = 0;
  auto nextLine = [&](std::vector<std::string>& tokens) {
    while (at < bytes.size()) {
      size_t end = bytes.find_first_of("\r\n", at);  // assimp ends a line at either
      if (end == std::string::npos) end = bytes.size();
      std::string line = bytes.substr(at, end - at);
      at = end + 1;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream words(line);
      tokens.clear();
      for (std::string w; words >> w;) tokens.push_back(w);
      if (!tokens.empty()) return true;
    }
    return false;
  };
  auto number = [&](const std::string& token, const std::string& where) {
    char* stop = nullptr;
    const double value = std::strtod(token.c_str(), &stop);
    if (token.empty() || stop != token.c_str() + token.size()) {  // a NUL inside ends c_str() early
      refuse(source, "OFF " + where + ": \"" + shortPrefix(token) + "\" is not a number");
    }
    return value;
  };
  auto count = [&](const std::string& token, const std::string& what) {
    if (token.empty() || token.size() > 19 || token.find_first_not_of("0123456789") != std::string::npos) {
      refuse(source, "OFF header " + what + " count \"" + shortPrefix(token) + "\" is not a count");
    }
    return std::stoull(token);
  };
  std::vector<std::string> tokens;
  if (!nextLine(tokens)) refuse(source, "empty OFF file");
  static const std::vector<std::string> kMagic = {"OFF", "COFF", "NOFF", "CNOFF"};
  if (std::find(kMagic.begin(), kMagic.end(), tokens[0]) == kMagic.end()) {
    refuse(source, "not an OFF file (first word \"" + shortPrefix(tokens[0]) + "\")");
  }
  tokens.erase(tokens.begin());
  if (tokens.empty() && !nextLine(tokens)) refuse(source, "OFF header without counts");
  if (tokens.size() < 2) refuse(source, "OFF header without vertex and face counts");
  const std::uint64_t nv = count(tokens[0], "vertex"), nf = count(tokens[1], "face");
  requireAtMost(nv, params.max_vertices, "vertices (OFF header)", "sim.max_mesh_vertices", source);
  requireAtMost(nf, params.max_triangles, "faces (OFF header)", "sim.max_mesh_triangles", source);
  // Each vertex takes at least "x y z" (6 bytes with separators), each face at least "1 0" (4).
  if (6.0L * nv + 4.0L * nf > static_cast<long double>(bytes.size())) {
    refuse(source, "the OFF header's counts (" + tokens[0] + " vertices, " + tokens[1] +
                       " faces) need more bytes than the " + std::to_string(bytes.size()) +
                       " the file holds (truncated or a false header)");
  }
  for (std::uint64_t v = 0; v < nv; ++v) {
    const std::string where = "vertex " + std::to_string(v);
    if (!nextLine(tokens)) refuse(source, "truncated OFF: the file ends at " + where + " of " + std::to_string(nv));
    if (tokens.size() < 3) refuse(source, "OFF " + where + ": fewer than 3 coordinates");
    for (const std::string& t : tokens) number(t, where);
  }
  std::uint64_t triangles = 0;
  for (std::uint64_t f = 0; f < nf; ++f) {
    const std::string where = "face " + std::to_string(f);
    if (!nextLine(tokens)) refuse(source, "truncated OFF: the file ends at " + where + " of " + std::to_string(nf));
    const double n = number(tokens[0], where);
    if (!(n >= 1 && n == std::floor(n) && n + 1 <= static_cast<double>(tokens.size()))) {
      refuse(source, "OFF " + where + ": \"" + shortPrefix(tokens[0]) + "\" vertices but " +
                         std::to_string(tokens.size() - 1) + " numbers follow");
    }
    const auto corners = static_cast<size_t>(n);
    for (size_t k = 1; k <= corners; ++k) {
      const double index = number(tokens[k], where);
      if (!(index >= 0 && index < static_cast<double>(nv) && index == std::floor(index))) {
        refuse(source, "OFF " + where + " has vertex index " + shortPrefix(tokens[k]) + ", outside [0, " +
                           std::to_string(nv) + ")");
      }
    }
    for (size_t k = corners + 1; k < tokens.size(); ++k) number(tokens[k], where);  // a colour
    triangles += corners >= 3 ? corners - 2 : 0;
  }
  requireAtMost(triangles, params.max_triangles, "triangles", "sim.max_mesh_triangles", source);
  if (nextLine(tokens)) refuse(source, "OFF data goes on after its last face (\"" + shortPrefix(tokens[0]) + "\")");
}

// ---- GLB (binary glTF 2): a 12-byte header ("glTF", version 2, total length) and chunks of
// (length, type, data). Assimp 5.2 trusts the lengths: a 40-byte file claiming a 900 MB JSON chunk
// hung it. The header and each chunk header are checked against the file's real length here;
// `read(offset, n)` gives n bytes at offset (from memory or from the file, so a 300 MB scene is
// not read twice).
// Returns where the JSON chunk (chunk 0) lies: its offset and length.
template <typename ReadBytes>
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

constexpr unsigned kMaxNodeDepth = 256;  // the nesting convertScene accepts
/// TriangleMesh::addObject holds at most 65534 objects; convertScene makes one per mesh instance.
constexpr std::uint64_t kMaxSceneObjects = 65534;
/// Node instances (with or without meshes) assimp may build: each aiNode is over 1 KB, so this
/// bounds the node tree to a few hundred MB; real scenes have thousands.
constexpr std::uint64_t kMaxNodeInstances = 1u << 18;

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

void checkGltfWalk(const nlohmann::json& doc, const std::string& source, const MeshLoadParams& params) {
  using nlohmann::json;
  if (!doc.is_object()) refuse(source, "the glTF JSON is not an object");
  static const json kEmpty = json::array();
  auto array = [&](const json& parent, const char* key, const std::string& where) -> const json& {
    const auto it = parent.find(key);
    if (it == parent.end()) return kEmpty;
    if (!it->is_array()) refuse(source, "glTF " + where + "\"" + key + "\" is not an array");
    return *it;
  };
  auto index = [&](const json& value, size_t size, const std::string& what, const std::string& where) {
    if (!value.is_number_unsigned() || value.get<std::uint64_t>() >= size) {
      refuse(source, "glTF " + where + "names " + what + " " + shortPrefix(value.dump()) +
                         ", which does not exist (" + std::to_string(size) + " defined)");
    }
    return static_cast<size_t>(value.get<std::uint64_t>());
  };
  const json& nodes = array(doc, "nodes", "");
  const json& meshes = array(doc, "meshes", "");
  const json& accessors = array(doc, "accessors", "");
  auto object = [&](const json& value, const std::string& what) -> const json& {
    if (!value.is_object()) refuse(source, "glTF " + what + " is not an object");
    return value;
  };

  // Each mesh: one object per triangle primitive, its triangles from the accessor counts.
  std::vector<GltfCount> per_mesh(meshes.size());
  for (size_t m = 0; m < meshes.size(); ++m) {
    const std::string where = "mesh " + std::to_string(m);
    const json& primitives = array(object(meshes[m], where), "primitives", where + " ");
    for (size_t p = 0; p < primitives.size(); ++p) {
      const std::string at = where + " primitive " + std::to_string(p);
      const json& primitive = object(primitives[p], at);
      std::uint64_t mode = 4;  // triangles
      if (const auto it = primitive.find("mode"); it != primitive.end()) {
        if (!it->is_number_unsigned()) refuse(source, "glTF " + at + " has mode " + shortPrefix(it->dump()));
        mode = it->get<std::uint64_t>();
      }
      if (mode < 4) continue;  // points and lines: assimp drops them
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
        const json& a = object(accessors[index(*accessor, accessors.size(), "accessor", at + " ")], "accessor");
        const auto it = a.find("count");
        if (it != a.end()) {
          if (!it->is_number_unsigned()) {
            refuse(source, "glTF accessor of " + at + " has count " + shortPrefix(it->dump()));
          }
          count = it->get<std::uint64_t>();
        }
      }
      per_mesh[m].objects = addSaturating(per_mesh[m].objects, 1);
      per_mesh[m].triangles = addSaturating(per_mesh[m].triangles, mode == 4 ? count / 3 : count >= 3 ? count - 2 : 0);
    }
  }

  // Each node, children first (an explicit stack: a chain of 100 000 nodes must not recurse).
  enum : std::uint8_t { kNew, kOpen, kDone };
  std::vector<std::uint8_t> state(nodes.size(), kNew);
  std::vector<bool> has_parent(nodes.size(), false);
  std::vector<GltfCount> per_node(nodes.size());
  auto children = [&](size_t n) -> const json& {
    return array(object(nodes[n], "node " + std::to_string(n)), "children", "node " + std::to_string(n) + " ");
  };
  auto open = [&](size_t n) {
    const std::string where = "node " + std::to_string(n) + " ";
    const json& node = object(nodes[n], where);
    GltfCount& count = per_node[n];
    count.nodes = 1;
    if (const auto it = node.find("mesh"); it != node.end()) {
      const GltfCount& mesh = per_mesh[index(*it, meshes.size(), "mesh", where)];
      count.objects = mesh.objects;
      count.triangles = mesh.triangles;
    }
    state[n] = kOpen;
  };
  std::vector<std::pair<size_t, size_t>> stack;  // (node, next child to visit)
  for (size_t start = 0; start < nodes.size(); ++start) {
    if (state[start] != kNew) continue;
    open(start);
    stack.emplace_back(start, 0);
    while (!stack.empty()) {
      const size_t n = stack.back().first;
      const json& kids = children(n);
      if (stack.back().second < kids.size()) {
        const size_t c =
            index(kids[stack.back().second++], nodes.size(), "child node", "node " + std::to_string(n) + " ");
        has_parent[c] = true;
        if (state[c] == kOpen) {
          refuse(source, "glTF node " + std::to_string(n) + " has child node " + std::to_string(c) +
                             ", its own ancestor (a cycle)");
        }
        if (state[c] == kNew) {
          open(c);
          stack.emplace_back(c, 0);
        }
        continue;
      }
      for (const json& kid : kids) {  // every reference counts, a child listed twice twice
        const GltfCount& child = per_node[kid.get<std::uint64_t>()];
        per_node[n].add(child);
        per_node[n].height = std::max(per_node[n].height, child.height + 1);
      }
      if (per_node[n].height > kMaxNodeDepth) {
        refuse(source, "glTF nodes nest deeper than " + std::to_string(kMaxNodeDepth) + " (below node " +
                           std::to_string(n) + ")");
      }
      state[n] = kDone;
      stack.pop_back();
    }
  }

  // The scenes' root nodes (assimp reads one scene; each is checked), else every parentless node.
  std::vector<std::vector<size_t>> scenes;
  const json& scene_list = array(doc, "scenes", "");
  for (size_t s = 0; s < scene_list.size(); ++s) {
    const std::string where = "scene " + std::to_string(s) + " ";
    scenes.emplace_back();
    for (const json& root : array(object(scene_list[s], where), "nodes", where)) {
      scenes.back().push_back(index(root, nodes.size(), "node", where));
    }
  }
  if (scenes.empty()) {
    scenes.emplace_back();
    for (size_t n = 0; n < nodes.size(); ++n) {
      if (!has_parent[n]) scenes.back().push_back(n);
    }
  }
  for (const std::vector<size_t>& roots : scenes) {
    GltfCount total;
    for (size_t root : roots) total.add(per_node[root]);
    if (total.triangles > params.max_triangles) {
      refuse(source, countText(total.triangles) + " triangles (every instance of the glTF nodes) exceed " +
                         "sim.max_mesh_triangles = " + std::to_string(params.max_triangles));
    }
    if (total.objects > kMaxSceneObjects) {
      refuse(source, countText(total.objects) + " mesh instances (every instance of the glTF nodes) exceed the " +
                         std::to_string(kMaxSceneObjects) + " objects a scene holds");
    }
    if (total.nodes > kMaxNodeInstances) {
      refuse(source, countText(total.nodes) + " node instances (every instance of the glTF nodes) exceed " +
                         std::to_string(kMaxNodeInstances));
    }
  }
}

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
    checkGltfWalk(doc, source, params);
  } catch (const nlohmann::json::exception& e) {
    refuse(source, "malformed glTF JSON: " + shortPrefix(e.what(), 200));
  }
}

// OBJ is text without counts: every index of a face, line or point element ("f", "l", "p"; each
// corner "v", "v/vt", "v//vn" or "v/vt/vn") must name a vertex, texture coordinate or normal the
// file defines ("v", "vt", "vn" lines; 1-based, or negative: relative to those defined so far).
// Assimp 5.2 throws on a bad index after allocating the mesh of a group and leaks it (found by the
// mesh fuzzer); refused here first, naming the line. Lines end at CR, LF, NUL or form feed, as
// assimp's OBJ parser ends them.
void checkObj(const std::string& bytes, const std::string& source) {
  struct Corner {
    size_t line;
    long long index;
    int kind;  // 0 v, 1 vt, 2 vn
  };
  std::array<size_t, 3> defined{0, 0, 0};
  std::vector<Corner> positive;  // checked against the totals at the end
  static const char* const kKinds[] = {"vertex", "texture coordinate", "normal"};
  size_t at = 0, line = 0;
  while (at < bytes.size()) {
    size_t end = bytes.find_first_of(std::string("\r\n\f\0", 4), at);
    if (end == std::string::npos) end = bytes.size();
    const std::string text = bytes.substr(at, end - at);
    at = end + 1;
    ++line;
    std::istringstream words(text);
    std::string head;
    if (!(words >> head)) continue;
    if (head == "v" || head == "vt" || head == "vn") {
      ++defined[head == "v" ? 0 : head == "vt" ? 1 : 2];
      continue;
    }
    // Assimp takes any line whose first character is f, l or p for an element: a keyword that runs
    // on into other bytes ("f\xff") is refused rather than guessed at.
    if (head[0] == 'f' || head[0] == 'l' || head[0] == 'p') {
      if (head.size() > 1) {
        refuse(source, "OBJ line " + std::to_string(line) + ": \"" + shortPrefix(head, 20) +
                           "\" is not an f, l or p statement (the keyword must be followed by a space)");
      }
    } else {
      continue;
    }
    for (std::string corner; words >> corner;) {
      size_t from = 0;
      for (int kind = 0; kind < 3 && from <= corner.size(); ++kind) {
        const size_t slash = std::min(corner.find('/', from), corner.size());
        const std::string part = corner.substr(from, slash - from);
        from = slash + 1;
        if (part.empty() && kind > 0) continue;  // "v//vn", "v/vt"
        char* stop = nullptr;
        const long long index = std::strtoll(part.c_str(), &stop, 10);
        const bool integer = !part.empty() && stop == part.c_str() + part.size();
        if (!integer || index == 0 || (index < 0 && static_cast<unsigned long long>(-index) > defined[kind])) {
          refuse(source, "OBJ line " + std::to_string(line) + ": " + kKinds[kind] + " index \"" + shortPrefix(part, 20) +
                             "\" names no " + kKinds[kind] + " defined before it");
        }
        if (index > 0) positive.push_back({line, index, kind});
        if (slash == corner.size()) break;
      }
    }
  }
  for (const Corner& c : positive) {
    if (static_cast<unsigned long long>(c.index) > defined[c.kind]) {
      refuse(source, "OBJ line " + std::to_string(c.line) + ": " + kKinds[c.kind] + " index " + std::to_string(c.index) +
                         " is past the file's " + std::to_string(defined[c.kind]) + " " + kKinds[c.kind] + "(s)");
    }
  }
}

void precheck(const std::string& bytes, const std::string& extension, const std::string& source,
              const MeshLoadParams& params) {
  requireAtMost(bytes.size(), params.max_file_bytes, "bytes", "sim.max_mesh_bytes", source);
  if (extension == ".ply") PlyChecker(bytes, source, params).check();
  if (extension == ".off") checkOff(bytes, source, params);
  if (extension == ".glb") {
    const auto [json_at, json_length] =
        checkGlb(bytes.size(), [&bytes](std::uint64_t at, size_t n) { return bytes.substr(at, n); }, source);
    checkGltfNodes(bytes.substr(json_at, json_length), source, params);
  }
  if (extension == ".gltf") checkGltfNodes(bytes, source, params);
  if (extension == ".obj") checkObj(bytes, source);
}

// ---- Textures. Assimp names a material's texture by path: "*N" for the scene's N-th embedded
// texture (a GLB's buffer views, data URIs), else a file relative to the scene file (or an embedded
// texture of that name). Images are decoded with OpenCV once each, within max_texture_pixels.

// The size a PNG (IHDR) or JPEG (first frame header) states, read before decoding: OpenCV 4.6 has no
// header-only read, and the pixel budget must hold before a decoder allocates. False for any other bytes.
bool imageHeaderSize(const unsigned char* b, size_t size, std::uint64_t& width, std::uint64_t& height) {
  auto be16 = [b](size_t at) { return static_cast<std::uint64_t>(b[at]) << 8 | b[at + 1]; };
  auto be32 = [&](size_t at) { return be16(at) << 16 | be16(at + 2); };
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size >= 24 && std::memcmp(b, kPng, 8) == 0 && std::memcmp(b + 12, "IHDR", 4) == 0) {
    width = be32(16);
    height = be32(20);
    return true;
  }
  if (size < 4 || b[0] != 0xFF || b[1] != 0xD8) return false;
  size_t at = 2;
  while (at + 4 <= size) {
    if (b[at] != 0xFF) return false;
    const unsigned marker = b[at + 1];
    if (marker == 0xFF) {  // a fill byte
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // markers without a length
      at += 2;
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA) return false;  // the image or its data begins before a frame header
    const std::uint64_t length = be16(at + 2);
    if (length < 2) return false;
    const bool frame = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame) {
      if (length < 7 || at + 9 > size) return false;
      height = be16(at + 5);
      width = be16(at + 7);
      return true;
    }
    at += 2 + static_cast<size_t>(length);
  }
  return false;
}

class TextureReader {
 public:
  // `directory`: where texture files are looked up (the scene file's folder); none from memory.
  TextureReader(const aiScene& scene, std::optional<std::filesystem::path> directory, const std::string& source,
                const MeshLoadParams& params)
      : scene_(scene), directory_(std::move(directory)), source_(source), params_(params) {}

  struct Binding {
    std::int32_t material = -1;  // index into TriangleMesh::materials, -1 for none
    unsigned uv_channel = 0;
  };

  // The textured material of assimp material `index` (added to `mesh` on first use), or none when it has
  // no texture or its texture cannot be read (a warning).
  Binding material(unsigned index, TriangleMesh& mesh) {
    const auto known = bindings_.find(index);
    if (known != bindings_.end()) return known->second;
    Binding binding;
    const aiMaterial* mat = scene_.mMaterials[index];
    aiString path;
    aiTextureType type = aiTextureType_NONE;
    for (const aiTextureType t : {aiTextureType_BASE_COLOR, aiTextureType_DIFFUSE}) {
      if (mat->GetTextureCount(t) > 0 && mat->GetTexture(t, 0, &path) == AI_SUCCESS && path.length > 0) {
        type = t;
        break;
      }
    }
    if (type != aiTextureType_NONE) {
      aiString name;
      const std::string material_name = mat->Get(AI_MATKEY_NAME, name) == AI_SUCCESS ? name.C_Str() : "";
      const std::string what = "texture \"" + shortPrefix(path.C_Str()) + "\" of material " + std::to_string(index) +
                               (material_name.empty() ? "" : " (\"" + shortPrefix(material_name) + "\")");
      if (auto texture = read(path.C_Str(), what)) {
        TexturedMaterial textured;
        textured.texture = std::move(texture);
        aiColor4D colour;
        if (aiGetMaterialColor(mat, AI_MATKEY_BASE_COLOR, &colour) == AI_SUCCESS ||
            aiGetMaterialColor(mat, AI_MATKEY_COLOR_DIFFUSE, &colour) == AI_SUCCESS) {
          const float rgb[3] = {colour.r, colour.g, colour.b};
          for (size_t c = 0; c < 3; ++c) {
            textured.factor[c] = std::isfinite(rgb[c]) ? std::clamp(rgb[c], 0.0f, 1.0f) : 1.0f;
          }
        }
        int channel = 0;
        if (mat->Get(AI_MATKEY_UVWSRC(type, 0), channel) == AI_SUCCESS && channel >= 0 &&
            channel < AI_MAX_NUMBER_OF_TEXTURECOORDS) {
          binding.uv_channel = static_cast<unsigned>(channel);
        }
        binding.material = static_cast<std::int32_t>(mesh.materials.size());
        mesh.materials.push_back(std::move(textured));
      }
    }
    bindings_[index] = binding;
    return binding;
  }

  void warn(const std::string& message) const {
    const std::string text = source_ + ": " + message;
    if (params_.warn) {
      params_.warn(text);
    } else {
      std::cerr << "aonav: warning: " << text << "\n";
    }
  }

 private:
  // The decoded texture a path names, once per path; null when it cannot be read (warned once).
  std::shared_ptr<const Texture> read(const std::string& path, const std::string& what) {
    std::string key;
    const aiTexture* embedded = nullptr;
    int embedded_index = -1;
    if (path[0] == '*') {
      // Assimp's own lookup reads the index with atoi: parsed strictly here instead.
      const std::string digits = path.substr(1);
      if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos ||
          std::stoul(digits) >= scene_.mNumTextures) {
        warn(what + " names an embedded texture that does not exist (" + std::to_string(scene_.mNumTextures) +
             " embedded): the material's colour is used");
        return nullptr;
      }
      embedded_index = static_cast<int>(std::stoul(digits));
      embedded = scene_.mTextures[embedded_index];
    } else {
      std::tie(embedded, embedded_index) = scene_.GetEmbeddedTextureAndIndex(path.c_str());
    }
    std::filesystem::path file;
    if (embedded == nullptr) {
      if (!directory_) {
        warn(what + " is a separate file, not read when a scene is loaded from memory: the material's colour is used");
        return nullptr;
      }
      std::string relative = path;
      std::replace(relative.begin(), relative.end(), '\\', '/');  // MTL files written on Windows
      file = *directory_ / relative;
      key = "file " + file.lexically_normal().string();
    } else {
      key = "embedded " + std::to_string(embedded_index);
    }
    const auto cached = cache_.find(key);
    if (cached != cache_.end()) return cached->second;
    std::shared_ptr<const Texture> texture;
    if (embedded != nullptr) {
      texture = fromEmbedded(*embedded, what);
    } else {
      std::error_code error;
      if (!std::filesystem::is_regular_file(file, error)) {
        warn(what + ": no such file " + file.string() + ": the material's colour is used");
      } else {
        const std::string bytes = readTextFile(file.string(), params_.max_file_bytes, "sim.max_mesh_bytes");
        texture = decode(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(),
                         what + " (" + file.string() + ")");
      }
    }
    cache_[key] = texture;
    return texture;
  }

  void spend(std::uint64_t width, std::uint64_t height, const std::string& what) {
    const long double pixels = static_cast<long double>(width) * static_cast<long double>(height);
    if (static_cast<long double>(pixels_) + pixels > static_cast<long double>(params_.max_texture_pixels)) {
      refuse(source_, what + " is " + std::to_string(width) + " x " + std::to_string(height) +
                          " texels: with the scene's other textures (" + std::to_string(pixels_) +
                          " texels) they exceed sim.max_texture_pixels = " +
                          std::to_string(params_.max_texture_pixels));
    }
    pixels_ += width * height;
  }

  std::shared_ptr<const Texture> fromEmbedded(const aiTexture& embedded, const std::string& what) {
    if (embedded.pcData == nullptr) {
      warn(what + ": the embedded image holds no data: the material's colour is used");
      return nullptr;
    }
    if (embedded.mHeight == 0) {  // compressed (PNG, JPEG, ...): mWidth bytes
      return decode(reinterpret_cast<const unsigned char*>(embedded.pcData), embedded.mWidth, what);
    }
    if (embedded.mWidth == 0 || embedded.mWidth > (1u << 30) || embedded.mHeight > (1u << 30)) {
      warn(what + ": the embedded image is " + std::to_string(embedded.mWidth) + " x " +
           std::to_string(embedded.mHeight) + " texels: the material's colour is used");
      return nullptr;
    }
    spend(embedded.mWidth, embedded.mHeight, what);
    auto texture = std::make_shared<Texture>();
    texture->width = static_cast<int>(embedded.mWidth);
    texture->height = static_cast<int>(embedded.mHeight);
    const size_t texels = static_cast<size_t>(embedded.mWidth) * embedded.mHeight;
    texture->rgb.resize(3 * texels);
    for (size_t i = 0; i < texels; ++i) {
      const aiTexel& t = embedded.pcData[i];
      texture->rgb[3 * i] = t.r;
      texture->rgb[3 * i + 1] = t.g;
      texture->rgb[3 * i + 2] = t.b;
    }
    return texture;
  }

  std::shared_ptr<const Texture> decode(const unsigned char* bytes, size_t size, const std::string& what) {
    std::uint64_t width = 0, height = 0;
    if (!imageHeaderSize(bytes, size, width, height)) {
      warn(what + " is not a PNG or JPEG image: the material's colour is used");
      return nullptr;
    }
    if (width == 0 || height == 0 || width > (1u << 30) || height > (1u << 30)) {
      warn(what + ": its header says " + std::to_string(width) + " x " + std::to_string(height) +
           " texels: the material's colour is used");
      return nullptr;
    }
    spend(width, height, what);
    cv::Mat image;
    try {
      const cv::Mat buffer(1, static_cast<int>(std::min<size_t>(size, std::numeric_limits<int>::max())), CV_8U,
                           const_cast<unsigned char*>(bytes));  // imdecode only reads it
      image = cv::imdecode(buffer, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
    } catch (const cv::Exception&) {
      image.release();
    }
    if (image.empty() || image.type() != CV_8UC3 || static_cast<std::uint64_t>(image.cols) != width ||
        static_cast<std::uint64_t>(image.rows) != height) {
      pixels_ -= width * height;  // not kept
      warn(what + " does not decode as a " + std::to_string(width) + " x " + std::to_string(height) +
           " image: the material's colour is used");
      return nullptr;
    }
    auto texture = std::make_shared<Texture>();
    texture->width = image.cols;
    texture->height = image.rows;
    texture->rgb.resize(3 * static_cast<size_t>(image.cols) * static_cast<size_t>(image.rows));
    for (int y = 0; y < image.rows; ++y) {
      const auto* row = image.ptr<cv::Vec3b>(y);
      std::uint8_t* out = texture->rgb.data() + 3 * static_cast<size_t>(y) * static_cast<size_t>(image.cols);
      for (int x = 0; x < image.cols; ++x) {  // OpenCV's BGR to RGB
        out[3 * x] = row[x][2];
        out[3 * x + 1] = row[x][1];
        out[3 * x + 2] = row[x][0];
      }
    }
    return texture;
  }

  const aiScene& scene_;
  const std::optional<std::filesystem::path> directory_;
  const std::string& source_;
  const MeshLoadParams& params_;
  std::map<unsigned, Binding> bindings_;
  std::map<std::string, std::shared_ptr<const Texture>> cache_;
  std::uint64_t pixels_ = 0;
};

// ---- After assimp: limits, indices, finite coordinates in W and a sane extent, before Embree and
// Recast see the mesh.
TriangleMesh convertScene(const aiScene* scene, const std::string& source, const MeshLoadParams& params,
                          const std::optional<std::filesystem::path>& directory) {
  const Eigen::Affine3d T = fileToWorld(params);
  TriangleMesh mesh;
  TextureReader textures(*scene, directory, source, params);
  std::set<unsigned> warned_without_uvs;
  std::uint64_t vertex_total = 0, triangle_total = 0;
  std::function<void(const aiNode*, const aiMatrix4x4&, unsigned)> visit = [&](const aiNode* node,
                                                                               const aiMatrix4x4& parent,
                                                                               unsigned depth) {
    if (depth > kMaxNodeDepth) refuse(source, "scene nodes nest deeper than " + std::to_string(kMaxNodeDepth));
    const aiMatrix4x4 local = parent * node->mTransformation;
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) M(r, c) = local[static_cast<unsigned>(r)][static_cast<unsigned>(c)];
    }
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      if (node->mMeshes[m] >= scene->mNumMeshes) refuse(source, "a scene node names a mesh that does not exist");
      const aiMesh* am = scene->mMeshes[node->mMeshes[m]];
      if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
      // Instanced meshes are copied per node: the totals count every copy.
      vertex_total += am->mNumVertices;
      triangle_total += am->mNumFaces;
      requireAtMost(vertex_total, params.max_vertices, "vertices", "sim.max_mesh_vertices", source);
      requireAtMost(triangle_total, params.max_triangles, "triangles", "sim.max_mesh_triangles", source);
      Rgb diffuse{200, 200, 200};
      std::string material_name;
      if (am->mMaterialIndex < scene->mNumMaterials) {
        const aiMaterial* mat = scene->mMaterials[am->mMaterialIndex];
        aiColor4D colour;
        if (aiGetMaterialColor(mat, AI_MATKEY_COLOR_DIFFUSE, &colour) == AI_SUCCESS) {
          diffuse = toRgb(colour.r, colour.g, colour.b);
        }
        aiString name;
        if (mat->Get(AI_MATKEY_NAME, name) == AI_SUCCESS) material_name = name.C_Str();
      }
      TextureReader::Binding binding;
      if (am->mMaterialIndex < scene->mNumMaterials) binding = textures.material(am->mMaterialIndex, mesh);
      if (binding.material >= 0 && !am->HasTextureCoords(binding.uv_channel)) {
        if (warned_without_uvs.insert(node->mMeshes[m]).second) {
          textures.warn("mesh " + std::to_string(node->mMeshes[m]) +
                        " has a textured material but no texture coordinates: its colours are used");
        }
        binding.material = -1;
      }
      SceneObject object;
      object.category = node->mName.length > 0 ? node->mName.C_Str() : material_name;
      if (object.category.empty()) object.category = "mesh " + std::to_string(node->mMeshes[m]);
      object.rgb = diffuse;
      const std::uint16_t id = mesh.addObject(object);
      const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
      for (unsigned v = 0; v < am->mNumVertices; ++v) {
        const aiVector3D& p = am->mVertices[v];
        const Eigen::Vector4d local_p = M * Eigen::Vector4d(p.x, p.y, p.z, 1.0);
        const Eigen::Vector3d w = T * local_p.head<3>();
        if (!w.allFinite() || w.cwiseAbs().maxCoeff() > kMaxSceneCoordinate) {
          std::ostringstream why;
          why << "vertex " << v << " of mesh " << node->mMeshes[m] << " is at (" << w.x() << ", " << w.y() << ", "
              << w.z() << ") m in W: not finite or farther than " << kMaxSceneCoordinate
              << " m from the origin (check --scale / sim.scale)";
          refuse(source, why.str());
        }
        mesh.vertices.push_back(w.cast<float>());
        mesh.objects[id - 1].bounds.extend(w);
        if (am->HasVertexColors(0)) {
          const aiColor4D& c = am->mColors[0][v];
          mesh.colors.push_back(toRgb(c.r, c.g, c.b));
        } else {
          mesh.colors.push_back(diffuse);
        }
        // Assimp's v grows up the image (OpenGL); Texture::sample's grows down it.
        if (binding.material >= 0) {
          const aiVector3D& uv = am->mTextureCoords[binding.uv_channel][v];
          mesh.uvs.emplace_back(uv.x, 1.0f - uv.y);
        } else {
          mesh.uvs.emplace_back(0.0f, 0.0f);
        }
      }
      // A mirroring node transform flips the winding; keep faces counter-clockwise from outside.
      const bool flip = M.topLeftCorner<3, 3>().determinant() * T.linear().determinant() < 0;
      for (unsigned f = 0; f < am->mNumFaces; ++f) {
        const aiFace& face = am->mFaces[f];
        if (face.mNumIndices != 3) continue;
        for (unsigned k = 0; k < 3; ++k) {
          if (face.mIndices[k] >= am->mNumVertices) {
            refuse(source, "face " + std::to_string(f) + " of mesh " + std::to_string(node->mMeshes[m]) +
                               " has vertex index " + std::to_string(face.mIndices[k]) + ", outside [0, " +
                               std::to_string(am->mNumVertices) + ")");
          }
        }
        std::array<std::uint32_t, 3> t{base + face.mIndices[0], base + face.mIndices[1],
                                       base + face.mIndices[2]};
        if (flip) std::swap(t[1], t[2]);
        mesh.triangles.push_back(t);
        mesh.triangle_object.push_back(id);
        mesh.triangle_material.push_back(binding.material);
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], local, depth + 1);
  };
  visit(scene->mRootNode, aiMatrix4x4(), 0);
  if (mesh.materials.empty() || std::all_of(mesh.triangle_material.begin(), mesh.triangle_material.end(),
                                            [](std::int32_t material) { return material < 0; })) {
    std::vector<Eigen::Vector2f>().swap(mesh.uvs);  // nothing textured: no coordinates kept
    std::vector<std::int32_t>().swap(mesh.triangle_material);
    mesh.materials.clear();
  }
  if (mesh.triangles.empty()) refuse(source, "the scene holds no triangles");
  const Eigen::Vector3d size = mesh.bounds().sizes();
  if (!(size.maxCoeff() >= kMinSceneExtent)) {
    std::ostringstream why;
    why << "the scene is " << size.x() << " x " << size.y() << " x " << size.z() << " m in W, smaller than "
        << kMinSceneExtent << " m on every side (check --scale / sim.scale)";
    refuse(source, why.str());
  }
  mesh.validate(source);
  return mesh;
}

std::filesystem::path directoryOf(const std::string& filename) {
  const std::filesystem::path parent = std::filesystem::path(filename).parent_path();
  return parent.empty() ? std::filesystem::path(".") : parent;
}

constexpr unsigned kImportFlags =
    aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType | aiProcess_DropNormals;

void configure(Assimp::Importer& importer) {
  // Assimp 5.2 keeps COLLADA geometry in the file's own frame by default (checked on OMPL's
  // Z_UP Home_env.dae against its Home.cfg bounds); `params.up` then decides.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
}

TriangleMesh importFromMemory(const std::string& bytes, const std::string& extension, const std::string& source,
                              const MeshLoadParams& params, const std::optional<std::filesystem::path>& directory) {
  precheck(bytes, extension, source, params);
  Assimp::Importer importer;
  configure(importer);
  const std::string hint = extension.empty() ? std::string() : extension.substr(1);
  // A PLY indexes its vertices itself; assimp 5.2's joining of identical vertices also merges vertices
  // that differ only in colour (measured), bleeding one face's colour into its neighbour at a seam.
  const unsigned flags = extension == ".ply" ? kImportFlags & ~aiProcess_JoinIdenticalVertices : kImportFlags;
  const aiScene* scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, hint.c_str());
  if (scene == nullptr || scene->mRootNode == nullptr) {
    refuse(source, std::string("cannot read scene: ") + importer.GetErrorString());
  }
  return convertScene(scene, source, params, directory);
}
}  // namespace

TriangleMesh loadMeshFromMemory(const std::string& bytes, const std::string& extension, const std::string& source,
                                const MeshLoadParams& params) {
  params.validate();
  return importFromMemory(bytes, lowerExtension("x" + extension), source, params, std::nullopt);
}

TriangleMesh loadMesh(const std::string& filename, const MeshLoadParams& params) {
  params.validate();
  if (!std::filesystem::is_regular_file(filename)) {
    throw InvalidArgument(filename + ": no such scene file");
  }
  std::error_code error;
  const std::uint64_t bytes = std::filesystem::file_size(filename, error);
  if (error) refuse(filename, "cannot read its size: " + error.message());
  requireAtMost(bytes, params.max_file_bytes, "bytes", "sim.max_mesh_bytes", filename);
  const std::string extension = lowerExtension(filename);
  // Self-contained formats whose headers state counts are read once and checked in memory; the
  // others go to assimp by name, which resolves their companion files (.mtl, .bin, textures).
  if (extension == ".ply" || extension == ".off") {
    return importFromMemory(readTextFile(filename, params.max_file_bytes, "sim.max_mesh_bytes"), extension, filename,
                            params, directoryOf(filename));
  }
  if (extension == ".glb") {
    std::ifstream in(filename, std::ios::binary);
    const auto read = [&in, &filename](std::uint64_t at, size_t n) {
      std::string chunk(n, '\0');
      in.seekg(static_cast<std::streamoff>(at));
      in.read(chunk.data(), static_cast<std::streamsize>(n));
      if (static_cast<size_t>(in.gcount()) != n) refuse(filename, "cannot read the GLB headers");
      return chunk;
    };
    const auto [at, length] = checkGlb(bytes, read, filename);
    checkGltfNodes(read(at, static_cast<size_t>(length)), filename, params);
  }
  if (extension == ".gltf") {
    checkGltfNodes(readTextFile(filename, params.max_file_bytes, "sim.max_mesh_bytes"), filename, params);
  }
  if (extension == ".obj") checkObj(readTextFile(filename, params.max_file_bytes, "sim.max_mesh_bytes"), filename);
  Assimp::Importer importer;
  configure(importer);
  const aiScene* scene = importer.ReadFile(filename, kImportFlags);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw InvalidArgument(filename + ": cannot read scene: " + importer.GetErrorString());
  }
  return convertScene(scene, filename, params, directoryOf(filename));
}

namespace {

// An assimp file system that keeps what an exporter writes in memory, by file name.
class MemoryStream : public Assimp::IOStream {
 public:
  explicit MemoryStream(std::string& bytes) : bytes_(bytes) {}
  size_t Read(void*, size_t, size_t) override { return 0; }
  size_t Write(const void* data, size_t size, size_t count) override {
    const size_t n = size * count;
    if (position_ + n > bytes_.size()) bytes_.resize(position_ + n);
    bytes_.replace(position_, n, static_cast<const char*>(data), n);
    position_ += n;
    return count;
  }
  aiReturn Seek(size_t offset, aiOrigin origin) override {
    size_t target = offset;
    if (origin == aiOrigin_CUR) target = position_ + offset;
    if (origin == aiOrigin_END) target = bytes_.size() - offset;  // assimp: offset counts back from the end
    if (target > bytes_.size()) return aiReturn_FAILURE;
    position_ = target;
    return aiReturn_SUCCESS;
  }
  size_t Tell() const override { return position_; }
  size_t FileSize() const override { return bytes_.size(); }
  void Flush() override {}

 private:
  std::string& bytes_;
  size_t position_ = 0;
};

class MemoryFiles : public Assimp::IOSystem {
 public:
  explicit MemoryFiles(std::shared_ptr<std::map<std::string, std::string>> files) : files_(std::move(files)) {}
  bool Exists(const char* name) const override { return files_->count(name) != 0; }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char* name, const char* mode) override {
    if (mode == nullptr || (mode[0] != 'w' && mode[0] != 'a')) return nullptr;  // an exporter only writes
    std::string& bytes = (*files_)[name];
    if (mode[0] == 'w') bytes.clear();
    return new MemoryStream(bytes);
  }
  void Close(Assimp::IOStream* stream) override { delete stream; }

 private:
  std::shared_ptr<std::map<std::string, std::string>> files_;
};

}  // namespace

void writeMesh(const TriangleMesh& mesh, const std::string& filename) {
  mesh.validate(filename);
  // OBJ only: assimp 5.2 re-imports its own multi-mesh PLY exports with a crash.
  if (std::filesystem::path(filename).extension() != ".obj") {
    throwInvalid("mesh file", filename, "unknown extension (aonav writes .obj, with a .mtl of object colours)");
  }
  const std::string format = "obj";
  // One assimp mesh (and material, and node) per object id that owns triangles.
  std::vector<std::vector<size_t>> by_object(mesh.objects.size() + 1);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) by_object[mesh.triangle_object[t]].push_back(t);
  std::vector<std::uint16_t> ids;
  for (size_t id = 0; id < by_object.size(); ++id) {
    if (!by_object[id].empty()) ids.push_back(static_cast<std::uint16_t>(id));
  }
  if (ids.empty()) throwInvalid("mesh file", filename, "the mesh holds no triangles");

  aiScene scene;
  scene.mRootNode = new aiNode("root");
  scene.mNumMeshes = static_cast<unsigned>(ids.size());
  scene.mMeshes = new aiMesh*[ids.size()];
  scene.mNumMaterials = static_cast<unsigned>(ids.size());
  scene.mMaterials = new aiMaterial*[ids.size()];
  scene.mRootNode->mNumChildren = static_cast<unsigned>(ids.size());
  scene.mRootNode->mChildren = new aiNode*[ids.size()];
  for (size_t m = 0; m < ids.size(); ++m) {
    const std::uint16_t id = ids[m];
    const SceneObject* object = mesh.object(id);
    const std::string name = object != nullptr && !object->category.empty() ? object->category : "unlabelled";
    const Rgb rgb = object != nullptr ? object->rgb : Rgb{200, 200, 200};

    auto* material = new aiMaterial();
    const aiString material_name(name + "_" + std::to_string(m));
    material->AddProperty(&material_name, AI_MATKEY_NAME);
    const aiColor3D diffuse(rgb[0] / 255.0f, rgb[1] / 255.0f, rgb[2] / 255.0f);
    material->AddProperty(&diffuse, 1, AI_MATKEY_COLOR_DIFFUSE);
    scene.mMaterials[m] = material;

    const std::vector<size_t>& tris = by_object[id];
    auto* am = new aiMesh();
    am->mName = aiString(name);
    am->mMaterialIndex = static_cast<unsigned>(m);
    am->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    am->mNumVertices = static_cast<unsigned>(3 * tris.size());
    am->mVertices = new aiVector3D[am->mNumVertices];
    am->mColors[0] = new aiColor4D[am->mNumVertices];
    am->mNumFaces = static_cast<unsigned>(tris.size());
    am->mFaces = new aiFace[am->mNumFaces];
    for (size_t f = 0; f < tris.size(); ++f) {
      aiFace& face = am->mFaces[f];
      face.mNumIndices = 3;
      face.mIndices = new unsigned[3];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = mesh.triangles[tris[f]][k];
        const unsigned out = static_cast<unsigned>(3 * f + k);
        const Eigen::Vector3f& p = mesh.vertices[v];
        am->mVertices[out] = aiVector3D(p.x(), p.y(), p.z());
        const Rgb& c = mesh.colors[v];
        am->mColors[0][out] = aiColor4D(c[0] / 255.0f, c[1] / 255.0f, c[2] / 255.0f, 1.0f);
        face.mIndices[k] = out;
      }
    }
    scene.mMeshes[m] = am;

    auto* node = new aiNode(name);
    node->mParent = scene.mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{static_cast<unsigned>(m)};
    scene.mRootNode->mChildren[m] = node;
  }
  // Exported to memory (assimp's file streams do not report a short write), then each file written
  // atomically: the .mtl first, the .obj that names it last.
  auto files = std::make_shared<std::map<std::string, std::string>>();
  Assimp::Exporter exporter;
  exporter.SetIOHandler(new MemoryFiles(files));  // the exporter owns and deletes it
  if (exporter.Export(&scene, format, filename) != aiReturn_SUCCESS) {
    throw InvalidArgument(filename + ": cannot write mesh: " + exporter.GetErrorString());
  }
  const auto main_file = files->find(filename);
  if (main_file == files->end()) throw InvalidArgument(filename + ": cannot write mesh: the exporter wrote no such file");
  for (const auto& [name, bytes] : *files) {
    if (name != filename) writeFileAtomic(name, bytes);
  }
  writeFileAtomic(filename, main_file->second);
}

TriangleMesh loadSceneMesh(const std::string& source, const MeshLoadParams& params) {
  if (const auto seed = parseBuiltinScene(source)) {
    ApartmentParams apartment;
    apartment.seed = *seed;
    return toMesh(generateApartment(apartment).scene);
  }
  return loadMesh(source, params);
}

}  // namespace aonav::sim
