// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/top_down_image.hpp"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <regex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/perception/annotation.hpp"
#include "support/scratch_folder.hpp"

namespace aonav::perception {
namespace {

class TopDownImage : public aonav::testing::ScratchFolderTest {
 protected:
  TopDownImage() : ScratchFolderTest("aonav_top_down") {}
  std::string file(const std::string& name) const { return (folder_ / name).string(); }
};

// A 2 m x 2 m room whose floor lies at z = 2 m (its voxels span [2.00, 2.05]), free space seen
// above it, and one post at (1.1, 1.1) from the floor to 2.8 m.
octomap::OcTree roomOnARaisedFloor() {
  octomap::OcTree tree(0.05);
  for (double x = 0.025; x < 2.0; x += 0.05) {
    for (double y = 0.025; y < 2.0; y += 0.05) {
      tree.updateNode(x, y, 2.025, true);
      tree.updateNode(x, y, 2.525, false);
    }
  }
  for (double z = 2.025; z < 2.8; z += 0.05) {
    for (double x = 1.025; x < 1.2; x += 0.05) {
      for (double y = 1.025; y < 1.2; y += 0.05) tree.updateNode(x, y, z, true);
    }
  }
  return tree;
}

TopDownOptions roomOptions() {
  TopDownOptions o;
  o.floor_z = 2.0;
  o.pixels_per_metre = 50;
  o.extent = Eigen::AlignedBox2d(Eigen::Vector2d(0, 0), Eigen::Vector2d(2, 2));
  return o;
}

TEST_F(TopDownImage, TheFloorLayerIsLeftOutAndWhatStandsOnItIsDrawnAtTheGivenCropAndScale) {
  writeTopDownPng(roomOnARaisedFloor(), roomOptions(), {}, file("room.png"));
  const cv::Mat image = cv::imread(file("room.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  // No title and no legend: the header is 16 px; the crop is 2 m x 2 m at 50 px/m.
  const int band = 16;
  ASSERT_EQ(image.rows, band + 100);
  auto at = [&](double x, double y) {  // x right, y up, as toPixel
    return image.at<cv::Vec3b>(band + static_cast<int>((2.0 - y) * 50), static_cast<int>(x * 50))[0];
  };
  EXPECT_EQ(at(0.5, 0.5), 245) << "floor only: drawn free, not as an obstacle";
  EXPECT_EQ(at(1.6, 1.6), 245);
  EXPECT_EQ(at(1.1, 1.1), 40) << "the post is an obstacle";
}

// A checkerboard of occupied and free voxels over `box` (m, on the voxel grid) grown by a voxel, at
// z = 0.525 m: voxel (i, j), i = floor(x / voxel), is occupied when i + j is even.
octomap::OcTree checkerboard(const Eigen::AlignedBox2d& box, double voxel) {
  octomap::OcTree tree(voxel);
  const Eigen::Array2i lo = (box.min().array() / voxel).round().cast<int>() - 1;
  const Eigen::Array2i hi = (box.max().array() / voxel).round().cast<int>() + 1;
  for (int i = lo.x(); i < hi.x(); ++i) {
    for (int j = lo.y(); j < hi.y(); ++j) {
      tree.updateNode((i + 0.5) * voxel, (j + 0.5) * voxel, 0.525, ((i + j) & 1) == 0);
    }
  }
  return tree;
}

TEST_F(TopDownImage, AtAWholeNumberOfPixelsPerVoxelEveryVoxelOfACheckerboardGetsExactlyThatMany) {
  // Crops on the voxel grid at seeded offsets (voxel corners then fall on whole pixels only up to
  // rounding, k +- 1e-12): along every row each run of equal pixels is one voxel of s pixels, and
  // every pixel shows the voxel under its centre (so each voxel is s pixels tall too). The crop's x
  // range lies inside one metre, so no 1 m grid line crosses the rows; rows near a horizontal grid
  // line and the scale bar's rows at the bottom are skipped.
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> metre(-20, 20), cell(1, 2);
  int pictures = 0, runs = 0;
  for (const double voxel : {0.05, 0.1}) {
    const int per_metre = static_cast<int>(std::lround(1.0 / voxel));
    for (const int s : {3, 4, 5, 7}) {
      for (int trial = 0; trial < 6; ++trial) {
        const Eigen::Vector2d lo(metre(rng) + cell(rng) * voxel, metre(rng) + cell(rng) * voxel);
        const Eigen::Vector2d size((per_metre - 4) * voxel, 2 * per_metre * voxel);
        TopDownOptions options;
        options.floor_z = 0.0;
        options.pixels_per_metre = s / voxel;
        options.extent = Eigen::AlignedBox2d(lo, lo + size);
        const std::string name = file("checkerboard.png");
        writeTopDownPng(checkerboard(*options.extent, voxel), options, {}, name);
        const cv::Mat image = cv::imread(name, cv::IMREAD_COLOR);
        ASSERT_FALSE(image.empty());
        const int band = 16, width = (per_metre - 4) * s, height = 2 * per_metre * s;
        ASSERT_EQ(image.rows, band + height);
        ++pictures;
        for (int r = 0; r < height - 32; ++r) {
          const double y = options.extent->max().y() - (r + 0.5) / options.pixels_per_metre;
          if (std::abs(y - std::round(y)) * options.pixels_per_metre < 2.0) continue;  // a grid line
          const int j = static_cast<int>(std::floor(y / voxel));
          int run = 0;
          for (int c = 0; c < width; ++c) {
            const double x = lo.x() + (c + 0.5) / options.pixels_per_metre;
            const int i = static_cast<int>(std::floor(x / voxel));
            const int value = image.at<cv::Vec3b>(band + r, c)[0];
            const int expected = ((i + j) & 1) == 0 ? 40 : 245;
            ASSERT_EQ(value, expected) << "voxel " << voxel << " m, " << s << " px, crop at " << lo.transpose()
                                       << ": pixel (" << c << ", " << r << ")";
            ++run;
            if (c + 1 == width || image.at<cv::Vec3b>(band + r, c + 1)[0] != value) {
              ASSERT_EQ(run, s) << "a run along row " << r << " ending at column " << c << ", voxel " << voxel
                                << " m, crop at " << lo.transpose();
              run = 0;
              ++runs;
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(pictures, 48);
  EXPECT_GT(runs, 10000) << "the rows were checked";
}

// The SVG text elements of a file, in order.
std::vector<std::string> svgTexts(const std::string& svg) {
  std::vector<std::string> texts;
  const std::regex text("<text[^>]*>([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), text); it != std::sregex_iterator(); ++it) {
    texts.push_back((*it)[1]);
  }
  return texts;
}

TEST_F(TopDownImage, ALongTitleIsWrappedWholeInTheSvg) {
  std::string title;
  for (int i = 1; i <= 60; ++i) title += (i > 1 ? " " : "") + std::string("word") + std::to_string(i);
  TopDownOptions options = roomOptions();
  options.title = title;
  writeTopDownSvg(roomOnARaisedFloor(), options, {}, file("room.svg"));
  std::vector<std::string> texts = svgTexts(readTextFile(file("room.svg")));
  ASSERT_FALSE(texts.empty());
  ASSERT_EQ(texts.back(), "1 m");  // the scale bar
  texts.pop_back();
  EXPECT_GT(texts.size(), 1u) << "more than one line";
  std::string joined;
  for (const auto& t : texts) joined += (joined.empty() ? "" : " ") + t;
  EXPECT_EQ(joined, title);
}

TEST_F(TopDownImage, TheSvgDrawsEachOverlayInItsStyleWithALegend) {
  Overlay dashed{{{0.5, 0.5, 2.0}, {1.5, 0.5, 2.0}}, {0, 114, 178}, 4, false, "dashed arm", LineStyle::kDashed, 0.0};
  Overlay goal{{{1.0, 1.0, 2.0}}, {204, 121, 167}, 2, false, "goal radius", LineStyle::kSolid, 0.5};
  writeTopDownSvg(roomOnARaisedFloor(), roomOptions(), {dashed, goal}, file("room.svg"));
  const std::string svg = readTextFile(file("room.svg"));
  // The dashed line in the map: from (25, 75) to (75, 75) px, dashes of 4 widths, gaps of 2.5.
  EXPECT_NE(svg.find("stroke-dasharray=\"16.00 10.00\" points=\"25.00,75.00 75.00,75.00 \""), std::string::npos) << svg;
  // The goal circle: 0.5 m at 50 px/m around (50, 50).
  EXPECT_NE(svg.find("<circle cx=\"50.00\" cy=\"50.00\" r=\"25.00\" fill=\"none\""), std::string::npos);
  const std::vector<std::string> texts = svgTexts(svg);
  EXPECT_NE(std::find(texts.begin(), texts.end(), "dashed arm"), texts.end());
  EXPECT_NE(std::find(texts.begin(), texts.end(), "goal radius"), texts.end());
}

TEST_F(TopDownImage, TheChosenCandidateIsMarkedAndTheRestOfTheViewIsNot) {
  const RgbImage black(100, 100, 3, 0);
  const RgbImage marked = highlightChosen(black, {3, {{10, 60}, {90, 60}}});
  auto pixel = [&](int x, int y) {
    const size_t i = (static_cast<size_t>(y) * 100 + static_cast<size_t>(x)) * 3;
    return std::array<int, 3>{marked.data[i], marked.data[i + 1], marked.data[i + 2]};
  };
  const auto on_path = pixel(50, 60);
  EXPECT_GT(on_path[0], 80);  // yellow, blended
  EXPECT_GT(on_path[1], 80);
  EXPECT_LT(on_path[2], 20);
  EXPECT_EQ(pixel(50, 95), (std::array<int, 3>{0, 0, 0})) << "away from the path and the label";
}

TEST_F(TopDownImage, FreeVoxelsOutsideTheFreeBoundsAreNotDrawn) {
  TopDownOptions options = roomOptions();
  options.free_bounds = Eigen::AlignedBox2d(Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 2));
  writeTopDownPng(roomOnARaisedFloor(), options, {}, file("room.png"));
  const cv::Mat image = cv::imread(file("room.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  auto at = [&](double x, double y) { return image.at<cv::Vec3b>(16 + static_cast<int>((2.0 - y) * 50), static_cast<int>(x * 50))[0]; };
  EXPECT_EQ(at(0.5, 0.5), 245) << "free inside the bounds";
  EXPECT_EQ(at(0.5, 1.6), 245);
  EXPECT_EQ(at(1.6, 1.6), 170) << "free outside the bounds is left grey";
  EXPECT_EQ(at(1.1, 1.1), 40) << "an obstacle outside the bounds still shows";
}

TEST_F(TopDownImage, HolesInAnObstacleUpToTheGivenWidthAreFilledAndWiderGapsAreNot) {
  // A 0.5 m block with a one-voxel hole seen free, and beside it two blocks 0.3 m apart.
  octomap::OcTree tree(0.05);
  for (double x = 0.025; x < 2.0; x += 0.05) {
    for (double y = 0.025; y < 2.0; y += 0.05) {
      const bool block = (x < 0.5 && y < 0.5) || (x > 1.0 && x < 1.3 && y > 1.0) || (x > 1.6 && y > 1.0);
      const bool hole = std::abs(x - 0.225) < 0.01 && std::abs(y - 0.225) < 0.01;
      tree.updateNode(x, y, 0.525, block && !hole);
    }
  }
  TopDownOptions options;
  options.pixels_per_metre = 100;
  options.extent = Eigen::AlignedBox2d(Eigen::Vector2d(0, 0), Eigen::Vector2d(2, 2));
  auto at = [&](const cv::Mat& image, double x, double y) {
    return image.at<cv::Vec3b>(16 + static_cast<int>((2.0 - y) * 100), static_cast<int>(x * 100))[0];
  };
  writeTopDownPng(tree, options, {}, file("holes.png"));
  EXPECT_EQ(at(cv::imread(file("holes.png")), 0.225, 0.225), 245) << "positive control: the hole shows unfilled";
  options.fill_holes_m = 0.1;
  writeTopDownPng(tree, options, {}, file("filled.png"));
  const cv::Mat filled = cv::imread(file("filled.png"));
  EXPECT_EQ(at(filled, 0.225, 0.225), 40) << "a one-voxel hole is filled";
  EXPECT_EQ(at(filled, 1.45, 1.5), 245) << "a 0.3 m gap stays open";
  options.fill_holes_m = 2.0;
  EXPECT_THROW(writeTopDownPng(tree, options, {}, file("bad.png")), InvalidArgument);
}

TEST_F(TopDownImage, OccupiedExtentIsTheSlicesObstaclesWithoutTheFloor) {
  const auto extent = occupiedExtent(roomOnARaisedFloor(), roomOptions());
  ASSERT_TRUE(extent.has_value());
  EXPECT_TRUE(extent->isApprox(Eigen::AlignedBox2d(Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d(1.2, 1.2)), 1e-6))
      << "the post only: " << extent->min().transpose() << " / " << extent->max().transpose();
  TopDownOptions below = roomOptions();
  below.floor_z = -5.0;  // a slice under the room holds nothing
  EXPECT_FALSE(occupiedExtent(roomOnARaisedFloor(), below).has_value());
}

TEST_F(TopDownImage, GlyphsAreDrawnAndTheGoalCircleIsClippedToTheMapInTheSvg) {
  Overlay stop;
  stop.points = {{1.0, 1.0, 2.0}};
  stop.rgb = {213, 94, 0};
  stop.glyph = Glyph::kOctagon;
  stop.glyph_radius = 8;
  stop.label = "STOP";
  Overlay ring = stop;
  ring.glyph = Glyph::kRing;
  ring.label = "did not move";
  Overlay goal{{{1.9, 1.9, 2.0}}, {204, 121, 167}, 2, false, "goal", LineStyle::kDashed, 3.0};
  writeTopDownSvg(roomOnARaisedFloor(), roomOptions(), {stop, ring, goal}, file("glyphs.svg"));
  const std::string svg = readTextFile(file("glyphs.svg"));
  EXPECT_NE(svg.find("<polygon fill=\"rgb(213,94,0)\""), std::string::npos) << "the octagon";
  EXPECT_NE(svg.find("<circle cx=\"50.00\" cy=\"50.00\" r=\"8.00\" fill=\"none\" stroke=\"rgb(213,94,0)\""),
            std::string::npos)
      << "the ring";
  EXPECT_NE(svg.find("clip-path=\"url(#map)\""), std::string::npos);
  writeTopDownPng(roomOnARaisedFloor(), roomOptions(), {stop}, file("glyphs.png"));
  const cv::Mat image = cv::imread(file("glyphs.png"), cv::IMREAD_COLOR);
  const int band = 16 + 20;  // one legend entry
  const cv::Vec3b centre = image.at<cv::Vec3b>(band + 50, 50);
  EXPECT_EQ(centre, cv::Vec3b(0, 94, 213)) << "the octagon's fill (BGR)";
}

}  // namespace
}  // namespace aonav::perception
