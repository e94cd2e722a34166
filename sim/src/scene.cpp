// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/scene.hpp"

#include <cmath>
#include <random>

#include "aonav/common/errors.hpp"

namespace aonav::sim {

std::optional<unsigned> parseBuiltinScene(const std::string& source) {
  const std::string prefix = "builtin:";
  if (source.rfind(prefix, 0) != 0) return std::nullopt;
  const std::string number = source.substr(prefix.size());
  if (number.empty() || number.size() > 9 || number.find_first_not_of("0123456789") != std::string::npos) {
    throwInvalid("scene", source, "expected builtin:K with K a non-negative integer");
  }
  return static_cast<unsigned>(std::stoul(number));
}

Scene::Scene(std::string id, TriangleMesh mesh, const NavMeshParams& navmesh, int threads,
             std::optional<Apartment> apartment)
    : id_(std::move(id)), mesh_(std::move(mesh)), apartment_(std::move(apartment)) {
  renderer_ = std::make_unique<EmbreeRenderer>(mesh_, threads);
  navmesh_ = std::make_unique<NavMesh>(mesh_, navmesh);
  oracle_ = std::make_unique<MeshCollisionOracle>(mesh_);
}

std::shared_ptr<const Scene> Scene::load(const std::string& source, const MeshLoadParams& load,
                                         const NavMeshParams& navmesh, int threads) {
  if (const auto seed = parseBuiltinScene(source)) {
    ApartmentParams params;
    params.seed = *seed;
    Apartment apt = generateApartment(params);
    TriangleMesh mesh = toMesh(apt.scene);
    return std::make_shared<const Scene>(source, std::move(mesh), navmesh, threads, std::move(apt));
  }
  try {
    return std::make_shared<const Scene>(source, loadMesh(source, load), navmesh, threads);
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    if (what.rfind(source, 0) == 0) throw;
    throw InvalidArgument(source + ": " + what);
  }
}

Eigen::Vector3d Scene::onSurface(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d from = p + Eigen::Vector3d(0, 0, 0.3);
  const double t = renderer_->castRay(from, Eigen::Vector3d(0, 0, -1));
  if (!std::isfinite(t) || t > 0.8) return p;
  return {p.x(), p.y(), from.z() - t};
}

Eigen::Vector3d Scene::randomNavigablePoint(std::mt19937& rng) const {
  return onSurface(navmesh_->randomPoint(rng));
}

AgentPose Scene::randomAgentPose(std::mt19937& rng) const {
  AgentPose pose;
  pose.p_WB = randomNavigablePoint(rng);
  pose.yaw = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
  return pose;
}

std::string Scene::roomAt(const Eigen::Vector3d& p) const {
  if (apartment_) {
    const Room* room = apartment_->roomAt(p.head<2>());
    return room ? room->name : std::string();
  }
  return {};
}

}  // namespace aonav::sim
