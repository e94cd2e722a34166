// SPDX-License-Identifier: Apache-2.0
#include "mesh_textures.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <tuple>
#include <utility>

#include <assimp/material.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "aonav/common/text.hpp"
#include "mesh_checks.hpp"

namespace aonav::sim::internal {
namespace {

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
}  // namespace

TextureReader::Binding TextureReader::material(unsigned index, TriangleMesh& mesh) {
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

void TextureReader::warn(const std::string& message) const {
  const std::string text = source_ + ": " + message;
  if (params_.warn) {
    params_.warn(text);
  } else {
    std::cerr << "aonav: warning: " << text << "\n";
  }
}

std::shared_ptr<const Texture> TextureReader::read(const std::string& path, const std::string& what) {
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

void TextureReader::spend(std::uint64_t width, std::uint64_t height, const std::string& what) {
  const long double pixels = static_cast<long double>(width) * static_cast<long double>(height);
  if (static_cast<long double>(pixels_) + pixels > static_cast<long double>(params_.max_texture_pixels)) {
    refuse(source_, what + " is " + std::to_string(width) + " x " + std::to_string(height) +
                        " texels: with the scene's other textures (" + std::to_string(pixels_) +
                        " texels) they exceed sim.max_texture_pixels = " +
                        std::to_string(params_.max_texture_pixels));
  }
  pixels_ += width * height;
}

std::shared_ptr<const Texture> TextureReader::fromEmbedded(const aiTexture& embedded, const std::string& what) {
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

std::shared_ptr<const Texture> TextureReader::decode(const unsigned char* bytes, size_t size, const std::string& what) {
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

}  // namespace aonav::sim::internal
