// SPDX-License-Identifier: Apache-2.0
#pragma once

// How `aonav bench` judges and states its figures: the targets' verdicts, whether the machine was
// quiet enough for absolute times to mean anything, the flatness of decisions along a route, and the
// throughput projection. Pure functions of the figures (nothing here measures), so each is tested.

#include <string>
#include <vector>

#include "aonav/benchmarks/measurements.hpp"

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

/// The warm baseline of decisionFlatRatio: decisions 2 .. this one.
inline constexpr int kLastWarmBaselineDecision = 5;

/// The flatness of decision times along one route walked R times (each walk on a new map, the same
/// poses): m_k is the median over the R walks of decision k's time. Decision 1 runs on a new, cold
/// builder (its map update pays for allocation, its proposal step sees fewer candidates), so it is no
/// baseline for growth with the map: the baseline is warm, the median of m_2 .. m_5, and the flat
/// ratio is the largest m_k / baseline over k = 2..K (K the shortest walk), so at least 1.0. A
/// scheduler hiccup lands on one walk and is outvoted at R >= 3 (at R = 2 the median is the smaller
/// time, so one hiccup is dropped too); growth with the map shows in every walk and stays. Decision
/// 1 is reported beside it, as cold_first_ms and its ratio to the baseline.
struct FlatRatio {
  double ratio = 0.0;                      ///< max_k m_k / warm_baseline_ms (0 without a baseline)
  int worst_decision = 0;                  ///< the k of that maximum (1-based; 0 when none)
  double warm_baseline_ms = 0.0;           ///< median of m_2 .. m_5 (0 when K < 5 or it is <= 0)
  double cold_first_ms = 0.0;              ///< m_1, the decision on a new map (0 without decisions)
  double cold_first_ratio = 0.0;           ///< m_1 / warm_baseline_ms (0 without a baseline)
  std::vector<double> decision_median_ms;  ///< m_1 .. m_K
};

/// `walks_ms[r][k - 1]` is decision k's time in walk r (ms).
FlatRatio decisionFlatRatio(const std::vector<std::vector<double>>& walks_ms);

/// Equal-work probes (DecisionFigures::probes) as a series: per decision k, the median over the walks
/// of each probe's times, and the largest ratio of a later probe to the first (after decision 1),
/// for the total, the map update and the proposal step each (each its own maximum, over k > 1).
/// What a decision costs for the map's size alone, where the work was the same (Point::same_work).
struct EqualWorkSeries {
  struct Point {
    int after_decision = 0;
    double map_ms = 0.0;
    double proposal_ms = 0.0;
    double total_ms = 0.0;
    size_t map_leaves = 0;  ///< median over the walks
    int walks = 0;          ///< probes at this k
    /// Of them, those whose work (EqualWorkProbe::work) equals their walk's probe after decision 1:
    /// where it differs, the map changed the verdicts or repairs, not only its size.
    int same_work = 0;
    DecisionWork work;  ///< what the first walk's probe at this k did
  };
  std::vector<Point> points;  ///< by after_decision, ascending
  double baseline_ms = 0.0;   ///< total_ms of the probe after decision 1 (0 without one)
  double ratio = 0.0;         ///< max over later points of total_ms / baseline_ms (0 without them)
  double map_ratio = 0.0;
  double proposal_ratio = 0.0;
  /// Every probe did the work of its walk's probe after decision 1 (and there is one): only then
  /// do the ratios compare equal work.
  bool same_work = false;
  /// The probes after decision 1 did the work of the route's own decision 1 (`route_first`): the
  /// replay is the decision it stands for.
  bool matches_route = false;
};

EqualWorkSeries equalWorkSeries(const std::vector<EqualWorkProbe>& probes, const DecisionWork& route_first = {});

/// Episodes per hour per core from `episodes` run in `cpu_seconds` of CPU time (user + system, all
/// threads); 0 when cpu_seconds <= 0.
double episodesPerHourPerCore(int episodes, double cpu_seconds);

/// The shard processes that have work when `machines` machines of `cores` cores each run one
/// `--shard i/(cores * machines)` process per core over a split of `scans` scans: --shard gives
/// whole scans to shards (sim::shardEpisodesByScene), so min(cores * machines, scans); 0 when any
/// count is not positive.
int busyShards(int cores, int machines, int scans);

/// Wall hours to run `episodes` of `scans` scans at `per_hour_per_core` on `machines` machines of
/// `cores` cores each: episodes / (per_hour_per_core * busyShards(cores, machines, scans)). It
/// assumes scans of equal size; scans are not, and the shard holding the largest scan bounds the
/// wall time, so this is a lower bound. 0 when the rate is not positive.
double projectedWallHours(int episodes, double per_hour_per_core, int cores, int machines, int scans);

}  // namespace aonav::benchmarks
