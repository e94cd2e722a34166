// SPDX-License-Identifier: Apache-2.0
#pragma once

// How `aonav bench` judges and states its figures: the targets' verdicts, whether the machine was
// quiet enough for absolute times to mean anything, the flatness of decisions along a route, and the
// throughput projection. Pure functions of the figures (nothing here measures), so each is tested.

#include <string>
#include <vector>

namespace aonav::benchmarks {

/// "met" or "NOT MET".
const char* verdict(bool met);

/// One target of issue 24 beside the figure measured for it.
struct Target {
  std::string name;    ///< what is measured, e.g. "map update 4x512^2, 1 thread, warm vs OctoMap"
  std::string goal;    ///< the target, e.g. ">= 30x"
  std::string figure;  ///< the figure measured, e.g. "13.9x"
  bool met = false;
};

/// "  <name>: <figure> (target <goal>)" padded to a column, then "met" or "NOT MET".
std::string formatTarget(const Target& target);

/// Whether absolute times measured when the 1-minute load average was `load_1m` on a machine of
/// `hardware_threads` are comparable with an idle machine's: the load is known (>= 0), the thread
/// count is known (> 0) and the load is at most half the threads. Above that, other processes hold
/// cores the measurement wanted; ratios against anchors run interleaved in the same process still
/// compare, absolute times do not.
bool absoluteFiguresComparable(double load_1m, unsigned hardware_threads);

/// The warning `aonav bench` prints when absoluteFiguresComparable is false ("" when it is true).
std::string loadWarning(double load_1m, unsigned hardware_threads);

/// The flatness of decision times along one route walked R times (each walk on a new map, the same
/// poses): m_k is the median over the R walks of decision k's time, and the flat ratio is the largest
/// m_k / m_1 over k = 2..K (K the shortest walk). A scheduler hiccup lands on one walk and is
/// outvoted at R >= 3 (at R = 2 the median is the smaller time, so one hiccup is dropped too);
/// growth with the map shows in every walk and stays. 1.0 means no decision costs more than the first.
struct FlatRatio {
  double ratio = 0.0;                      ///< max_k m_k / m_1 (0 without two decisions or m_1 <= 0)
  int worst_decision = 0;                  ///< the k of that maximum (1-based; 0 when none)
  std::vector<double> decision_median_ms;  ///< m_1 .. m_K
};

/// `walks_ms[r][k - 1]` is decision k's time in walk r (ms).
FlatRatio decisionFlatRatio(const std::vector<std::vector<double>>& walks_ms);

/// Episodes per hour per core from `episodes` run in `cpu_seconds` of CPU time (user + system, all
/// threads); 0 when cpu_seconds <= 0.
double episodesPerHourPerCore(int episodes, double cpu_seconds);

/// Wall hours to run `episodes` at `per_hour_per_core` on `machines` machines of `cores` cores each,
/// every core busy (one `--shard i/(cores * machines)` process per core):
/// episodes / (per_hour_per_core * cores * machines). 0 when the rate is not positive.
double projectedWallHours(int episodes, double per_hour_per_core, int cores, int machines);

}  // namespace aonav::benchmarks
