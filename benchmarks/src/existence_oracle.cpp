// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/existence_oracle.hpp"

#include <algorithm>
#include <cmath>
#include <queue>

#include "aonav/common/errors.hpp"

namespace aonav::benchmarks {

void ExistenceOracleParams::validate() const {
  requireParam(std::isfinite(cell) && cell >= 0.01 && cell <= 1.0, "oracle.cell", cell, "must be in [0.01, 1] m");
  requireParam(std::isfinite(search_margin) && search_margin >= 0.0 && search_margin <= 20.0, "oracle.search_margin",
               search_margin, "must be in [0, 20] m");
}

GridExistenceOracle::GridExistenceOracle(const planning::PathValidator& validator, const ExistenceOracleParams& params)
    : validator_(validator), params_(params) {
  params_.validate();
}

std::optional<Path3> GridExistenceOracle::findPath(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  if (!validator_.isPointFree(a) || !validator_.isPointFree(b)) return std::nullopt;
  const double h = params_.cell;
  if ((b - a).head<2>().norm() <= h && validator_.isSegmentFree(a, b)) return Path3{a, b};
  // Lattice nodes a + h (i, j) with (i, j) in [i0, i1] x [j0, j1]: the span's box grown by the margin.
  const Eigen::Vector2d lo = a.head<2>().cwiseMin(b.head<2>()).array() - params_.search_margin;
  const Eigen::Vector2d hi = a.head<2>().cwiseMax(b.head<2>()).array() + params_.search_margin;
  const int i0 = static_cast<int>(std::ceil((lo.x() - a.x()) / h)), i1 = static_cast<int>(std::floor((hi.x() - a.x()) / h));
  const int j0 = static_cast<int>(std::ceil((lo.y() - a.y()) / h)), j1 = static_cast<int>(std::floor((hi.y() - a.y()) / h));
  const int nx = i1 - i0 + 1, ny = j1 - j0 + 1;
  auto index = [&](int i, int j) { return static_cast<size_t>(i - i0) * static_cast<size_t>(ny) + (j - j0); };
  auto node = [&](int i, int j) { return Eigen::Vector3d(a.x() + i * h, a.y() + j * h, a.z()); };
  // 0 not yet looked at, 1 reached, 2 the disc cannot stand there, 3 standable, not yet reached.
  std::vector<char> state(static_cast<size_t>(nx) * ny, 0);
  std::vector<size_t> parent(state.size(), 0);
  std::queue<std::pair<int, int>> open;
  state[index(0, 0)] = 1;
  open.push({0, 0});
  while (!open.empty()) {
    const auto [i, j] = open.front();
    open.pop();
    const Eigen::Vector3d p = node(i, j);
    if ((b - p).head<2>().norm() <= h && validator_.isSegmentFree(p, b)) {
      Path3 path{b};
      for (size_t k = index(i, j);; k = parent[k]) {
        const int ki = static_cast<int>(k / ny) + i0, kj = static_cast<int>(k % ny) + j0;
        path.push_back(node(ki, kj));
        if (ki == 0 && kj == 0) break;
      }
      std::reverse(path.begin(), path.end());
      path.front() = a;
      return path;
    }
    for (int di = -1; di <= 1; ++di) {
      for (int dj = -1; dj <= 1; ++dj) {
        const int ni = i + di, nj = j + dj;
        if ((di == 0 && dj == 0) || ni < i0 || ni > i1 || nj < j0 || nj > j1) continue;
        char& s = state[index(ni, nj)];
        if (s == 1) continue;
        const Eigen::Vector3d q = node(ni, nj);
        if (s == 0) s = validator_.isPointFree(q) ? 3 : 2;
        if (s == 2 || !validator_.isSegmentFree(p, q)) continue;
        s = 1;
        parent[index(ni, nj)] = index(i, j);
        open.push({ni, nj});
      }
    }
  }
  return std::nullopt;
}

}  // namespace aonav::benchmarks
