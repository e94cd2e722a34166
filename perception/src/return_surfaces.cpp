// SPDX-License-Identifier: Apache-2.0
#include "return_surfaces.hpp"

namespace aonav::perception::internal {

void recordEvidence(const std::vector<octomap::OcTreeKey>& hit_keys,
                    const std::vector<SubVoxelEvidence::Box>& hit_boxes, const octomap::OcTree& tree,
                    ViewEvidence& view) {
  const double res = tree.getResolution();
  // The low corner of a voxel (W).
  auto voxelLow = [&](const octomap::OcTreeKey& k) {
    const octomap::point3d c = tree.keyToCoord(k);
    return Eigen::Vector3f(static_cast<float>(c.x() - 0.5 * res), static_cast<float>(c.y() - 0.5 * res),
                           static_cast<float>(c.z() - 0.5 * res));
  };
  auto add = [&view](const octomap::OcTreeKey& k, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, bool partial,
                     bool own) {
    const auto [it, inserted] = view.try_emplace(k, VoxelAccount{SubVoxelEvidence::Box{lo, hi, partial}, own});
    if (inserted) return;
    SubVoxelEvidence::Box& b = it->second.box;
    b.lo = b.lo.cwiseMin(lo);
    b.hi = b.hi.cwiseMax(hi);
    b.partial = b.partial || partial;
    it->second.own = it->second.own || own;
  };
  for (size_t j = 0; j < hit_keys.size() && j < hit_boxes.size(); ++j) {
    const octomap::OcTreeKey& own = hit_keys[j];
    const SubVoxelEvidence::Box& b = hit_boxes[j];
    bool whole_own = false;
    int lo_key[3], hi_key[3];
    for (int a = 0; a < 3; ++a) {
      lo_key[a] = own[a];
      hi_key[a] = own[a];
      if (!std::isfinite(b.lo[a]) || !std::isfinite(b.hi[a])) continue;
      const double c = tree.keyToCoord(own[a]);
      const int below = static_cast<int>(std::ceil((c - 0.5 * res - b.lo[a]) / res - 1e-9));
      const int above = static_cast<int>(std::ceil((b.hi[a] - c - 0.5 * res) / res - 1e-9));
      lo_key[a] = std::max(0, lo_key[a] - std::clamp(below, 0, kMaxSpill));
      hi_key[a] = std::min(65535, hi_key[a] + std::clamp(above, 0, kMaxSpill));
      // A box reaching further than that: its own voxel counts whole (fail closed).
      if (below > kMaxSpill || above > kMaxSpill) whole_own = true;
    }
    // It bounds nothing in its voxel: the whole voxel, and a partial account (it vouches for nothing).
    if (whole_own) {
      const Eigen::Vector3f lo = voxelLow(own);
      add(own, lo, lo.array() + static_cast<float>(res), true, true);
    }
    for (int kx = lo_key[0]; kx <= hi_key[0]; ++kx) {
      for (int ky = lo_key[1]; ky <= hi_key[1]; ++ky) {
        for (int kz = lo_key[2]; kz <= hi_key[2]; ++kz) {
          const octomap::OcTreeKey k(static_cast<octomap::key_type>(kx), static_cast<octomap::key_type>(ky),
                                     static_cast<octomap::key_type>(kz));
          const Eigen::Vector3f lo = voxelLow(k);
          const Eigen::Vector3f hi = lo.array() + static_cast<float>(res);
          const Eigen::Vector3f clipped_lo = b.lo.cwiseMax(lo), clipped_hi = b.hi.cwiseMin(hi);
          if ((clipped_lo.array() > clipped_hi.array()).any()) continue;
          add(k, clipped_lo, clipped_hi, b.partial, k == own);
        }
      }
    }
  }
}

void joinView(const ViewEvidence& view, SubVoxelEvidence& evidence) {
  for (const auto& [k, account] : view) evidence.join(k[0], k[1], k[2], account.box, account.own);
}

}  // namespace aonav::perception::internal
