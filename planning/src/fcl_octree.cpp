// SPDX-License-Identifier: Apache-2.0
#include "fcl_octree.hpp"

#include <algorithm>

#include <fcl/narrowphase/collision.h>

namespace aonav::planning::internal {

std::shared_ptr<fcl::OcTreed> makeFclTree(const std::shared_ptr<const octomap::OcTree>& map) {
  auto tree = std::make_shared<fcl::OcTreed>(map);
  // FCL calls a node free when its log-odds <= 0 and then skips the whole subtree, which would
  // hide occupied children when the occupancy threshold is below 0.5. Make "free" mean exactly
  // "not occupied" so that no node is uncertain and every occupied subtree is visited.
  tree->setOccupancyThres(map->getOccupancyThres());
  tree->setFreeThres(std::max(1e-9, map->getOccupancyThres() - 1e-6));
  return tree;
}

bool collides(const fcl::OcTreed& tree, const fcl::CollisionGeometryd& shape, const Transform& X_WS,
              std::atomic<size_t>& counter) {
  fcl::CollisionRequestd request;
  request.num_max_contacts = 1;
  request.enable_contact = false;
  fcl::CollisionResultd result;
  counter.fetch_add(1, std::memory_order_relaxed);
  fcl::collide(&tree, Transform::Identity(), &shape, X_WS, request, result);
  return result.isCollision();
}

}  // namespace aonav::planning::internal
