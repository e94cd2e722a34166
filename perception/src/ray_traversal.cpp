// SPDX-License-Identifier: Apache-2.0
#include "ray_traversal.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <thread>

namespace aonav::perception::internal {
namespace {

using octomap::OcTreeKey;

// Marks the voxels a ray passes, origin voxel included, end voxel excluded, with OctoMap's
// computeRayKeys arithmetic (Amanatides & Woo 1987 in OctoMap's float and double mix, and its
// stop when the ray passes beside the end voxel), so the free voxels are OctoMap's.
// kMerge: `marks` is the grid itself, whose other flags are kept.
template <bool kMerge>
void traverseRay(const octomap::OcTree& tree, const Eigen::Vector3d& origin_d,
                 const Eigen::Vector3d& end_d, const GridBox& box, uint8_t* marks) {
  const octomap::point3d origin(static_cast<float>(origin_d.x()), static_cast<float>(origin_d.y()),
                                static_cast<float>(origin_d.z()));
  const octomap::point3d end(static_cast<float>(end_d.x()), static_cast<float>(end_d.y()),
                             static_cast<float>(end_d.z()));
  const OcTreeKey k0 = tree.coordToKey(origin);
  const OcTreeKey k1 = tree.coordToKey(end);
  if (k0 == k1) return;
  octomap::point3d direction = end - origin;
  const float length = static_cast<float>(direction.norm());
  direction /= length;
  const double resolution = tree.getResolution();
  const std::array<ptrdiff_t, 3> stride{1, box.size[0],
                                        static_cast<ptrdiff_t>(box.size[0]) * box.size[1]};
  double t_max[3];
  double t_delta[3];
  ptrdiff_t step[3];
  int remaining[3];  // signed key distance to the end voxel along each axis's step
  for (int a = 0; a < 3; ++a) {
    const int sign = direction(a) > 0.0f ? 1 : (direction(a) < 0.0f ? -1 : 0);
    step[a] = sign * stride[a];
    remaining[a] = sign >= 0 ? k1[a] - k0[a] : k0[a] - k1[a];
    if (sign != 0) {
      double border = tree.keyToCoord(k0[a]);
      border += static_cast<float>(sign * resolution * 0.5);
      t_max[a] = (border - origin(a)) / direction(a);
      t_delta[a] = resolution / std::fabs(direction(a));
    } else {
      t_max[a] = std::numeric_limits<double>::max();
      t_delta[a] = std::numeric_limits<double>::max();
    }
  }
  // The key equals the end key when no axis has any distance left; `left` sums them.
  int left = std::abs(remaining[0]) + std::abs(remaining[1]) + std::abs(remaining[2]);
  auto mark = [&](size_t i) {
    if (kMerge) {
      marks[i] |= kFree;
    } else {
      marks[i] = kFree;
    }
  };
  size_t index = box.index(k0);
  mark(index);
  const double len = length;
  // Far from the end voxel the ray cannot have passed it: the voxel holding the point at the
  // ray's length is the end voxel or, by rounding, one of its neighbours (key distance <= 3), and
  // no axis overshoots before that, so each step brings the key one closer. Those steps run with
  // the state in registers.
  if (left > 3) {
    double tx = t_max[0], ty = t_max[1], tz = t_max[2];
    const double dx = t_delta[0], dy = t_delta[1], dz = t_delta[2];
    const ptrdiff_t sx = step[0], sy = step[1], sz = step[2];
    int nx = 0, ny = 0, nz = 0;
    for (int i = left - 3; i > 0; --i) {
      // The same axis as the loop below picks: x, else y, else z.
      const bool x_before_y = tx < ty;
      if (x_before_y && tx < tz) {
        index += sx;
        tx += dx;
        ++nx;
      } else if (!x_before_y && ty < tz) {
        index += sy;
        ty += dy;
        ++ny;
      } else {
        index += sz;
        tz += dz;
        ++nz;
      }
      mark(index);
    }
    t_max[0] = tx;
    t_max[1] = ty;
    t_max[2] = tz;
    remaining[0] -= nx;
    remaining[1] -= ny;
    remaining[2] -= nz;
    left = std::abs(remaining[0]) + std::abs(remaining[1]) + std::abs(remaining[2]);
  }
  while (true) {
    int dim;
    if (t_max[0] < t_max[1]) {
      dim = t_max[0] < t_max[2] ? 0 : 2;
    } else {
      dim = t_max[1] < t_max[2] ? 1 : 2;
    }
    index += step[dim];
    t_max[dim] += t_delta[dim];
    left += remaining[dim] > 0 ? -1 : 1;
    --remaining[dim];
    if (left == 0) break;  // the end voxel
    // Passed beside the end voxel (rounding): OctoMap stops here.
    if (std::min(std::min(t_max[0], t_max[1]), t_max[2]) > len) break;
    mark(index);
  }
}

}  // namespace

void RayTraversal::markAll(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& ends,
                           const GridBox& box, int max_threads, std::vector<uint8_t>& grid) {
  const int threads =
      static_cast<int>(std::min<size_t>(static_cast<size_t>(max_threads),
                                        std::max<size_t>(1, ends.size() / 4096)));
  thread_marks_.resize(static_cast<size_t>(std::max(0, threads - 1)));
  for (auto& marks : thread_marks_) marks.assign(box.cells(), 0);
  // Thread 0 marks the grid itself; the others mark their own grids, merged afterwards, so no
  // byte is written by two threads.
  auto work = [&](int t) {
    if (t == 0) {
      for (size_t i = 0; i < ends.size(); i += static_cast<size_t>(threads)) {
        traverseRay<true>(tree_, origin, ends[i], box, grid.data());
      }
    } else {
      uint8_t* marks = thread_marks_[static_cast<size_t>(t - 1)].data();
      for (size_t i = static_cast<size_t>(t); i < ends.size(); i += static_cast<size_t>(threads)) {
        traverseRay<false>(tree_, origin, ends[i], box, marks);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
  for (const auto& marks : thread_marks_) {
    for (size_t i = 0; i < marks.size(); ++i) grid[i] |= marks[i];
  }
}

}  // namespace aonav::perception::internal
