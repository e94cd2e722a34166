// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/statistics.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "aonav/benchmarks/report.hpp"

namespace aonav::benchmarks {
namespace {

TEST(Percentile, IsTheSampleAtRankCeilQnOfTheSortedSamples) {
  std::vector<double> twenty;
  for (int i = 20; i >= 1; --i) twenty.push_back(i);  // unsorted on purpose
  EXPECT_EQ(percentile(twenty, 0.95), 19.0);           // rank ceil(19) = 19
  EXPECT_EQ(percentile(twenty, 1.0), 20.0);
  EXPECT_EQ(percentile(twenty, 0.5), 10.0);
  EXPECT_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(percentile({5.0}, 0.01), 5.0);
  EXPECT_EQ(percentile({}, 0.5), 0.0);
}

// How `aonav bench` judges its figures (report.hpp; here beside the statistics they build on). Nothing
// is timed: the inputs are made-up times.

TEST(DecisionFlatRatio, IsTheLargestPerDecisionMedianOverTheWarmBaselineOfDecisionsTwoToFive) {
  // Three walks of seven decisions; decision 6 is 1.3x the warm decisions in two walks of three.
  const std::vector<std::vector<double>> walks = {
      {30.0, 10.0, 11.0, 10.0, 9.0, 13.0, 10.0},
      {32.0, 10.5, 10.0, 10.0, 9.5, 13.5, 10.0},
      {31.0, 10.0, 10.0, 10.0, 9.0, 11.0, 10.0},
  };
  const FlatRatio flat = decisionFlatRatio(walks);
  ASSERT_EQ(flat.decision_median_ms.size(), 7u);
  EXPECT_DOUBLE_EQ(flat.decision_median_ms[0], 31.0);
  EXPECT_DOUBLE_EQ(flat.decision_median_ms[1], 10.0);
  EXPECT_DOUBLE_EQ(flat.decision_median_ms[5], 13.0);
  // m_2 .. m_5 = 10, 10, 10, 9: their median (the lower of the middle two) is 10.
  EXPECT_DOUBLE_EQ(flat.warm_baseline_ms, 10.0);
  EXPECT_DOUBLE_EQ(flat.ratio, 1.3);
  EXPECT_EQ(flat.worst_decision, 6);
  // Decision 1, on a new builder, is reported beside it and is not the maximum.
  EXPECT_DOUBLE_EQ(flat.cold_first_ms, 31.0);
  EXPECT_DOUBLE_EQ(flat.cold_first_ratio, 3.1);
}

TEST(DecisionFlatRatio, ASlowColdFirstDecisionDoesNotHideGrowthAlongTheRoute) {
  // Decision 1 costs 3x a warm one (cold builder); later decisions grow to 1.25x the warm ones.
  // Over decision 1 they would look flat (0.42); over the warm baseline they are not.
  std::vector<std::vector<double>> walks(3);
  for (auto& walk : walks) {
    walk.push_back(60.0);
    for (int k = 2; k <= 100; ++k) walk.push_back(k <= 50 ? 20.0 : 25.0);
  }
  const FlatRatio flat = decisionFlatRatio(walks);
  EXPECT_DOUBLE_EQ(flat.warm_baseline_ms, 20.0);
  EXPECT_DOUBLE_EQ(flat.ratio, 1.25);
  EXPECT_GT(flat.ratio, 1.1) << "the target is missed";
  EXPECT_EQ(flat.worst_decision, 51);
  EXPECT_DOUBLE_EQ(flat.cold_first_ratio, 3.0);
  // Positive control: without the growth the route is flat, whatever decision 1 cost.
  for (auto& walk : walks) std::fill(walk.begin() + 1, walk.end(), 20.0);
  EXPECT_DOUBLE_EQ(decisionFlatRatio(walks).ratio, 1.0);
}

TEST(DecisionFlatRatio, OneHiccupInOneWalkIsOutvotedButGrowthInEveryWalkIsNot) {
  std::vector<std::vector<double>> flat_walks(3, std::vector<double>(100, 20.0));
  flat_walks[1][57] = 400.0;  // the scheduler took the core away once, in one walk
  flat_walks[2][2] = 400.0;   // and once in the baseline
  EXPECT_DOUBLE_EQ(decisionFlatRatio(flat_walks).ratio, 1.0);

  std::vector<std::vector<double>> growing(3);
  for (auto& walk : growing) {
    for (int k = 0; k < 100; ++k) walk.push_back(20.0 + 0.1 * k);  // grows with the map, every walk
  }
  growing[0][99] = 5.0;  // a fast outlier in one walk does not hide it either
  const FlatRatio flat = decisionFlatRatio(growing);
  // m_2 .. m_5 = 20.1 .. 20.4: the baseline is 20.2.
  EXPECT_NEAR(flat.warm_baseline_ms, 20.2, 1e-12);
  EXPECT_NEAR(flat.ratio, (20.0 + 9.9) / 20.2, 1e-12);
  EXPECT_GT(flat.ratio, 1.1);
  EXPECT_EQ(flat.worst_decision, 100);
}

TEST(DecisionFlatRatio, TwoWalksTakeTheSmallerTimeAndShortWalksTheCommonDecisions) {
  const FlatRatio two =
      decisionFlatRatio({{30.0, 10.0, 10.0, 30.0, 10.0, 12.0}, {30.0, 10.0, 10.0, 10.0, 10.0, 12.0, 50.0}});
  ASSERT_EQ(two.decision_median_ms.size(), 6u) << "only decisions every walk has";
  EXPECT_DOUBLE_EQ(two.warm_baseline_ms, 10.0);
  EXPECT_DOUBLE_EQ(two.ratio, 1.2);
  EXPECT_EQ(two.worst_decision, 6);
  EXPECT_EQ(decisionFlatRatio({}).ratio, 0.0);
  const FlatRatio four = decisionFlatRatio({{30.0, 10.0, 10.0, 11.0}});
  EXPECT_EQ(four.ratio, 0.0) << "no decision 5: no warm baseline";
  EXPECT_EQ(four.worst_decision, 0);
  EXPECT_DOUBLE_EQ(four.cold_first_ms, 30.0) << "decision 1 is still reported";
  EXPECT_EQ(four.cold_first_ratio, 0.0);
  EXPECT_EQ(decisionFlatRatio({{1.0, 0.0, 0.0, 0.0, 0.0, 1.0}}).ratio, 0.0) << "a baseline of no time has no ratio";
}

TEST(EqualWorkSeries, IsEachProbesMedianOverTheWalksAndTheLargestLaterOneOverTheFirst) {
  // Three walks probed after decisions 1, 25 and 50 (given out of order). The total is largest at
  // k = 25, the map update at k = 50; walk 2's probe after decision 25 took a scheduler hiccup, and
  // walk 1's after decision 50 repaired one candidate more than its walk's first probe.
  DecisionWork work;
  work.rays = 1000;
  work.candidates = 6;
  work.repaired = 2;
  DecisionWork more = work;
  more.repaired = 3;
  std::vector<EqualWorkProbe> probes;
  for (int walk = 0; walk < 3; ++walk) {
    probes.push_back({50, walk, 12.0, 9.0, 21.5, static_cast<size_t>(3000 + 10 * walk), walk == 1 ? more : work});
    probes.push_back({1, walk, 10.0, 10.0, 20.0, 1000, work});
    probes.push_back({25, walk, walk == 2 ? 90.0 : 11.0, 11.0, walk == 2 ? 100.0 : 22.0, 2000, work});
  }
  const EqualWorkSeries series = equalWorkSeries(probes, work);
  ASSERT_EQ(series.points.size(), 3u);
  EXPECT_FALSE(series.same_work) << "walk 1 repaired more at k = 50";
  EXPECT_TRUE(series.matches_route);
  EXPECT_FALSE(equalWorkSeries(probes, more).matches_route) << "the route's decision 1 did other work";
  EXPECT_EQ(series.points[0].after_decision, 1);
  EXPECT_EQ(series.points[1].after_decision, 25);
  EXPECT_DOUBLE_EQ(series.points[1].map_ms, 11.0);  // the hiccup is outvoted
  EXPECT_DOUBLE_EQ(series.points[1].total_ms, 22.0);
  EXPECT_EQ(series.points[2].map_leaves, 3010u);  // the median over the walks
  EXPECT_EQ(series.points[1].walks, 3);
  EXPECT_EQ(series.points[1].same_work, 3);
  EXPECT_EQ(series.points[2].same_work, 2);
  EXPECT_EQ(series.points[0].same_work, 3);
  EXPECT_DOUBLE_EQ(series.baseline_ms, 20.0);
  EXPECT_DOUBLE_EQ(series.ratio, 1.1);      // k = 25, not the last point's 1.075
  EXPECT_DOUBLE_EQ(series.map_ratio, 1.2);  // k = 50
  EXPECT_DOUBLE_EQ(series.proposal_ratio, 1.1);
  // The same probes with equal work everywhere are comparable.
  std::vector<EqualWorkProbe> equal = probes;
  for (EqualWorkProbe& p : equal) p.work = work;
  EXPECT_TRUE(equalWorkSeries(equal, work).same_work);
  // Without a probe after decision 1 there is no anchor: no ratio (0) and no work to compare.
  probes.erase(std::remove_if(probes.begin(), probes.end(),
                              [](const EqualWorkProbe& p) { return p.after_decision == 1; }),
               probes.end());
  const EqualWorkSeries unanchored = equalWorkSeries(probes);
  EXPECT_EQ(unanchored.points.size(), 2u);
  EXPECT_DOUBLE_EQ(unanchored.baseline_ms, 0.0);
  EXPECT_DOUBLE_EQ(unanchored.ratio, 0.0);
  EXPECT_EQ(unanchored.points[0].same_work, 0);
  EXPECT_FALSE(unanchored.same_work);
  EXPECT_FALSE(unanchored.matches_route);
  EXPECT_TRUE(equalWorkSeries({}).points.empty());
}

TEST(LoadWarning, AbsoluteFiguresAreComparableUpToHalfTheHardwareThreads) {
  EXPECT_TRUE(absoluteFiguresComparable(0.05, 2));
  EXPECT_TRUE(absoluteFiguresComparable(1.0, 2));
  EXPECT_FALSE(absoluteFiguresComparable(1.01, 2));
  EXPECT_FALSE(absoluteFiguresComparable(13.0, 2));
  EXPECT_TRUE(absoluteFiguresComparable(3.9, 8));
  EXPECT_FALSE(absoluteFiguresComparable(-1.0, 2)) << "load unknown";
  EXPECT_FALSE(absoluteFiguresComparable(0.0, 0)) << "threads unknown";
  EXPECT_EQ(loadWarning(0.5, 2), "");
  const std::string warning = loadWarning(12.9, 2);
  EXPECT_NE(warning.find("12.90"), std::string::npos) << warning;
  EXPECT_NE(warning.find("not comparable"), std::string::npos) << warning;
  EXPECT_NE(warning.find("ratios"), std::string::npos) << warning;
  EXPECT_NE(loadWarning(-1.0, 2).find("unknown"), std::string::npos);
}

TEST(FormatTarget, PutsTheFigureBesideTheGoalAndEndsWithMetOrNotMet) {
  const std::string met = formatTarget({"repair p95 per span", "<= 20 ms", "12.0 ms", true});
  EXPECT_EQ(met.rfind("  repair p95 per span: 12.0 ms (target <= 20 ms)", 0), 0u) << met;
  EXPECT_EQ(met.substr(met.size() - 4), " met") << met;
  EXPECT_EQ(met.find("NOT"), std::string::npos) << met;
  const std::string missed = formatTarget({"map update", ">= 30x", "13.9x", false});
  EXPECT_EQ(missed.substr(missed.size() - 8), " NOT MET") << missed;
  EXPECT_EQ(missed.size(), met.size() + 4) << "verdicts start in one column";
  EXPECT_STREQ(verdict(true), "met");
  EXPECT_STREQ(verdict(false), "NOT MET");
}

TEST(Throughput, EpisodesPerHourPerCoreAndTheProjectedWallTime) {
  EXPECT_DOUBLE_EQ(episodesPerHourPerCore(6, 18.0), 1200.0);  // 3 CPU seconds an episode
  EXPECT_EQ(episodesPerHourPerCore(6, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(projectedWallHours(1839, 1200.0, 2, 1, 11), 1839.0 / 2400.0);
  EXPECT_DOUBLE_EQ(projectedWallHours(1839, 1200.0, 2, 5, 11), 1839.0 / 12000.0);
  EXPECT_EQ(projectedWallHours(1839, 0.0, 2, 8, 11), 0.0);
  EXPECT_EQ(projectedWallHours(1839, 1200.0, 2, 8, 0), 0.0);
}

TEST(Throughput, WholeScansGoToShardsSoNoMoreShardsThanScansHaveWork) {
  // val_unseen's 11 scans: 8 machines of 2 cores run 16 shard processes, 5 of them without a scan.
  EXPECT_EQ(busyShards(2, 8, 11), 11);
  EXPECT_DOUBLE_EQ(projectedWallHours(1839, 1200.0, 2, 8, 11), 1839.0 / (1200.0 * 11));
  // 5 machines keep every process busy, the 6th runs one process without a scan, more gain nothing.
  EXPECT_EQ(busyShards(2, 5, 11), 10);
  EXPECT_EQ(busyShards(2, 6, 11), 11);
  EXPECT_EQ(projectedWallHours(1839, 1200.0, 2, 6, 11), projectedWallHours(1839, 1200.0, 2, 100, 11));
  EXPECT_LT(projectedWallHours(1839, 1200.0, 2, 6, 11), projectedWallHours(1839, 1200.0, 2, 5, 11));
  EXPECT_EQ(busyShards(0, 8, 11), 0);
  EXPECT_EQ(busyShards(2, 8, -1), 0);
}

}  // namespace
}  // namespace aonav::benchmarks
