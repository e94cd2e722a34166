// SPDX-License-Identifier: Apache-2.0
// Textured test scenes written by hand: a 2 x 2 m quad whose texture has four coloured quadrants, as a
// GLB with the image in a buffer view, a .gltf with an external image, and OBJ + MTL + image; and a
// PLY with vertex colours. The quad lies in the file's x-y plane at z = 0, facing +z, with the image
// upright when seen from +z with y up: the image's top-left quadrant at x < 0, y > 0.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace aonav::testing {

/// Quadrant colours (R, G, B) of quadrantImage: top-left, top-right, bottom-left, bottom-right.
inline const std::array<std::array<int, 3>, 4> kQuadrantRgb = {
    {{200, 40, 40}, {40, 200, 40}, {40, 40, 200}, {220, 220, 60}}};

/// A size x size image (OpenCV BGR order) of the four kQuadrantRgb quadrants.
inline cv::Mat quadrantImage(int size = 64) {
  cv::Mat image(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const auto& rgb = kQuadrantRgb[(y < size / 2 ? 0 : 2) + (x < size / 2 ? 0 : 1)];
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(rgb[2]), static_cast<std::uint8_t>(rgb[1]),
                                            static_cast<std::uint8_t>(rgb[0]));
    }
  }
  return image;
}

/// The image encoded by OpenCV (".png" or ".jpg").
inline std::string encodeImage(const cv::Mat& image, const std::string& extension = ".png") {
  std::vector<std::uint8_t> bytes;
  cv::imencode(extension, image, bytes, {cv::IMWRITE_JPEG_QUALITY, 100});
  return std::string(bytes.begin(), bytes.end());
}

/// The quad's binary buffer: 4 positions (VEC3 float), 4 texture coordinates (VEC2 float, glTF's v
/// down the image) and 6 indices (uint16), 104 bytes.
inline std::string quadBuffer() {
  const float positions[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
  const float uvs[8] = {0, 1, 1, 1, 1, 0, 0, 0};
  const std::uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
  std::string bin;
  bin.append(reinterpret_cast<const char*>(positions), sizeof(positions));
  bin.append(reinterpret_cast<const char*>(uvs), sizeof(uvs));
  bin.append(reinterpret_cast<const char*>(indices), sizeof(indices));
  return bin;
}

/// The quad's glTF JSON. `buffer_uri` empty: the buffer is a GLB's BIN chunk, holding the image after
/// the quad when `image_bytes` > 0 (a buffer view); else the image is the file `image_uri`.
inline std::string quadGltfJson(const std::string& buffer_uri, size_t image_bytes, const std::string& image_uri,
                                const std::array<double, 3>& factor) {
  const size_t quad = quadBuffer().size();
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0,"name":"quad"}],)"
    << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2,"material":0}]}],)"
    << R"("materials":[{"name":"quadrants","pbrMetallicRoughness":{"baseColorTexture":{"index":0},)"
    << R"("baseColorFactor":[)" << factor[0] << "," << factor[1] << "," << factor[2] << R"(,1],)"
    << R"("metallicFactor":0}}],"textures":[{"source":0}],)";
  if (image_bytes > 0) {
    s << R"("images":[{"bufferView":3,"mimeType":"image/png"}],)";
  } else {
    s << R"("images":[{"uri":")" << image_uri << R"("}],)";
  }
  s << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[-1,-1,0],"max":[1,1,0]},)"
    << R"({"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"},)"
    << R"({"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":32},)"
    << R"({"buffer":0,"byteOffset":80,"byteLength":12})";
  if (image_bytes > 0) s << R"(,{"buffer":0,"byteOffset":)" << quad << R"(,"byteLength":)" << image_bytes << "}";
  s << R"(],"buffers":[{"byteLength":)" << quad + image_bytes
    << (buffer_uri.empty() ? std::string() : R"(,"uri":")" + buffer_uri + "\"") << "}]}";
  return s.str();
}

/// A GLB of the quad with `image` (encoded bytes) in a buffer view.
inline std::string texturedQuadGlb(const std::string& image, const std::array<double, 3>& factor = {1, 1, 1}) {
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  std::string json = quadGltfJson("", image.size(), "", factor);
  while (json.size() % 4 != 0) json += ' ';
  std::string bin = quadBuffer() + image;
  while (bin.size() % 4 != 0) bin += '\0';
  const auto total = static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size());
  return "glTF" + u32(2) + u32(total) + u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json +
         u32(static_cast<std::uint32_t>(bin.size())) + std::string("BIN\0", 4) + bin;
}

inline void writeBytes(const std::filesystem::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary) << bytes;
}

/// Writes dir/quad.gltf, dir/quad.bin and (unless `image` is empty) dir/<image_name>; returns the .gltf.
inline std::string writeTexturedQuadGltf(const std::filesystem::path& dir, const std::string& image,
                                         const std::string& image_name = "quadrants.png",
                                         const std::array<double, 3>& factor = {1, 1, 1}) {
  std::filesystem::create_directories(dir);
  writeBytes(dir / "quad.bin", quadBuffer());
  if (!image.empty()) writeBytes(dir / image_name, image);
  writeBytes(dir / "quad.gltf", quadGltfJson("quad.bin", 0, image_name, factor));
  return (dir / "quad.gltf").string();
}

/// Writes dir/quad.obj and dir/quad.mtl (diffuse colour `kd`, map_Kd `image_name`) and (unless `image`
/// is empty) the image; returns the .obj. OBJ texture coordinates have v up the image.
inline std::string writeTexturedQuadObj(const std::filesystem::path& dir, const std::string& image,
                                        const std::string& image_name = "quadrants.png",
                                        const std::array<double, 3>& kd = {1, 1, 1}) {
  std::filesystem::create_directories(dir);
  if (!image.empty()) writeBytes(dir / image_name, image);
  std::ostringstream mtl;
  mtl << "newmtl quadrants\nKd " << kd[0] << " " << kd[1] << " " << kd[2] << "\nmap_Kd " << image_name << "\n";
  writeBytes(dir / "quad.mtl", mtl.str());
  writeBytes(dir / "quad.obj",
             "mtllib quad.mtl\no quad\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
             "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl quadrants\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n");
  return (dir / "quad.obj").string();
}

/// An ASCII PLY of two 1 x 2 m quads side by side in the x-y plane at z = 0, facing +z: x in [-1, 0]
/// with every vertex `left`, x in [0, 1] with every vertex `right` (R, G, B).
inline std::string twoColourPly(const std::array<int, 3>& left, const std::array<int, 3>& right) {
  std::ostringstream s;
  s << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
       "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 4\n"
       "property list uchar int vertex_indices\nend_header\n";
  for (int half = 0; half < 2; ++half) {
    const auto& c = half == 0 ? left : right;
    const float x0 = half == 0 ? -1.0f : 0.0f, x1 = x0 + 1.0f;
    for (const auto& [x, y] : {std::pair<float, float>{x0, -1}, {x1, -1}, {x1, 1}, {x0, 1}}) {
      s << x << " " << y << " 0 " << c[0] << " " << c[1] << " " << c[2] << "\n";
    }
  }
  for (int half = 0; half < 2; ++half) {
    const int b = 4 * half;
    s << "3 " << b << " " << b + 1 << " " << b + 2 << "\n3 " << b << " " << b + 2 << " " << b + 3 << "\n";
  }
  return s.str();
}

}  // namespace aonav::testing
