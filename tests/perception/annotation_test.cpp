// SPDX-License-Identifier: Apache-2.0
// Candidate tags on the PathAgent's views (issue 26: tags stacked at the image edge): layoutTags
// keeps every tag inside the image and apart where there is room, and drawCandidates uses it.
#include "aonav/perception/annotation.hpp"

#include <random>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

namespace aonav::perception {
namespace {

bool inside(const PixelBox& b, int width, int height) {
  return b.x >= 0 && b.y >= 0 && b.x + b.width <= width && b.y + b.height <= height;
}

bool overlap(const PixelBox& a, const PixelBox& b) {
  return a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;
}

TEST(TagLayout, ATagWithRoomSitsCentredAboveItsAnchor) {
  const auto boxes = layoutTags({{100, 100}}, {{20, 18}}, 256, 256);
  ASSERT_EQ(boxes.size(), 1u);
  EXPECT_EQ(boxes[0].x, 90);
  EXPECT_EQ(boxes[0].y, 82);
  EXPECT_EQ(boxes[0].width, 20);
  EXPECT_EQ(boxes[0].height, 18);
}

TEST(TagLayout, TagsAtTheImageEdgeStayInsideAndApart) {
  // Eight tags whose paths all end in a 40 px band along one edge of a 256 px view (or beyond
  // it), over many seeds: every box inside, none overlapping another.
  std::mt19937 rng(26);
  std::uniform_real_distribution<double> along(0.0, 256.0), band(-20.0, 40.0);
  std::uniform_int_distribution<int> edge(0, 3);
  for (int seed = 0; seed < 50; ++seed) {
    std::vector<Eigen::Vector2d> anchors;
    std::vector<Eigen::Vector2i> sizes;
    const int e = edge(rng);
    for (int k = 0; k < 8; ++k) {
      const double a = along(rng), d = band(rng);
      anchors.emplace_back(e == 0 ? d : e == 1 ? 256 - d : a, e == 2 ? d : e == 3 ? 256 - d : a);
      sizes.emplace_back(k < 5 ? 19 : 30, 21);  // one and two digits
    }
    // The worst case of the old drawing: every path ends at one pixel of the corner.
    if (seed % 10 == 0) {
      for (auto& p : anchors) p = Eigen::Vector2d(255, 255);
    }
    const auto boxes = layoutTags(anchors, sizes, 256, 256);
    ASSERT_EQ(boxes.size(), anchors.size());
    for (size_t i = 0; i < boxes.size(); ++i) {
      EXPECT_TRUE(inside(boxes[i], 256, 256)) << "seed " << seed << " tag " << i;
      for (size_t j = 0; j < i; ++j) EXPECT_FALSE(overlap(boxes[i], boxes[j])) << "seed " << seed << " tags " << j << ", " << i;
    }
  }
}

TEST(TagLayout, MoreTagsThanFitStillStayInside) {
  std::vector<Eigen::Vector2d> anchors(60, Eigen::Vector2d(10, 10));
  std::vector<Eigen::Vector2i> sizes(60, Eigen::Vector2i(30, 30));
  sizes[0] = Eigen::Vector2i(500, 10);  // wider than the image: cut to it
  const auto boxes = layoutTags(anchors, sizes, 100, 100);
  for (const auto& b : boxes) EXPECT_TRUE(inside(b, 100, 100));
  EXPECT_EQ(boxes[0].width, 100);
  EXPECT_THROW(layoutTags({{1, 1}}, {}, 100, 100), InvalidArgument);
  EXPECT_THROW(layoutTags({{1, 1}}, {{0, 5}}, 100, 100), InvalidArgument);
}

TEST(TagLayout, TwoPathsEndingInTheCornerShowBothTags) {
  const RgbImage grey(256, 256, 3, 100);
  const RgbImage drawn = drawCandidates(grey, {{1, {{255, 255}}}, {2, {{255, 255}}}});
  // The tags' colours (the first two of drawCandidates' set), counted where no path is drawn.
  auto count = [&](std::array<int, 3> rgb) {
    int n = 0;
    for (int v = 0; v < 256; ++v) {
      for (int u = 0; u < 256; ++u) {
        n += drawn.at(u, v, 0) == rgb[0] && drawn.at(u, v, 1) == rgb[1] && drawn.at(u, v, 2) == rgb[2];
      }
    }
    return n;
  };
  EXPECT_GT(count({230, 25, 75}), 150) << "tag 1 is not hidden under tag 2";
  EXPECT_GT(count({60, 180, 75}), 150);
}

}  // namespace
}  // namespace aonav::perception
