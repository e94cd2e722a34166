// SPDX-License-Identifier: Apache-2.0
#pragma once

// The base colour textures of an assimp scene's materials (private to sim/src; used by the loader's
// convertScene). Assimp names a material's texture by path: "*N" for the scene's N-th embedded
// texture (a GLB's buffer views, data URIs), else a file relative to the scene file (or an embedded
// texture of that name). Images are decoded with OpenCV once each, within max_texture_pixels.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <assimp/scene.h>

#include "aonav/sim/mesh_loader.hpp"

namespace aonav::sim::internal {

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
  Binding material(unsigned index, TriangleMesh& mesh);

  // "<source>: <message>" to params.warn, else to stderr.
  void warn(const std::string& message) const;

 private:
  // The decoded texture a path names, once per path; null when it cannot be read (warned once).
  std::shared_ptr<const Texture> read(const std::string& path, const std::string& what);
  // Counts an image against max_texture_pixels before it is decoded; refuses past it.
  void spend(std::uint64_t width, std::uint64_t height, const std::string& what);
  std::shared_ptr<const Texture> fromEmbedded(const aiTexture& embedded, const std::string& what);
  std::shared_ptr<const Texture> decode(const unsigned char* bytes, size_t size, const std::string& what);

  const aiScene& scene_;
  const std::optional<std::filesystem::path> directory_;
  const std::string& source_;
  const MeshLoadParams& params_;
  std::map<unsigned, Binding> bindings_;
  std::map<std::string, std::shared_ptr<const Texture>> cache_;
  std::uint64_t pixels_ = 0;
};

}  // namespace aonav::sim::internal
