// SPDX-License-Identifier: Apache-2.0
#include "floor_support.hpp"

#include <algorithm>
#include <cmath>

namespace aonav::planning::internal {

Floor FloorSupport::at(const Eigen::Vector3d& p) const {
  if (!params_.floor_check) return Floor::kSupported;
  const double reach = params_.robot.radius + res_;
  const double band = params_.floor_band;
  const double half = 0.5 * res_;
  FloorBox& box = box_;
  if (!map_.coordToKeyChecked(p.x() - reach, p.y() - reach, p.z() - band - half, box.lo) ||
      !map_.coordToKeyChecked(p.x() + reach, p.y() + reach, p.z() + band + half, box.hi)) {
    return params_.unknown == UnknownSpace::kFree ? Floor::kSupported : Floor::kUnknown;
  }
  const unsigned nx = box.hi[0] - box.lo[0] + 1u;
  const unsigned ny = box.hi[1] - box.lo[1] + 1u;
  const unsigned nz = box.hi[2] - box.lo[2] + 1u;
  // Columns: 0 not asked about, 1 asked and no floor seen yet, 2 holds floor. Strictly nearer than
  // the reach: a column whose square lies exactly a reach away is not asked about.
  box.column.assign(static_cast<size_t>(nx) * ny, 0);
  box.forbidden.assign(static_cast<size_t>(nx) * ny, 0);
  box.cx.resize(nx);
  box.cy.resize(ny);
  for (unsigned i = 0; i < nx; ++i) box.cx[i] = map_.keyToCoord(static_cast<octomap::key_type>(box.lo[0] + i));
  for (unsigned j = 0; j < ny; ++j) box.cy[j] = map_.keyToCoord(static_cast<octomap::key_type>(box.lo[1] + j));
  for (unsigned i = 0; i < nx; ++i) {
    const double near_x = std::max(0.0, std::fabs(box.cx[i] - p.x()) - half);
    for (unsigned j = 0; j < ny; ++j) {
      const double near_y = std::max(0.0, std::fabs(box.cy[j] - p.y()) - half);
      if (near_x * near_x + near_y * near_y < reach * reach - 1e-12) box.column[i * ny + j] = 1;
    }
  }
  // Heights: 0 wholly outside the band, 1 overlapping it, 2 wholly inside it. Voxel centres are
  // OctoMap's float coordinates (keyToCoord of a key).
  box.z_band.assign(nz, 0);
  box.cz.resize(nz);
  for (unsigned k = 0; k < nz; ++k) {
    const float cz = static_cast<float>(map_.keyToCoord(static_cast<octomap::key_type>(box.lo[2] + k)));
    const double dz = std::fabs(cz - p.z());
    box.cz[k] = cz;
    if (dz - half > band) continue;
    box.z_band[k] = dz + half <= band + 1e-9 ? 2 : 1;
  }
  // Every voxel of the box, as the voxel states hold it; the stacks under the box's floor voxels
  // (overObservedFreeSpace) reach deepest + 2 voxels below it.
  const unsigned deepest = static_cast<unsigned>(std::ceil(params_.floor_band / res_)) + 1u;
  octomap::OcTreeKey cover_lo = box.lo;
  cover_lo[2] = static_cast<octomap::key_type>(box.lo[2] >= deepest + 2u ? box.lo[2] - deepest - 2u : 0u);
  voxels_.cover(cover_lo, box.hi);
  // A column is asked about its observed floor first, which decides it without asking the policy
  // about the unobserved voxels under it; only a column without observed floor looks at those
  // (forbidden, or floor the policy lets the robot assume). A column left without floor and with no
  // forbidden voxel is a gap: the answer then, whatever the other columns hold.
  for (unsigned kx = box.lo[0]; kx <= box.hi[0]; ++kx) {
    const unsigned i = kx - box.lo[0];
    for (unsigned ky = box.lo[1]; ky <= box.hi[1]; ++ky) {
      const unsigned j = ky - box.lo[1];
      std::uint8_t& column = box.column[i * ny + j];
      if (column != 1) continue;  // not asked about
      for (unsigned kz = box.lo[2]; kz <= box.hi[2]; ++kz) {
        // Occupied floor wholly inside the band, unless it hangs over observed free space: a
        // sliver of a wall's face at a pit's rim, seen by rays that went on below it.
        if (box.z_band[kz - box.lo[2]] == 2 && stateOf(voxels_.at(kx, ky, kz)) == kVoxelOccupied &&
            !overObservedFreeSpace(kx, ky, kz)) {
          column = 2;
          break;
        }
      }
      for (unsigned kz = box.lo[2]; kz <= box.hi[2] && column == 1; ++kz) {
        const unsigned k = kz - box.lo[2];
        const int height = box.z_band[k];
        if (height == 0 || stateOf(voxels_.at(kx, ky, kz)) != kVoxelUnknown) continue;
        if (unknown_.forbidsUnknown(floorVoxelCentre(i, j, k))) {
          box.forbidden[i * ny + j] = 1;
        } else if (height == 2) {
          // Unobserved floor the policy lets the robot assume (under blind_region: in the blind
          // region, also below a mouth seen through: a step down and a stairwell look alike there).
          column = 2;
        }
      }
      if (column == 1 && box.forbidden[i * ny + j] == 0) return Floor::kGap;
    }
  }
  // Every column still without floor holds a forbidden unobserved voxel (the others returned a gap).
  const bool unknown = std::find(box.column.begin(), box.column.end(), std::uint8_t{1}) != box.column.end();
  return unknown ? Floor::kUnknown : Floor::kSupported;
}

// The occupied voxels stacked from key (kx, ky, kz) down end over two observed free voxels: a
// wall's face hanging over space rays went through (a pit's rim seen from above), not a floor,
// which no ray passes under. One free voxel is not enough: a floor whose top lies on a voxel face
// can leave a ray's rounding free right under its hits. A stack deeper than the band counts.
bool FloorSupport::overObservedFreeSpace(unsigned kx, unsigned ky, unsigned kz) const {
  const unsigned deepest = static_cast<unsigned>(std::ceil(params_.floor_band / res_)) + 1u;
  auto state_at = [&](unsigned z) { return stateOf(voxels_.at(kx, ky, z)); };
  for (unsigned z = kz, steps = 0; z >= 2 && steps <= deepest; --z, ++steps) {
    const VoxelState below = state_at(z - 1);
    if (below == kVoxelUnknown) return false;  // unobserved under it: a floor seen from above
    if (below == kVoxelOccupied) continue;
    return state_at(z - 2) == kVoxelFree;
  }
  return false;
}

std::optional<std::pair<double, Floor>> FloorSupport::firstFailure(const Eigen::Vector3d& a,
                                                                   const Eigen::Vector3d& b) const {
  const double length = (b - a).head<2>().norm();
  const double spacing = 0.5 * params_.robot.radius;
  const int steps = std::max(1, static_cast<int>(std::ceil(length / spacing)));
  auto point = [&](double t) { return Eigen::Vector3d(a + (b - a) * t); };
  double previous = 0.0;
  for (int k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    const Floor f = at(point(t));
    if (f == Floor::kSupported) {
      previous = t;
      continue;
    }
    if (k == 0 || length < 1e-9) return std::make_pair(0.0, f);
    double lo = previous;
    double hi = t;
    Floor failure = f;
    while ((hi - lo) * length > params_.first_hit_tolerance) {
      const double mid = 0.5 * (lo + hi);
      const Floor m = at(point(mid));
      if (m == Floor::kSupported) {
        lo = mid;
      } else {
        hi = mid;
        failure = m;
      }
    }
    return std::make_pair(hi, failure);
  }
  return std::nullopt;
}

}  // namespace aonav::planning::internal
