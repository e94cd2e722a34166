// SPDX-License-Identifier: Apache-2.0
#pragma once

// FCL's view of an OctoMap, shared by the exact sweep (swept_volume.cpp) and the sampled reference
// checker (sampled_cylinder_checker.cpp).

#include <atomic>
#include <cstddef>
#include <memory>

#include <fcl/geometry/octree/octree.h>
#include <octomap/OcTree.h>

namespace aonav::planning::internal {

using Transform = fcl::Transform3d;

// FCL's octree of `map`, with "free" meaning exactly "not occupied".
std::shared_ptr<fcl::OcTreed> makeFclTree(const std::shared_ptr<const octomap::OcTree>& map);

// One FCL collide() of `shape` at X_WS against the octree, counted in `counter`.
bool collides(const fcl::OcTreed& tree, const fcl::CollisionGeometryd& shape, const Transform& X_WS,
              std::atomic<size_t>& counter);

}  // namespace aonav::planning::internal
