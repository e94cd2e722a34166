// SPDX-License-Identifier: Apache-2.0
#include "aonav/benchmarks/statistics.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace aonav::benchmarks
