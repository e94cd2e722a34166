// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_loader.hpp"

#include <cmath>
#include <filesystem>
#include <functional>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"

namespace aonav::sim {

UpAxis parseUpAxis(const std::string& name) {
  if (name == "y") return UpAxis::kY;
  if (name == "z") return UpAxis::kZ;
  throwInvalid("up", name, "expected y or z");
}

void MeshLoadParams::validate() const {
  requireParam(std::isfinite(scale) && scale > 0.0 && scale <= 1000.0, "scale", scale,
               "must be in (0, 1000]");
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
}  // namespace

TriangleMesh loadMesh(const std::string& filename, const MeshLoadParams& params) {
  params.validate();
  if (!std::filesystem::is_regular_file(filename)) {
    throw InvalidArgument(filename + ": no such scene file");
  }
  Assimp::Importer importer;
  // Assimp 5.2 keeps COLLADA geometry in the file's own frame by default (checked on OMPL's
  // Z_UP Home_env.dae against its Home.cfg bounds); `params.up` then decides.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      filename, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType |
                    aiProcess_DropNormals);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw InvalidArgument(filename + ": cannot read scene: " + importer.GetErrorString());
  }
  const Eigen::Affine3d T = fileToWorld(params);
  TriangleMesh mesh;
  std::function<void(const aiNode*, const aiMatrix4x4&)> visit = [&](const aiNode* node,
                                                                    const aiMatrix4x4& parent) {
    const aiMatrix4x4 local = parent * node->mTransformation;
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) M(r, c) = local[static_cast<unsigned>(r)][static_cast<unsigned>(c)];
    }
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      const aiMesh* am = scene->mMeshes[node->mMeshes[m]];
      if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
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
        mesh.vertices.push_back(w.cast<float>());
        mesh.objects[id - 1].bounds.extend(w);
        if (am->HasVertexColors(0)) {
          const aiColor4D& c = am->mColors[0][v];
          mesh.colors.push_back(toRgb(c.r, c.g, c.b));
        } else {
          mesh.colors.push_back(diffuse);
        }
      }
      // A mirroring node transform flips the winding; keep faces counter-clockwise from outside.
      const bool flip = M.topLeftCorner<3, 3>().determinant() * T.linear().determinant() < 0;
      for (unsigned f = 0; f < am->mNumFaces; ++f) {
        const aiFace& face = am->mFaces[f];
        if (face.mNumIndices != 3) continue;
        std::array<std::uint32_t, 3> t{base + face.mIndices[0], base + face.mIndices[1],
                                       base + face.mIndices[2]};
        if (flip) std::swap(t[1], t[2]);
        mesh.triangles.push_back(t);
        mesh.triangle_object.push_back(id);
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], local);
  };
  visit(scene->mRootNode, aiMatrix4x4());
  if (mesh.triangles.empty()) throw InvalidArgument(filename + ": the scene holds no triangles");
  mesh.validate(filename);
  return mesh;
}

}  // namespace aonav::sim
