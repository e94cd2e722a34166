// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/geometry.hpp"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace aonav {
namespace {

TEST(SegmentRectangleDistance, ZeroWhenCrossingAndExactOutside) {
  const Eigen::Vector2d lo(0, 0), hi(1, 1);
  EXPECT_DOUBLE_EQ(segmentRectangleDistance({-1, 0.5}, {2, 0.5}, lo, hi), 0.0);
  EXPECT_DOUBLE_EQ(segmentRectangleDistance({-1, 2}, {2, 2}, lo, hi), 1.0);
  EXPECT_NEAR(segmentRectangleDistance({2, 2}, {3, 3}, lo, hi), std::sqrt(2.0), 1e-12);
  // Diagonal passing a corner at distance sqrt(2)/2.
  EXPECT_NEAR(segmentRectangleDistance({2, 0}, {0, 2}, lo, hi), 0.0, 1e-12);
  EXPECT_NEAR(segmentRectangleDistance({3, 0}, {0, 3}, lo, hi), std::sqrt(2.0) / 2.0, 1e-12);
}

TEST(SegmentRectangleDistance, AgreesWithDenseSampling) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> coord(-3, 3);
  const Eigen::Vector2d lo(-0.5, -0.2), hi(0.7, 0.4);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d a(coord(rng), coord(rng)), b(coord(rng), coord(rng));
    double sampled = std::numeric_limits<double>::infinity();
    for (int s = 0; s <= 4000; ++s) {
      const Eigen::Vector2d p = a + (b - a) * (s / 4000.0);
      const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
      const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
      sampled = std::min(sampled, std::hypot(dx, dy));
    }
    const double exact = segmentRectangleDistance(a, b, lo, hi);
    EXPECT_LE(exact, sampled + 1e-12);
    EXPECT_NEAR(exact, sampled, (b - a).norm() / 4000.0 + 1e-9);
  }
}

TEST(RayBoxDistance, HitsMissesAndInside) {
  const Eigen::AlignedBox3d box(Eigen::Vector3d(1, -1, -1), Eigen::Vector3d(2, 1, 1));
  EXPECT_DOUBLE_EQ(rayBoxDistance({0, 0, 0}, {1, 0, 0}, box), 1.0);
  EXPECT_TRUE(std::isinf(rayBoxDistance({0, 0, 0}, {-1, 0, 0}, box)));
  EXPECT_TRUE(std::isinf(rayBoxDistance({0, 2, 0}, {1, 0, 0}, box)));
  EXPECT_DOUBLE_EQ(rayBoxDistance({1.5, 0, 0}, {1, 0, 0}, box), 0.0);
}

}  // namespace
}  // namespace aonav
