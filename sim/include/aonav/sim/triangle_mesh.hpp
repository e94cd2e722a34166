// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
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

/// Triangles in the world frame W (z up, metres) with per-vertex colours and per-triangle
/// object ids. Faces are counter-clockwise seen from outside (outward normals).
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<Rgb> colors;                    ///< one per vertex
  std::vector<std::uint16_t> triangle_object; ///< per triangle: semantic id (0 = none)
  std::vector<SceneObject> objects;           ///< objects[id - 1]

  /// Adds an object and returns its semantic id.
  std::uint16_t addObject(const SceneObject& object);
  /// Adds the 12 triangles of an axis-aligned box belonging to object `id`.
  void addBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max, std::uint16_t id,
              const Rgb& rgb);
  /// Adds only the downward-facing bottom face of a box (a ceiling: seen from below, never walkable
  /// from above).
  void addBottomFace(const Eigen::Vector3d& min, const Eigen::Vector3d& max, std::uint16_t id,
                     const Rgb& rgb);
  /// Appends another mesh, renumbering its objects.
  void append(const TriangleMesh& other);
  Eigen::AlignedBox3d bounds() const;
  /// The object of a semantic id, or nullptr for 0 / out of range.
  const SceneObject* object(std::uint16_t id) const;
  /// Throws InvalidArgument naming `name` when indices or array sizes are inconsistent.
  void validate(const std::string& name) const;
};

}  // namespace aonav::sim
