// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/report.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdio>

#include "aonav/benchmarks/statistics.hpp"

namespace aonav::benchmarks {

namespace {

// Where formatTarget puts the verdicts (the longest target of `aonav bench` ends before it).
constexpr size_t kVerdictColumn = 104;

}  // namespace

const char* verdict(bool met) { return met ? "met" : "NOT MET"; }

std::string formatTarget(const Target& target) {
  std::string text = "  " + target.name + ": " + target.figure + " (target " + target.goal + ")";
  if (text.size() < kVerdictColumn) text.append(kVerdictColumn - text.size(), ' ');
  return text + " " + verdict(target.met);
}

bool absoluteFiguresComparable(double load_1m, unsigned hardware_threads) {
  return load_1m >= 0.0 && hardware_threads > 0 && load_1m <= 0.5 * static_cast<double>(hardware_threads);
}

std::string loadWarning(double load_1m, unsigned hardware_threads) {
  if (absoluteFiguresComparable(load_1m, hardware_threads)) return "";
  char buffer[256];
  if (load_1m < 0.0 || hardware_threads == 0) {
    std::snprintf(buffer, sizeof buffer, "the load average or the thread count is unknown");
  } else {
    std::snprintf(buffer, sizeof buffer, "load average %.2f at the start exceeds half of the %u hardware threads",
                  load_1m, hardware_threads);
  }
  return std::string("WARNING: ") + buffer +
         ": absolute figures are not comparable with an idle machine's (ratios against anchors measured in the "
         "same run still are)";
}

FlatRatio decisionFlatRatio(const std::vector<std::vector<double>>& walks_ms) {
  FlatRatio out;
  if (walks_ms.empty()) return out;
  size_t decisions = walks_ms.front().size();
  for (const auto& walk : walks_ms) decisions = std::min(decisions, walk.size());
  for (size_t k = 0; k < decisions; ++k) {
    std::vector<double> samples;
    for (const auto& walk : walks_ms) samples.push_back(walk[k]);
    out.decision_median_ms.push_back(median(samples));
  }
  if (decisions == 0) return out;
  out.cold_first_ms = out.decision_median_ms[0];
  const auto last_warm = static_cast<size_t>(kLastWarmBaselineDecision);
  if (decisions < last_warm) return out;
  const auto& m = out.decision_median_ms;
  const double baseline = median(std::vector<double>(m.begin() + 1, m.begin() + static_cast<std::ptrdiff_t>(last_warm)));
  if (baseline <= 0.0) return out;
  out.warm_baseline_ms = baseline;
  out.cold_first_ratio = out.cold_first_ms / baseline;
  for (size_t k = 1; k < decisions; ++k) {
    const double ratio = out.decision_median_ms[k] / baseline;
    if (out.worst_decision == 0 || ratio > out.ratio) {
      out.ratio = ratio;
      out.worst_decision = static_cast<int>(k) + 1;
    }
  }
  return out;
}

double episodesPerHourPerCore(int episodes, double cpu_seconds) {
  return cpu_seconds > 0.0 ? 3600.0 * episodes / cpu_seconds : 0.0;
}

int busyShards(int cores, int machines, int scans) {
  if (cores <= 0 || machines <= 0 || scans <= 0) return 0;
  return static_cast<int>(std::min<long long>(static_cast<long long>(cores) * machines, scans));
}

double projectedWallHours(int episodes, double per_hour_per_core, int cores, int machines, int scans) {
  const double rate = per_hour_per_core * busyShards(cores, machines, scans);
  return rate > 0.0 ? episodes / rate : 0.0;
}

}  // namespace aonav::benchmarks
