// SPDX-License-Identifier: Apache-2.0
#include "floor_height.hpp"

#include <algorithm>
#include <cmath>


namespace aonav::planning::internal {

std::optional<double> FloorHeight::top(const Eigen::Vector3d& p) const {
  const auto span = floorSpan(p);
  if (!span) return std::nullopt;
  return std::clamp(p.z(), span->floor.lo, span->floor.hi);
}

FootRange FloorHeight::stand(const Eigen::Vector3d& p) const {
  const auto span = floorSpan(p);
  if (!span) return {p.z(), p.z()};
  const bool within = p.z() >= span->floor.lo - kContactMargin - 1e-6 && p.z() <= span->floor.hi + 1e-6;
  if (span->level && within) return {p.z(), p.z()};
  return span->floor;
}

// nullopt without an occupied surface voxel in the foot's column within the band (or with the floor
// check off).
std::optional<FloorHeight::FloorSpan> FloorHeight::floorSpan(const Eigen::Vector3d& p) const {
  if (!params_.floor_check) return std::nullopt;
  const double band = params_.floor_band;
  octomap::OcTreeKey lo;
  octomap::OcTreeKey hi;
  if (!map_.coordToKeyChecked(p.x() - res_, p.y() - res_, p.z() - band, lo) ||
      !map_.coordToKeyChecked(p.x() + res_, p.y() + res_, p.z() + band, hi) || hi[2] + 1u > 0xFFFFu) {
    return std::nullopt;
  }
  // The answers of one check are kept: samples a voxel apart ask about the same columns.
  const octomap::OcTreeKey foot = map_.coordToKey(p.x(), p.y(), p.z());
  for (const auto& [k, v] : span_cache_) {
    if (k.x == foot[0] && k.y == foot[1] && k.z == p.z()) return v;
  }
  // The 3 x 3 columns around the foot over the band and one voxel above it (the voxel states, read
  // once per brick): 0 unobserved, 1 free, 2 occupied.
  const unsigned kz_count = hi[2] - lo[2] + 2u;
  octomap::OcTreeKey top = hi;
  top[2] = static_cast<octomap::key_type>(hi[2] + 1u);
  span_cells_.assign(9u * kz_count, 0);
  auto cell = [&](unsigned i, unsigned j, unsigned k) -> std::uint8_t& { return span_cells_[(i * 3u + j) * kz_count + k]; };
  voxels_.cover(lo, top);
  const unsigned ni = std::min(3u, static_cast<unsigned>(top[0] - lo[0]) + 1u);
  const unsigned nj = std::min(3u, static_cast<unsigned>(top[1] - lo[1]) + 1u);
  for (unsigned i = 0; i < ni; ++i) {
    for (unsigned j = 0; j < nj; ++j) {
      // Up a column, the brick changes only every 8 voxels.
      const VoxelStates::Brick* brick = nullptr;
      for (unsigned k = 0; k < kz_count; ++k) {
        const unsigned kx = lo[0] + i, ky = lo[1] + j, kz = lo[2] + k;
        if (brick == nullptr || (kz & VoxelStates::kBrickMask) == 0) brick = &voxels_.brickOf(kx, ky, kz);
        cell(i, j, k) = stateOf((*brick)[VoxelStates::indexInBrick(kx, ky, kz)]);
      }
    }
  }
  const unsigned fi = foot[0] - lo[0];
  const unsigned fj = foot[1] - lo[1];
  bool foot_has_floor = false;
  std::optional<double> highest;
  std::optional<double> lowest;
  for (unsigned i = 0; i < 3; ++i) {
    for (unsigned j = 0; j < 3; ++j) {
      std::optional<double> nearest;  // the column's surface nearest the foot
      for (unsigned k = kz_count - 1; k-- > 0;) {  // from the top; k + 1 is the voxel above
        if (cell(i, j, k) != 2 || cell(i, j, k + 1) == 2) continue;
        const double cz = map_.keyToCoord(static_cast<octomap::key_type>(lo[2] + k));
        if (std::fabs(cz - p.z()) + 0.5 * res_ > band + 1e-9) continue;  // wholly within the band
        const double face = cz + 0.5 * res_;
        if (!highest || face > *highest) highest = face;
        if (!nearest || std::fabs(face - p.z()) < std::fabs(*nearest - p.z()) - 1e-9) nearest = face;
      }
      if (!nearest) continue;
      foot_has_floor = foot_has_floor || (i == fi && j == fj);
      lowest = lowest ? std::min(*lowest, *nearest) : *nearest;
    }
  }
  std::optional<FloorSpan> span;
  if (foot_has_floor) span = FloorSpan{{*lowest - res_ + kContactMargin, *highest}, *highest - *lowest <= res_ + 1e-6};
  if (span_cache_.size() >= kSpanCacheSize) span_cache_.erase(span_cache_.begin());
  span_cache_.emplace_back(SpanKey{foot[0], foot[1], p.z()}, span);
  return span;
}

}  // namespace aonav::planning::internal
