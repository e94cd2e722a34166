// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/mesh_collision_oracle.hpp"

#include <cmath>

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>

namespace aonav::sim {

struct MeshCollisionOracle::Impl {
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> model;

  bool collides(const fcl::CollisionGeometryd& shape, const fcl::Transform3d& X) const {
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(model.get(), fcl::Transform3d::Identity(), &shape, X, request, result);
    return result.isCollision();
  }

  bool piece(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double z_lo, double z_hi,
             double r) const {
    const double h = z_hi - z_lo;
    const double zc = 0.5 * (z_lo + z_hi);
    const fcl::Cylinderd cylinder(r, h);
    fcl::Transform3d X = fcl::Transform3d::Identity();
    X.translation() = Eigen::Vector3d(a.x(), a.y(), zc);
    if (collides(cylinder, X)) return true;
    const Eigen::Vector2d d = (b - a).head<2>();
    if (d.norm() < 1e-9) return false;
    X.translation() = Eigen::Vector3d(b.x(), b.y(), zc);
    if (collides(cylinder, X)) return true;
    const fcl::Boxd box(d.norm(), 2 * r, h);
    X.linear() = Eigen::AngleAxisd(std::atan2(d.y(), d.x()), Eigen::Vector3d::UnitZ()).matrix();
    X.translation() = Eigen::Vector3d(0.5 * (a.x() + b.x()), 0.5 * (a.y() + b.y()), zc);
    return collides(box, X);
  }
};

MeshCollisionOracle::MeshCollisionOracle(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  mesh.validate("scene mesh");
  std::vector<Eigen::Vector3d> points;
  points.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) points.push_back(v.cast<double>());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
  impl_->model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  impl_->model->beginModel();
  impl_->model->addSubModel(points, triangles);
  impl_->model->endModel();
}

MeshCollisionOracle::~MeshCollisionOracle() = default;

bool MeshCollisionOracle::collidesAt(const Eigen::Vector3d& p, const OracleRobot& robot) const {
  return impl_->piece(p, p, p.z() + robot.bottom, p.z() + robot.top, robot.radius);
}

bool MeshCollisionOracle::sweepCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                        const OracleRobot& robot) const {
  const int pieces = std::max(1, static_cast<int>(std::ceil(std::fabs(b.z() - a.z()) / 0.02 - 1e-9)));
  for (int i = 0; i < pieces; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / pieces);
    const Eigen::Vector3d q = a + (b - a) * (static_cast<double>(i + 1) / pieces);
    if (impl_->piece(p, q, std::min(p.z(), q.z()) + robot.bottom, std::max(p.z(), q.z()) + robot.top,
                     robot.radius)) {
      return true;
    }
  }
  return false;
}

bool MeshCollisionOracle::pathCollides(const Path3& path, const OracleRobot& robot) const {
  if (path.size() == 1) return collidesAt(path[0], robot);
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (sweepCollides(path[i], path[i + 1], robot)) return true;
  }
  return false;
}

}  // namespace aonav::sim
