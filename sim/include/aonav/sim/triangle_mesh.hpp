// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aonav::sim {

using Rgb = std::array<std::uint8_t, 3>;

/// A labelled object of a scene (semantic id = its index + 1; 0 means "nothing").
struct SceneObject {
  std::string category;   ///< e.g. "sofa", "floor", "wall"
  std::string room;       ///< room name when known ("kitchen"), else empty
  Rgb rgb{200, 200, 200}; ///< representative colour
  Eigen::AlignedBox3d bounds;  ///< extent in W (m)
};

/// A base colour texture: 8-bit RGB texels, row-major, row 0 the image's top row.
struct Texture {
  int width = 0;                  ///< texels, > 0
  int height = 0;                 ///< texels, > 0
  std::vector<std::uint8_t> rgb;  ///< 3 * width * height bytes, R G B per texel

  /// Bilinear sample at texture coordinates (u, v): u = 0 the left edge, 1 the right edge, v = 0 the top
  /// edge, 1 the bottom edge; texel centres at ((i + 0.5) / width, (j + 0.5) / height). Wraps around
  /// (repeat) in both directions, outside [0, 1) and between the last and first texel; a non-finite
  /// coordinate reads as 0. Returns R, G, B in [0, 255]. The texture must be valid (TriangleMesh::validate).
  Eigen::Vector3f sample(float u, float v) const {  // inline: the renderer calls it per pixel
    int x0, x1, y0, y1;
    float fx, fy;
    wrapTexels(u, width, x0, x1, fx);
    wrapTexels(v, height, y0, y1, fy);
    const size_t row0 = static_cast<size_t>(y0) * static_cast<size_t>(width);
    const size_t row1 = static_cast<size_t>(y1) * static_cast<size_t>(width);
    const std::uint8_t* a = rgb.data() + 3 * (row0 + static_cast<size_t>(x0));
    const std::uint8_t* b = rgb.data() + 3 * (row0 + static_cast<size_t>(x1));
    const std::uint8_t* c = rgb.data() + 3 * (row1 + static_cast<size_t>(x0));
    const std::uint8_t* d = rgb.data() + 3 * (row1 + static_cast<size_t>(x1));
    const float wa = (1.0f - fx) * (1.0f - fy), wb = fx * (1.0f - fy), wc = (1.0f - fx) * fy, wd = fx * fy;
    return {wa * a[0] + wb * b[0] + wc * c[0] + wd * d[0], wa * a[1] + wb * b[1] + wc * c[1] + wd * d[1],
            wa * a[2] + wb * b[2] + wc * c[2] + wd * d[2]};
  }

 private:
  // Where a coordinate falls between two texels along an axis of `size` texels, wrapping around: the
  // texel left of (or at) it, the one right of it, and the weight of the right one.
  static void wrapTexels(float t, int size, int& left, int& right, float& weight) {
    float f = t - std::floor(t);  // in [0, 1]; NaN for a non-finite t
    if (!(f >= 0.0f && f <= 1.0f)) f = 0.0f;
    const float x = f * static_cast<float>(size) - 0.5f;  // in [-0.5, size - 0.5]
    const float x0 = std::floor(x);
    weight = x - x0;
    left = static_cast<int>(x0);  // in [-1, size - 1]
    if (left < 0) left = size - 1;
    if (left > size - 1) left = size - 1;
    right = left + 1 == size ? 0 : left + 1;
  }
};

/// What a textured triangle shows: its texel times `factor`, per channel (glTF's base colour factor,
/// an MTL's Kd).
struct TexturedMaterial {
  std::shared_ptr<const Texture> texture;          ///< immutable, shared by copies of the mesh; never null
  std::array<float, 3> factor{1.0f, 1.0f, 1.0f};   ///< R, G, B multipliers in [0, 1]
};

/// Triangles in the world frame W (z up, metres) with per-vertex colours and per-triangle
/// object ids. Faces are counter-clockwise seen from outside (outward normals).
/// Optionally textured: per-vertex texture coordinates and a material per triangle; a textured triangle
/// shows its texture (EmbreeRenderer), the others their vertex colours.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<Rgb> colors;                    ///< one per vertex
  std::vector<std::uint16_t> triangle_object; ///< per triangle: semantic id (0 = none)
  std::vector<SceneObject> objects;           ///< objects[id - 1]
  /// Empty, or one per vertex: texture coordinates (u, v) as Texture::sample takes them.
  std::vector<Eigen::Vector2f> uvs;
  std::vector<TexturedMaterial> materials;    ///< what triangle_material indexes
  /// Empty (nothing textured), or one per triangle: an index into materials, -1 for an untextured one.
  std::vector<std::int32_t> triangle_material;

  /// Adds an object and returns its semantic id.
  std::uint16_t addObject(const SceneObject& object);
  /// Adds the 12 triangles of an axis-aligned box belonging to object `id`.
  void addBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max, std::uint16_t id,
              const Rgb& rgb);
  /// Adds only the downward-facing bottom face of a box (a ceiling: seen from below, never walkable
  /// from above).
  void addBottomFace(const Eigen::Vector3d& min, const Eigen::Vector3d& max, std::uint16_t id,
                     const Rgb& rgb);
  /// Appends another mesh, renumbering its objects and materials (textures stay shared).
  void append(const TriangleMesh& other);
  Eigen::AlignedBox3d bounds() const;
  /// The object of a semantic id, or nullptr for 0 / out of range.
  const SceneObject* object(std::uint16_t id) const;
  /// Bytes of decoded texels held by the distinct textures of `materials`.
  std::uint64_t textureBytes() const;
  /// Throws InvalidArgument naming `name` when indices or array sizes are inconsistent (texture
  /// coordinates, materials and their textures included).
  void validate(const std::string& name) const;
};

}  // namespace aonav::sim
