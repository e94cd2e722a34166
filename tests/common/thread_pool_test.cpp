// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/thread_pool.hpp"

#include <atomic>
#include <numeric>

#include <gtest/gtest.h>

namespace aonav {
namespace {

TEST(ThreadPool, RunsEveryIndexExactlyOnceAcrossManyLoops) {
  for (int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    for (int loop = 0; loop < 200; ++loop) {
      const size_t n = static_cast<size_t>(loop % 37 + 1);
      std::vector<std::atomic<int>> hits(n);
      pool.parallelFor(n, [&](size_t i) { hits[i].fetch_add(1); });
      for (size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << threads << " " << loop;
    }
  }
}

TEST(ThreadPool, SumsLikeASerialLoop) {
  ThreadPool pool(2);
  std::vector<long> parts(1000, 0);
  pool.parallelFor(parts.size(), [&](size_t i) { parts[i] = static_cast<long>(i) * 3; });
  EXPECT_EQ(std::accumulate(parts.begin(), parts.end(), 0L), 3L * 999 * 1000 / 2);
}

}  // namespace
}  // namespace aonav
