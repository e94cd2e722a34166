// SPDX-License-Identifier: Apache-2.0
// writeMesh (aonav/sim/mesh_loader.hpp): a TriangleMesh out through assimp's OBJ exporter.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <assimp/Exporter.hpp>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/scene.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/sim/mesh_loader.hpp"

namespace aonav::sim {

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

}  // namespace aonav::sim
