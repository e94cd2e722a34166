// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/report.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <optional>

#include "aonav/benchmarks/statistics.hpp"

namespace aonav::benchmarks {

namespace {

// Where formatTarget puts the verdicts (the longest target of `aonav bench` ends before it).
constexpr size_t kVerdictColumn = 124;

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

EqualWorkSeries equalWorkSeries(const std::vector<EqualWorkProbe>& probes, const DecisionWork& route_first) {
  EqualWorkSeries out;
  std::vector<int> ks;
  for (const EqualWorkProbe& p : probes) ks.push_back(p.after_decision);
  std::sort(ks.begin(), ks.end());
  ks.erase(std::unique(ks.begin(), ks.end()), ks.end());
  auto firstOf = [&](int walk) -> const EqualWorkProbe* {
    for (const EqualWorkProbe& p : probes) {
      if (p.walk == walk && p.after_decision == 1) return &p;
    }
    return nullptr;
  };
  for (const int k : ks) {
    std::vector<double> map, proposal, total, leaves;
    int same = 0;
    std::optional<DecisionWork> work;
    for (const EqualWorkProbe& p : probes) {
      if (p.after_decision != k) continue;
      if (!work) work = p.work;
      map.push_back(p.map_ms);
      proposal.push_back(p.proposal_ms);
      total.push_back(p.total_ms);
      leaves.push_back(static_cast<double>(p.map_leaves));
      const EqualWorkProbe* first = firstOf(p.walk);
      same += first != nullptr && first->work == p.work;
    }
    out.points.push_back({k, median(map), median(proposal), median(total), static_cast<size_t>(median(leaves)),
                          static_cast<int>(map.size()), same, work.value_or(DecisionWork{})});
  }
  if (out.points.empty() || out.points.front().after_decision != 1) return out;
  const EqualWorkSeries::Point& first = out.points.front();
  out.same_work = true;
  for (const EqualWorkSeries::Point& p : out.points) out.same_work = out.same_work && p.same_work == p.walks;
  out.matches_route = true;
  for (const EqualWorkProbe& p : probes) {
    if (p.after_decision == 1) out.matches_route = out.matches_route && p.work == route_first;
  }
  out.baseline_ms = first.total_ms;
  for (size_t i = 1; i < out.points.size(); ++i) {
    const EqualWorkSeries::Point& p = out.points[i];
    if (first.total_ms > 0.0) out.ratio = std::max(out.ratio, p.total_ms / first.total_ms);
    if (first.map_ms > 0.0) out.map_ratio = std::max(out.map_ratio, p.map_ms / first.map_ms);
    if (first.proposal_ms > 0.0) out.proposal_ratio = std::max(out.proposal_ratio, p.proposal_ms / first.proposal_ms);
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
