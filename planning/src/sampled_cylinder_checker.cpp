// SPDX-License-Identifier: Apache-2.0
// The reference the exact sweep is measured against: FCL cylinders sampled along a segment.
#include <algorithm>
#include <atomic>
#include <cmath>

#include <fcl/geometry/shape/cylinder.h>

#include "aonav/common/errors.hpp"
#include "aonav/planning/path_validator.hpp"
#include "fcl_octree.hpp"

namespace aonav::planning {

using internal::collides;
using internal::Transform;

struct SampledCylinderChecker::Impl {
  std::shared_ptr<const octomap::OcTree> map;
  std::shared_ptr<fcl::OcTreed> fcl_tree;
  RobotShape robot;
  double spacing;
  mutable std::atomic<size_t> calls{0};
};

SampledCylinderChecker::SampledCylinderChecker(std::shared_ptr<const octomap::OcTree> map,
                                               const RobotShape& robot, double spacing)
    : impl_(std::make_unique<Impl>()) {
  robot.validate();
  requireParam(std::isfinite(spacing) && spacing > 0.0, "spacing", spacing, "must be > 0 m");
  if (!map) throw InvalidArgument("map: null map given to SampledCylinderChecker");
  impl_->fcl_tree = internal::makeFclTree(map);
  impl_->map = std::move(map);
  impl_->robot = robot;
  impl_->spacing = spacing;
}

SampledCylinderChecker::~SampledCylinderChecker() = default;

bool SampledCylinderChecker::segmentCollides(const Eigen::Vector3d& a,
                                             const Eigen::Vector3d& b) const {
  if (!a.allFinite() || !b.allFinite()) throwInvalid("segment", (b - a).transpose(), "not finite");
  const double h = impl_->robot.checkedTop() - impl_->robot.checkedBottom();
  const fcl::Cylinderd cylinder(impl_->robot.checkedRadius(), h);
  const int samples = std::max(1, static_cast<int>(std::ceil((b - a).norm() / impl_->spacing)));
  for (int i = 0; i <= samples; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / samples);
    Transform X = Transform::Identity();
    X.translation() = p + Eigen::Vector3d(0, 0, impl_->robot.checkedBottom() + 0.5 * h);
    if (collides(*impl_->fcl_tree, cylinder, X, impl_->calls)) return true;
  }
  return false;
}

}  // namespace aonav::planning
