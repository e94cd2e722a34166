// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_loader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>

#include <assimp/Exporter.hpp>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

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
