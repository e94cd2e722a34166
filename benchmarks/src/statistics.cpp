// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/statistics.hpp"

#include <algorithm>
#include <cmath>

namespace aonav::benchmarks {

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double percentile(std::vector<double> samples, double q) {
  if (samples.empty()) return 0.0;
  std::sort(samples.begin(), samples.end());
  const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(samples.size())));
  return samples[std::min(std::max<size_t>(rank, 1), samples.size()) - 1];
}

}  // namespace aonav::benchmarks
