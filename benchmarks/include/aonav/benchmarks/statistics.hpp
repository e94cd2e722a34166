// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <vector>

namespace aonav::benchmarks {

using Clock = std::chrono::steady_clock;

/// Milliseconds of wall time since `t0`.
double msSince(Clock::time_point t0);

/// The sample at rank ceil(q n) of the sorted samples (q in (0, 1]; 0.5 the median, 0.95 the p95,
/// 1 the maximum); 0 for no samples.
double percentile(std::vector<double> samples, double q);

inline double median(std::vector<double> samples) { return percentile(std::move(samples), 0.5); }

}  // namespace aonav::benchmarks
