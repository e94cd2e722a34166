// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/embree_renderer.hpp"
#include "aonav/sim/mesh_collision_oracle.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/nav_mesh.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// A loaded scene: mesh, renderer, navmesh and ground-truth collision oracle, built once and
/// shared (read-only) by environments and evaluators.
class Scene {
 public:
  /// `source` is a mesh file or "builtin:K" (the apartment generated from seed K).
  /// @throws InvalidArgument naming the source when it cannot be loaded.
  static std::shared_ptr<const Scene> load(const std::string& source, const MeshLoadParams& load = {},
                                           const NavMeshParams& navmesh = {}, int threads = 2);
  /// A scene from a mesh already in memory.
  Scene(std::string id, TriangleMesh mesh, const NavMeshParams& navmesh, int threads,
        std::optional<Apartment> apartment = std::nullopt);

  const std::string& id() const { return id_; }
  const TriangleMesh& mesh() const { return mesh_; }
  const EmbreeRenderer& renderer() const { return *renderer_; }
  const NavMesh& navmesh() const { return *navmesh_; }
  const MeshCollisionOracle& oracle() const { return *oracle_; }
  /// The room layout of generated apartments (nullptr for loaded meshes).
  const Apartment* apartment() const { return apartment_ ? &*apartment_ : nullptr; }
  /// True when object categories are semantic labels (generated scenes), not mesh names.
  bool labelled() const { return apartment_.has_value(); }
  /// p with z moved onto the mesh surface below it (searched from 0.3 m above to 0.5 m below).
  /// Recast quantises heights to its cell height; the executive and the safety layer need the true
  /// floor. Returns p unchanged when no surface is found.
  Eigen::Vector3d onSurface(const Eigen::Vector3d& p) const;
  /// A random point of the navmesh's main island, on the surface.
  Eigen::Vector3d randomNavigablePoint(std::mt19937& rng) const;
  /// A random navigable foot point with a uniformly random yaw.
  AgentPose randomAgentPose(std::mt19937& rng) const;
  /// Name of the room containing p ("kitchen"), or empty.
  std::string roomAt(const Eigen::Vector3d& p) const;

 private:
  std::string id_;
  TriangleMesh mesh_;
  std::unique_ptr<EmbreeRenderer> renderer_;
  std::unique_ptr<NavMesh> navmesh_;
  std::unique_ptr<MeshCollisionOracle> oracle_;
  std::optional<Apartment> apartment_;
};

/// Parses "builtin:K"; nullopt for anything else.
std::optional<unsigned> parseBuiltinScene(const std::string& source);

}  // namespace aonav::sim
