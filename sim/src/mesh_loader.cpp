// SPDX-License-Identifier: Apache-2.0
// loadMesh: a scene file through its format's check (mesh_checks.hpp), assimp, and the checks of
// what assimp built (convertScene) into a TriangleMesh in W. Textures: mesh_textures.cpp; writeMesh:
// mesh_writer.cpp.
#include "aonav/sim/mesh_loader.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/text.hpp"
#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/scene.hpp"
#include "mesh_checks.hpp"
#include "mesh_textures.hpp"

namespace aonav::sim {

Eigen::Affine3d fileToWorld(const MeshLoadParams& params) {
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  if (params.up == UpAxis::kY) T.linear() = yUpToZUpRotation();
  T.linear() *= params.scale;
  return T;
}

namespace {
using internal::refuse;
using internal::requireAtMost;
using internal::TextureReader;

Rgb toRgb(float r, float g, float b) {
  auto c = [](float x) { return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255.0f)); };
  return {c(r), c(g), c(b)};
}

std::string lowerExtension(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// ---- After assimp: limits, indices, finite coordinates in W and a sane extent, before Embree and
// Recast see the mesh.
class SceneConverter {
 public:
  SceneConverter(const aiScene& scene, const std::string& source, const MeshLoadParams& params,
                 const std::optional<std::filesystem::path>& directory)
      : scene_(scene), source_(source), params_(params), T_(fileToWorld(params)),
        textures_(scene, directory, source, params) {}

  TriangleMesh convert() && {
    visit(scene_.mRootNode, aiMatrix4x4(), 0);
    finish();
    return std::move(mesh_);
  }

 private:
  void visit(const aiNode* node, const aiMatrix4x4& parent, unsigned depth) {
    if (depth > internal::kMaxNodeDepth) {
      refuse(source_, "scene nodes nest deeper than " + std::to_string(internal::kMaxNodeDepth));
    }
    const aiMatrix4x4 local = parent * node->mTransformation;
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) M(r, c) = local[static_cast<unsigned>(r)][static_cast<unsigned>(c)];
    }
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      if (node->mMeshes[m] >= scene_.mNumMeshes) refuse(source_, "a scene node names a mesh that does not exist");
      addMesh(*node, node->mMeshes[m], M);
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], local, depth + 1);
  }

  // One instance of assimp mesh `index` under `node`, whose transform to the file's frame is M.
  void addMesh(const aiNode& node, unsigned index, const Eigen::Matrix4d& M) {
    const aiMesh* am = scene_.mMeshes[index];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) return;
    // Instanced meshes are copied per node: the totals count every copy.
    vertex_total_ += am->mNumVertices;
    triangle_total_ += am->mNumFaces;
    requireAtMost(vertex_total_, params_.max_vertices, "vertices", "sim.max_mesh_vertices", source_);
    requireAtMost(triangle_total_, params_.max_triangles, "triangles", "sim.max_mesh_triangles", source_);
    Rgb diffuse{200, 200, 200};
    std::string material_name;
    if (am->mMaterialIndex < scene_.mNumMaterials) {
      const aiMaterial* mat = scene_.mMaterials[am->mMaterialIndex];
      aiColor4D colour;
      if (aiGetMaterialColor(mat, AI_MATKEY_COLOR_DIFFUSE, &colour) == AI_SUCCESS) {
        diffuse = toRgb(colour.r, colour.g, colour.b);
      }
      aiString name;
      if (mat->Get(AI_MATKEY_NAME, name) == AI_SUCCESS) material_name = name.C_Str();
    }
    TextureReader::Binding binding;
    if (am->mMaterialIndex < scene_.mNumMaterials) binding = textures_.material(am->mMaterialIndex, mesh_);
    if (binding.material >= 0 && !am->HasTextureCoords(binding.uv_channel)) {
      if (warned_without_uvs_.insert(index).second) {
        textures_.warn("mesh " + std::to_string(index) +
                       " has a textured material but no texture coordinates: its colours are used");
      }
      binding.material = -1;
    }
    SceneObject object;
    object.category = node.mName.length > 0 ? node.mName.C_Str() : material_name;
    if (object.category.empty()) object.category = "mesh " + std::to_string(index);
    object.rgb = diffuse;
    const std::uint16_t id = mesh_.addObject(object);
    const auto base = static_cast<std::uint32_t>(mesh_.vertices.size());
    addVertices(*am, index, M, id, diffuse, binding);
    // A mirroring node transform flips the winding; keep faces counter-clockwise from outside.
    const bool flip = M.topLeftCorner<3, 3>().determinant() * T_.linear().determinant() < 0;
    addFaces(*am, index, base, flip, id, binding);
  }

  void addVertices(const aiMesh& am, unsigned index, const Eigen::Matrix4d& M, std::uint16_t id, const Rgb& diffuse,
                   const TextureReader::Binding& binding) {
    for (unsigned v = 0; v < am.mNumVertices; ++v) {
      const aiVector3D& p = am.mVertices[v];
      const Eigen::Vector4d local_p = M * Eigen::Vector4d(p.x, p.y, p.z, 1.0);
      const Eigen::Vector3d w = T_ * local_p.head<3>();
      if (!w.allFinite() || w.cwiseAbs().maxCoeff() > kMaxSceneCoordinate) {
        std::ostringstream why;
        why << "vertex " << v << " of mesh " << index << " is at (" << w.x() << ", " << w.y() << ", "
            << w.z() << ") m in W: not finite or farther than " << kMaxSceneCoordinate
            << " m from the origin (check --scale / sim.scale)";
        refuse(source_, why.str());
      }
      mesh_.vertices.push_back(w.cast<float>());
      mesh_.objects[id - 1].bounds.extend(w);
      if (am.HasVertexColors(0)) {
        const aiColor4D& c = am.mColors[0][v];
        mesh_.colors.push_back(toRgb(c.r, c.g, c.b));
      } else {
        mesh_.colors.push_back(diffuse);
      }
      // Assimp's v grows up the image (OpenGL); Texture::sample's grows down it.
      if (binding.material >= 0) {
        const aiVector3D& uv = am.mTextureCoords[binding.uv_channel][v];
        mesh_.uvs.emplace_back(uv.x, 1.0f - uv.y);
      } else {
        mesh_.uvs.emplace_back(0.0f, 0.0f);
      }
    }
  }

  // `base`: the mesh's first vertex in mesh_.
  void addFaces(const aiMesh& am, unsigned index, std::uint32_t base, bool flip, std::uint16_t id,
                const TextureReader::Binding& binding) {
    for (unsigned f = 0; f < am.mNumFaces; ++f) {
      const aiFace& face = am.mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (unsigned k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= am.mNumVertices) {
          refuse(source_, "face " + std::to_string(f) + " of mesh " + std::to_string(index) + " has vertex index " +
                              std::to_string(face.mIndices[k]) + ", outside [0, " + std::to_string(am.mNumVertices) +
                              ")");
        }
      }
      std::array<std::uint32_t, 3> t{base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]};
      if (flip) std::swap(t[1], t[2]);
      mesh_.triangles.push_back(t);
      mesh_.triangle_object.push_back(id);
      mesh_.triangle_material.push_back(binding.material);
    }
  }

  void finish() {
    TriangleMesh& mesh = mesh_;
    if (mesh.materials.empty() || std::all_of(mesh.triangle_material.begin(), mesh.triangle_material.end(),
                                              [](std::int32_t material) { return material < 0; })) {
      std::vector<Eigen::Vector2f>().swap(mesh.uvs);  // nothing textured: no coordinates kept
      std::vector<std::int32_t>().swap(mesh.triangle_material);
      mesh.materials.clear();
    }
    if (mesh.triangles.empty()) refuse(source_, "the scene holds no triangles");
    const Eigen::Vector3d size = mesh.bounds().sizes();
    if (!(size.maxCoeff() >= kMinSceneExtent)) {
      std::ostringstream why;
      why << "the scene is " << size.x() << " x " << size.y() << " x " << size.z() << " m in W, smaller than "
          << kMinSceneExtent << " m on every side (check --scale / sim.scale)";
      refuse(source_, why.str());
    }
    mesh.validate(source_);
  }

  const aiScene& scene_;
  const std::string& source_;
  const MeshLoadParams& params_;
  const Eigen::Affine3d T_;
  TriangleMesh mesh_;
  TextureReader textures_;
  std::set<unsigned> warned_without_uvs_;
  std::uint64_t vertex_total_ = 0, triangle_total_ = 0;
};

TriangleMesh convertScene(const aiScene* scene, const std::string& source, const MeshLoadParams& params,
                          const std::optional<std::filesystem::path>& directory) {
  return SceneConverter(*scene, source, params, directory).convert();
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
  internal::precheck(bytes, extension, source, params);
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
  if (internal::checkedInMemory(extension)) {
    return importFromMemory(readTextFile(filename, params.max_file_bytes, "sim.max_mesh_bytes"), extension, filename,
                            params, directoryOf(filename));
  }
  internal::precheckFile(filename, bytes, extension, params);
  Assimp::Importer importer;
  configure(importer);
  const aiScene* scene = importer.ReadFile(filename, kImportFlags);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw InvalidArgument(filename + ": cannot read scene: " + importer.GetErrorString());
  }
  return convertScene(scene, filename, params, directoryOf(filename));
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
