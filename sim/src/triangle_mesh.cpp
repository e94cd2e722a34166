// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/triangle_mesh.hpp"

#include <set>

#include "aonav/common/errors.hpp"

namespace aonav::sim {

std::uint16_t TriangleMesh::addObject(const SceneObject& object) {
  if (objects.size() >= 65534) throw InvalidArgument("scene: more than 65534 objects");
  objects.push_back(object);
  return static_cast<std::uint16_t>(objects.size());
}

void TriangleMesh::addBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                          std::uint16_t id, const Rgb& rgb) {
  const auto base = static_cast<std::uint32_t>(vertices.size());
  for (int i = 0; i < 8; ++i) {
    vertices.emplace_back(static_cast<float>(i & 1 ? max.x() : min.x()),
                          static_cast<float>(i & 2 ? max.y() : min.y()),
                          static_cast<float>(i & 4 ? max.z() : min.z()));
    colors.push_back(rgb);
  }
  // Corner index bits: x = 1, y = 2, z = 4. Each face as two CCW triangles seen from outside.
  static const std::uint32_t kFaces[6][4] = {
      {0, 2, 3, 1},  // bottom (-z)
      {4, 5, 7, 6},  // top (+z)
      {0, 1, 5, 4},  // -y
      {2, 6, 7, 3},  // +y
      {0, 4, 6, 2},  // -x
      {1, 3, 7, 5},  // +x
  };
  for (const auto& f : kFaces) {
    triangles.push_back({base + f[0], base + f[1], base + f[2]});
    triangles.push_back({base + f[0], base + f[2], base + f[3]});
    triangle_object.push_back(id);
    triangle_object.push_back(id);
  }
  if (id > 0 && id <= objects.size()) {
    objects[id - 1].bounds.extend(Eigen::AlignedBox3d(min, max));
  }
}

void TriangleMesh::addBottomFace(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                 std::uint16_t id, const Rgb& rgb) {
  const auto base = static_cast<std::uint32_t>(vertices.size());
  const float z = static_cast<float>(min.z());
  vertices.emplace_back(static_cast<float>(min.x()), static_cast<float>(min.y()), z);
  vertices.emplace_back(static_cast<float>(max.x()), static_cast<float>(min.y()), z);
  vertices.emplace_back(static_cast<float>(max.x()), static_cast<float>(max.y()), z);
  vertices.emplace_back(static_cast<float>(min.x()), static_cast<float>(max.y()), z);
  for (int i = 0; i < 4; ++i) colors.push_back(rgb);
  // Clockwise seen from above = counter-clockwise seen from below: the normal points down.
  triangles.push_back({base, base + 2, base + 1});
  triangles.push_back({base, base + 3, base + 2});
  triangle_object.push_back(id);
  triangle_object.push_back(id);
  if (id > 0 && id <= objects.size()) {
    objects[id - 1].bounds.extend(Eigen::AlignedBox3d(min, Eigen::Vector3d(max.x(), max.y(), min.z())));
  }
}

void TriangleMesh::append(const TriangleMesh& other) {
  const auto vertex_base = static_cast<std::uint32_t>(vertices.size());
  const auto object_base = static_cast<std::uint16_t>(objects.size());
  const auto material_base = static_cast<std::int32_t>(materials.size());
  const size_t triangle_base = triangles.size();
  if (!uvs.empty() || !other.uvs.empty()) {
    uvs.resize(vertices.size(), Eigen::Vector2f::Zero());
    if (other.uvs.empty()) {
      uvs.resize(vertices.size() + other.vertices.size(), Eigen::Vector2f::Zero());
    } else {
      uvs.insert(uvs.end(), other.uvs.begin(), other.uvs.end());
    }
  }
  if (!triangle_material.empty() || !other.triangle_material.empty()) {
    triangle_material.resize(triangle_base, -1);
    if (other.triangle_material.empty()) {
      triangle_material.resize(triangle_base + other.triangles.size(), -1);
    } else {
      for (std::int32_t m : other.triangle_material) triangle_material.push_back(m < 0 ? -1 : m + material_base);
    }
  }
  materials.insert(materials.end(), other.materials.begin(), other.materials.end());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  for (const auto& t : other.triangles) {
    triangles.push_back({t[0] + vertex_base, t[1] + vertex_base, t[2] + vertex_base});
  }
  for (auto id : other.triangle_object) {
    triangle_object.push_back(id == 0 ? 0 : static_cast<std::uint16_t>(id + object_base));
  }
  objects.insert(objects.end(), other.objects.begin(), other.objects.end());
}

Eigen::AlignedBox3d TriangleMesh::bounds() const {
  Eigen::AlignedBox3d box;
  for (const auto& v : vertices) box.extend(v.cast<double>());
  return box;
}

const SceneObject* TriangleMesh::object(std::uint16_t id) const {
  if (id == 0 || id > objects.size()) return nullptr;
  return &objects[id - 1];
}

std::uint64_t TriangleMesh::textureBytes() const {
  std::set<const Texture*> seen;
  std::uint64_t bytes = 0;
  for (const TexturedMaterial& m : materials) {
    if (m.texture && seen.insert(m.texture.get()).second) bytes += m.texture->rgb.size();
  }
  return bytes;
}

void TriangleMesh::validate(const std::string& name) const {
  if (vertices.empty() || triangles.empty()) throw InvalidArgument(name + ": mesh has no triangles");
  if (!uvs.empty() && uvs.size() != vertices.size()) {
    throw InvalidArgument(name + ": " + std::to_string(uvs.size()) + " texture coordinates for " +
                          std::to_string(vertices.size()) + " vertices");
  }
  if (!triangle_material.empty() && triangle_material.size() != triangles.size()) {
    throw InvalidArgument(name + ": materials do not match the triangle count");
  }
  for (size_t m = 0; m < materials.size(); ++m) {
    const Texture* t = materials[m].texture.get();
    if (t == nullptr || t->width <= 0 || t->height <= 0 ||
        t->rgb.size() != 3 * static_cast<size_t>(t->width) * static_cast<size_t>(t->height)) {
      throw InvalidArgument(name + ": material " + std::to_string(m) + " has no valid texture");
    }
  }
  for (size_t i = 0; i < triangle_material.size(); ++i) {
    const std::int32_t m = triangle_material[i];
    if (m < -1 || (m >= 0 && static_cast<size_t>(m) >= materials.size())) {
      throw InvalidArgument(name + ": triangle " + std::to_string(i) + " has unknown material " + std::to_string(m));
    }
    if (m >= 0 && uvs.empty()) {
      throw InvalidArgument(name + ": triangle " + std::to_string(i) +
                            " is textured but the mesh has no texture coordinates");
    }
  }
  if (colors.size() != vertices.size()) {
    throw InvalidArgument(name + ": " + std::to_string(colors.size()) + " colours for " +
                          std::to_string(vertices.size()) + " vertices");
  }
  if (triangle_object.size() != triangles.size()) {
    throw InvalidArgument(name + ": object ids do not match the triangle count");
  }
  for (size_t i = 0; i < triangles.size(); ++i) {
    for (auto v : triangles[i]) {
      if (v >= vertices.size()) {
        throw InvalidArgument(name + ": triangle " + std::to_string(i) + " has vertex index " +
                              std::to_string(v) + " out of range");
      }
    }
    if (triangle_object[i] > objects.size()) {
      throw InvalidArgument(name + ": triangle " + std::to_string(i) + " has unknown object id");
    }
  }
}

}  // namespace aonav::sim
