// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include "aonav/benchmarks/measurements.hpp"

namespace aonav::benchmarks {
namespace {

// Issue 13, overlap figure: the loopback model's answers parse into candidates (a figure over steps
// without candidates would time nothing but the calls), and both ways of running a decision judge
// the same observation on a map holding the same observations, so they offer the same candidates.
// Nothing here is timed.
TEST(MeasureOverlap, BothWaysJudgeTheSameParsedCandidatesAtEveryDecision) {
  OverlapOptions options;
  options.decisions = 2;
  options.llm_delay_ms = 0;
  const OverlapFigures f = measureOverlap(options);
  ASSERT_EQ(f.overlapped.size(), 2u);
  ASSERT_EQ(f.sequential.size(), 2u);
  for (size_t i = 0; i < f.overlapped.size(); ++i) {
    EXPECT_GT(f.overlapped[i].candidates, 0u) << "decision " << i << ": the model's paths parsed";
    EXPECT_EQ(f.overlapped[i].candidates, f.sequential[i].candidates) << "decision " << i;
    EXPECT_EQ(f.overlapped[i].usable, f.sequential[i].usable) << "decision " << i;
  }
}

}  // namespace
}  // namespace aonav::benchmarks
