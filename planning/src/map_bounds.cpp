// SPDX-License-Identifier: Apache-2.0
#include "map_bounds.hpp"

#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::planning::internal {

namespace {

// A box inside the bounding box of the map's leaves, found in six descents of a few dozen nodes: for
// each face the walk keeps to the children on that face's side, down to a leaf.
void innerLeafBox(const octomap::OcTree& map, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  lo.setZero();
  hi.setZero();
  const octomap::OcTreeNode* root = map.getRoot();
  if (root == nullptr) return;
  const unsigned tree_depth = map.getTreeDepth();
  const long centre = 1L << (tree_depth - 1);  // OctoMap's tree_max_val: the key of coordinate 0
  for (unsigned axis = 0; axis < 3; ++axis) {
    for (const bool upper : {false, true}) {
      const octomap::OcTreeNode* node = root;
      long origin[3] = {0, 0, 0};
      unsigned depth = 0;
      while (depth < tree_depth && map.nodeHasChildren(node)) {
        const long half = 1L << (tree_depth - depth - 1);
        const unsigned bit = 1u << axis;
        int next = -1;
        for (unsigned c = 0; c < 8 && next < 0; ++c) {
          if (((c & bit) != 0) == upper && map.nodeChildExists(node, c)) next = static_cast<int>(c);
        }
        for (unsigned c = 0; c < 8 && next < 0; ++c) {
          if (map.nodeChildExists(node, c)) next = static_cast<int>(c);
        }
        const auto c = static_cast<unsigned>(next);  // an inner node has a child
        for (unsigned a = 0; a < 3; ++a) origin[a] += (c & (1u << a)) ? half : 0;
        node = map.getNodeChild(node, c);
        ++depth;
      }
      const long face = upper ? origin[axis] + (1L << (tree_depth - depth)) : origin[axis];
      (upper ? hi : lo)[axis] = static_cast<double>(face - centre) * map.getResolution();
    }
  }
}

void requireBounded(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                    const std::string& field) {
  if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) {
    std::ostringstream why;
    why << "outside the map's bounds grown by " << kMapMargin << " m ([" << lo.transpose() << "] to ["
        << hi.transpose() << "]): the map proves nothing there";
    throwInvalid(field, p.transpose(), why.str());
  }
}

}  // namespace

MapBounds::MapBounds(const octomap::OcTree& map) : map_(map) {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  if (map.size() > 0) innerLeafBox(map, lo, hi);
  // Shrunk by a nanometre: OctoMap's own faces (centre minus half size) may round differently.
  grow(lo.array() + 1e-9, hi.array() - 1e-9, inner_lo_, inner_hi_);
}

void MapBounds::grow(const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi, Eigen::Vector3d& out_lo,
                     Eigen::Vector3d& out_hi) const {
  const Eigen::Vector3d limit = Eigen::Vector3d::Constant(32767.0 * map_.getResolution());
  out_lo = (box_lo.array() - kMapMargin).max(-limit.array());
  out_hi = (box_hi.array() + kMapMargin).min(limit.array());
}

void MapBounds::requireCheckable(const Eigen::Vector3d& p, const std::string& field) const {
  if (!p.allFinite()) throwInvalid(field, p.transpose(), "not finite: no verdict is possible");
  if ((p.array() >= inner_lo_.array()).all() && (p.array() <= inner_hi_.array()).all()) return;
  std::call_once(bounds_once_, [this] {
    double x0 = 0, y0 = 0, z0 = 0, x1 = 0, y1 = 0, z1 = 0;
    if (map_.size() > 0) {
      map_.getMetricMin(x0, y0, z0);
      map_.getMetricMax(x1, y1, z1);
    }
    grow({x0, y0, z0}, {x1, y1, z1}, lo_, hi_);
  });
  requireBounded(p, lo_, hi_, field);
}

}  // namespace aonav::planning::internal
