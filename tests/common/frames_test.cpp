// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/frames.hpp"

#include <gtest/gtest.h>

#include "aonav/common/expected.hpp"

namespace aonav {
namespace {

TEST(WrapToPi, MapsIntoHalfOpenInterval) {
  EXPECT_NEAR(wrapToPi(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapToPi(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapToPi(2.0 * kPi + 0.1), 0.1, 1e-12);
  EXPECT_NEAR(wrapToPi(-0.1), -0.1, 1e-12);
}

TEST(PathLength, SumsSegments) {
  EXPECT_DOUBLE_EQ(pathLength({{0, 0, 0}, {3, 4, 0}, {3, 4, 2}}), 7.0);
  EXPECT_DOUBLE_EQ(pathLength({}), 0.0);
}

TEST(Expected, HoldsValueOrError) {
  Expected<int> ok = 3;
  Expected<int> bad = Error{"no_solution", "nothing"};
  ASSERT_TRUE(ok);
  EXPECT_EQ(*ok, 3);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, "no_solution");
}

}  // namespace
}  // namespace aonav
