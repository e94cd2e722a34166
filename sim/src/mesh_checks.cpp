// SPDX-License-Identifier: Apache-2.0
// The helpers the format checks share, and which check a file gets (by its extension). A new
// format's check is registered here: in precheck for a format loadMesh hands assimp as bytes
// (checkedInMemory), in precheckFile for one assimp reads by name.
#include "mesh_checks.hpp"

#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim::internal {

void refuse(const std::string& source, const std::string& why) { throw InvalidArgument(source + ": " + why); }

void requireAtMost(std::uint64_t count, std::uint64_t limit, const char* what, const char* key,
                   const std::string& source) {
  if (count > limit) {
    refuse(source, std::to_string(count) + " " + what + " exceed " + key + " = " + std::to_string(limit));
  }
}

std::optional<std::uint64_t> parseCount(const std::string& token) {
  if (token.empty() || token.size() > 19 || token.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return std::stoull(token);
}

namespace {
template <typename Number, typename Parse>
std::optional<Number> parseWhole(const std::string& token, Parse parse) {
  char* stop = nullptr;
  const Number value = parse(token.c_str(), &stop);
  if (token.empty() || stop != token.c_str() + token.size()) return std::nullopt;
  return value;
}
}  // namespace

std::optional<double> parseDouble(const std::string& token) {
  return parseWhole<double>(token, [](const char* text, char** stop) { return std::strtod(text, stop); });
}

std::optional<long double> parseLongDouble(const std::string& token) {
  return parseWhole<long double>(token, [](const char* text, char** stop) { return std::strtold(text, stop); });
}

bool isControlByte(unsigned char c, std::string_view allowed) {
  return (c < 0x20 || c == 0x7f) && allowed.find(static_cast<char>(c)) == std::string_view::npos;
}

std::string hexByte(unsigned char c) {
  char hex[8];
  std::snprintf(hex, sizeof hex, "0x%02x", c);
  return hex;
}

bool checkedInMemory(const std::string& extension) { return extension == ".ply" || extension == ".off"; }

void precheck(const std::string& bytes, const std::string& extension, const std::string& source,
              const MeshLoadParams& params) {
  requireAtMost(bytes.size(), params.max_file_bytes, "bytes", "sim.max_mesh_bytes", source);
  if (extension == ".ply") checkPly(bytes, source, params);
  if (extension == ".off") checkOff(bytes, source, params);
  if (extension == ".glb") {
    const auto [json_at, json_length] =
        checkGlb(bytes.size(), [&bytes](std::uint64_t at, size_t n) { return bytes.substr(at, n); }, source);
    checkGltfNodes(bytes.substr(json_at, json_length), source, params);
  }
  if (extension == ".gltf") checkGltfNodes(bytes, source, params);
  if (extension == ".obj") checkObj(bytes, source);
}

void precheckFile(const std::string& filename, std::uint64_t file_bytes, const std::string& extension,
                  const MeshLoadParams& params) {
  if (extension == ".glb") {
    std::ifstream in(filename, std::ios::binary);
    const auto read = [&in, &filename](std::uint64_t at, size_t n) {
      std::string chunk(n, '\0');
      in.seekg(static_cast<std::streamoff>(at));
      in.read(chunk.data(), static_cast<std::streamsize>(n));
      if (static_cast<size_t>(in.gcount()) != n) refuse(filename, "cannot read the GLB headers");
      return chunk;
    };
    const auto [at, length] = checkGlb(file_bytes, read, filename);
    checkGltfNodes(read(at, static_cast<size_t>(length)), filename, params);
  }
  if (extension == ".gltf") {
    checkGltfNodes(readTextFile(filename, params.max_file_bytes, "sim.max_mesh_bytes"), filename, params);
  }
  if (extension == ".obj") checkObj(readTextFile(filename, params.max_file_bytes, "sim.max_mesh_bytes"), filename);
}

}  // namespace aonav::sim::internal
