// SPDX-License-Identifier: Apache-2.0
// The compare pictures (evaluation/src/comparison_pictures.cpp) are fit for a paper (issue 26):
// titles name the scene without its folder, the crop is the observed scene and not the 3 m goal
// circle, each arm's STOP, end, mesh contacts and "did not move" have a glyph, free space outside
// the observed scene is not drawn; and summary.md marks a paired interval that spans 0
// (evaluation/src/interval_text.cpp).
#include "aonav/evaluation/comparison_pictures.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <random>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>
#include <opencv2/imgcodecs.hpp>

#include "aonav/evaluation/interval_text.hpp"

namespace aonav::evaluation {
namespace {

namespace fs = std::filesystem;

// A 4 m x 3 m room on a floor at z = 0: walls 0.3-1.0 m high on its border, the floor layer, free
// space seen inside, and free space "leaked" through a window, x in [5, 7], y in [1, 2].
std::shared_ptr<const octomap::OcTree> roomWithALeak() {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = 0.025; x < 4.0; x += 0.05) {
    for (double y = 0.025; y < 3.0; y += 0.05) {
      tree->updateNode(x, y, 0.025, true);
      const bool wall = x < 0.1 || x > 3.9 || y < 0.1 || y > 2.9;
      for (double z = 0.325; z < 1.0; z += 0.05) tree->updateNode(x, y, z, wall);
    }
  }
  for (double x = 5.025; x < 7.0; x += 0.05) {
    for (double y = 1.025; y < 2.0; y += 0.05) tree->updateNode(x, y, 0.525, false);
  }
  return tree;
}

EpisodeOutcome outcomeInTheRoom(const std::string& scene_id) {
  EpisodeOutcome o;
  o.episode.episode_id = "7";
  o.episode.scene_id = scene_id;
  o.episode.instruction = "Walk past the table and stop at the door.";
  o.episode.start.p_WB = Eigen::Vector3d(1.0, 1.5, 0.0);
  o.episode.goals = {{Eigen::Vector3d(3.0, 1.5, 0.0), 3.0}};
  o.episode.reference_path = {o.episode.start.p_WB, Eigen::Vector3d(3.0, 1.5, 0.0)};
  o.trajectory.positions = {o.episode.start.p_WB, Eigen::Vector3d(2.0, 1.5, 0.0), Eigen::Vector3d(2.8, 1.6, 0.0)};
  o.trajectory.called_stop = true;
  o.map = roomWithALeak();
  return o;
}

class Pictures : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("aonav_pictures_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST(PictureTitle, NamesTheSceneByItsFileNameWithoutItsFolder) {
  const std::string mesh = "/srv/datasets/scene_datasets/mp3d/17DRP5sb8fy/17DRP5sb8fy.glb";  // an absolute path
  for (const std::string& scene_id : {mesh, std::string("mp3d/17DRP5sb8fy/17DRP5sb8fy.glb")}) {
    const EpisodeOutcome o = outcomeInTheRoom(scene_id);
    const Eigen::AlignedBox2d extent = sceneExtent({&o}, 0.5);
    for (const std::string& title : {episodeTitle(o.episode, "repair"), pictureOptions(o, "repair", extent).title}) {
      EXPECT_NE(title.find("(17DRP5sb8fy.glb)"), std::string::npos) << title;
      EXPECT_EQ(title.find('/'), std::string::npos) << "no folder in the title: " << title;
    }
  }
  EXPECT_NE(episodeTitle(outcomeInTheRoom("builtin:7").episode, "off").find("(builtin:7)"), std::string::npos);
}

TEST(PictureTitle, SaysThatGapsInObstaclesAreFilledAndFreeSpaceOutsideTheSceneIsGrey) {
  const EpisodeOutcome o = outcomeInTheRoom("builtin:1");
  const perception::TopDownOptions options = pictureOptions(o, "repair", sceneExtent({&o}, 0.5));
  // What the picture's options do to the map, the title says: the gaps filled, as many voxels as
  // the options fill, and the free space the bounds leave out drawn grey.
  ASSERT_GT(options.fill_holes_m, 0.0);
  ASSERT_TRUE(options.free_bounds.has_value());
  const long voxels = std::lround(options.fill_holes_m / o.map->getResolution());
  EXPECT_NE(options.title.find("gaps of up to " + std::to_string(voxels) + " voxels in obstacles filled"),
            std::string::npos)
      << options.title;
  EXPECT_NE(options.title.find("grey unobserved or outside the obstacles' bounding box"), std::string::npos)
      << options.title;
}

TEST(PictureCrop, IsTheObservedSceneAndNotTheGoalCircle) {
  const EpisodeOutcome o = outcomeInTheRoom("builtin:1");
  const Eigen::AlignedBox2d extent = sceneExtent({&o}, 0.5);
  // The walls span [0, 4] x [0, 3]; the goal's circle [0, 6] x [-1.5, 4.5]; the leaked free space
  // reaches x = 7. The crop is the walls plus the margin.
  EXPECT_NEAR(extent.min().x(), -0.5, 1e-9);
  EXPECT_NEAR(extent.min().y(), -0.5, 1e-9);
  EXPECT_NEAR(extent.max().x(), 4.5, 1e-9);
  EXPECT_NEAR(extent.max().y(), 3.5, 1e-9);
  // The legend says that the circle is cut.
  const auto overlays = episodeOverlays(o.episode, {"repair"}, {{"repair", &o}}, extent);
  const auto goal = std::find_if(overlays.begin(), overlays.end(), [](const auto& x) { return x.circle_radius > 0; });
  ASSERT_NE(goal, overlays.end());
  EXPECT_NE(goal->label.find("cut at the picture's edge"), std::string::npos) << goal->label;
  // Positive control: a trajectory that leaves the room widens the crop.
  EpisodeOutcome out = o;
  out.trajectory.positions.push_back(Eigen::Vector3d(6.0, 1.5, 0.0));
  EXPECT_NEAR(sceneExtent({&out}, 0.5).max().x(), 6.5, 1e-9);
}

TEST(PictureScale, DrawsEveryVoxelWithAWholeNumberOfPixels) {
  std::mt19937 rng(26);
  std::uniform_real_distribution<double> side(0.5, 80.0);
  for (int k = 0; k < 200; ++k) {
    const Eigen::AlignedBox2d extent(Eigen::Vector2d::Zero(), Eigen::Vector2d(side(rng), side(rng)));
    for (const double voxel : {0.05, 0.08, 0.1}) {
      const double s = scenePixelsPerMetre(extent, voxel);
      EXPECT_NEAR(s * voxel, std::round(s * voxel), 1e-9) << "voxel " << voxel << ", " << extent.sizes().transpose();
      EXPECT_GE(s, 20.0 - 1e-9);
      EXPECT_LE(s, 100.0 + 1e-9);
    }
  }
}

// The pixel of W's (x, y) in a picture of `options` with no legend entries beyond `legend`.
cv::Vec3b pixelAt(const cv::Mat& image, const perception::TopDownOptions& options, int band, double x, double y) {
  const double s = options.pixels_per_metre;
  return image.at<cv::Vec3b>(band + static_cast<int>((options.extent->max().y() - y) * s),
                             static_cast<int>((x - options.extent->min().x()) * s));
}

TEST_F(Pictures, FreeSpaceOutsideTheObservedSceneIsNotDrawn) {
  const EpisodeOutcome o = outcomeInTheRoom("builtin:1");
  // A crop that reaches the leak, to see what is drawn there.
  perception::TopDownOptions options = pictureOptions(o, "repair", Eigen::AlignedBox2d(Eigen::Vector2d(-1, -1), Eigen::Vector2d(8, 4)));
  ASSERT_TRUE(options.free_bounds.has_value());
  EXPECT_TRUE(options.free_bounds->isApprox(Eigen::AlignedBox2d(Eigen::Vector2d(0, 0), Eigen::Vector2d(4, 3)), 1e-6));
  options.title.clear();
  perception::writeTopDownPng(*o.map, options, {}, file("leak.png"));
  const cv::Mat image = cv::imread(file("leak.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  const int band = 16;  // no title, no legend
  EXPECT_EQ(pixelAt(image, options, band, 6.3, 1.4)[0], 170) << "the leak stays grey (unobserved)";
  EXPECT_EQ(pixelAt(image, options, band, 2.3, 1.4)[0], 245) << "free space inside the room is drawn";
  // Positive control: without the bounds the leak is drawn as free space.
  options.free_bounds.reset();
  perception::writeTopDownPng(*o.map, options, {}, file("leak_drawn.png"));
  const cv::Mat drawn = cv::imread(file("leak_drawn.png"), cv::IMREAD_COLOR);
  EXPECT_EQ(pixelAt(drawn, options, band, 6.3, 1.4)[0], 245);
}

const perception::Overlay* findGlyph(const std::vector<perception::Overlay>& overlays, perception::Glyph glyph,
                                     const std::array<std::uint8_t, 3>& rgb) {
  for (const auto& o : overlays) {
    if (o.glyph == glyph && o.rgb == rgb && !o.points.empty()) return &o;
  }
  return nullptr;
}

TEST(PictureGlyphs, StopEndAndMeshContactsAreMarkedInTheArmsColour) {
  EpisodeOutcome stopped = outcomeInTheRoom("builtin:1");
  stopped.judged.contact_positions = {Eigen::Vector3d(2.0, 1.5, 0.0)};
  EpisodeOutcome ended = stopped;
  ended.trajectory.called_stop = false;
  ended.judged.contact_positions.clear();
  const Eigen::AlignedBox2d extent = sceneExtent({&stopped, &ended}, 0.5);
  const auto overlays = episodeOverlays(stopped.episode, {"off", "repair"}, {{"off", &stopped}, {"repair", &ended}}, extent);
  const auto off = armTrajectoryStyle("off").rgb, repair = armTrajectoryStyle("repair").rgb;
  const perception::Overlay* stop = findGlyph(overlays, perception::Glyph::kOctagon, off);
  ASSERT_NE(stop, nullptr) << "the off arm called STOP";
  EXPECT_TRUE(stop->points.front().isApprox(stopped.trajectory.positions.back()));
  EXPECT_EQ(findGlyph(overlays, perception::Glyph::kSquare, off), nullptr);
  const perception::Overlay* end = findGlyph(overlays, perception::Glyph::kSquare, repair);
  ASSERT_NE(end, nullptr) << "the repair arm ended without STOP";
  EXPECT_EQ(findGlyph(overlays, perception::Glyph::kOctagon, repair), nullptr);
  const perception::Overlay* contact = findGlyph(overlays, perception::Glyph::kDiamond, off);
  ASSERT_NE(contact, nullptr);
  EXPECT_TRUE(contact->points.front().isApprox(Eigen::Vector3d(2.0, 1.5, 0.0)));
  EXPECT_EQ(findGlyph(overlays, perception::Glyph::kDiamond, repair), nullptr);
  // Each glyph shown has its legend entry; no arm stood still, so there is no ring.
  auto labelled = [&](const std::string& text) {
    return std::any_of(overlays.begin(), overlays.end(), [&](const auto& o) { return o.label.find(text) != std::string::npos; });
  };
  EXPECT_TRUE(labelled("STOP"));
  EXPECT_TRUE(labelled("end without STOP"));
  EXPECT_TRUE(labelled("mesh contact (end of the FORWARD"))
      << "the diamond is where the FORWARD ended (the mesh judge records after.p_WB), not the touching point";
  EXPECT_FALSE(labelled("did not move"));
  for (const auto& o : overlays) EXPECT_NE(o.glyph, perception::Glyph::kRing);
}

TEST_F(Pictures, AnArmThatNeverLeftTheStartIsDrawnWithARingInItsColour) {
  const EpisodeOutcome moved = outcomeInTheRoom("builtin:1");
  EpisodeOutcome still = moved;
  still.trajectory.positions = {moved.episode.start.p_WB, moved.episode.start.p_WB + Eigen::Vector3d(0.01, 0, 0)};
  still.trajectory.called_stop = false;
  EXPECT_TRUE(didNotMove(still.trajectory));
  EXPECT_FALSE(didNotMove(moved.trajectory));
  const Eigen::AlignedBox2d extent = sceneExtent({&moved, &still}, 0.5);
  const auto overlays = episodeOverlays(moved.episode, {"off", "check"}, {{"off", &moved}, {"check", &still}}, extent);
  const auto check = armTrajectoryStyle("check").rgb;
  const perception::Overlay* ring = findGlyph(overlays, perception::Glyph::kRing, check);
  ASSERT_NE(ring, nullptr) << "the check arm did not move";
  EXPECT_TRUE(ring->points.front().isApprox(moved.episode.start.p_WB));
  EXPECT_EQ(ring->label, "check did not move (ring around the start)");
  EXPECT_EQ(findGlyph(overlays, perception::Glyph::kRing, armTrajectoryStyle("off").rgb), nullptr) << "off moved";
  // Drawn: the ring's colour lies on a circle around the start, clear of the start's black dot.
  perception::TopDownOptions options = pictureOptions(moved, "off", extent);
  options.title.clear();
  perception::writeTopDownPng(*moved.map, options, overlays, file("still.png"));
  const cv::Mat image = cv::imread(file("still.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  int legend = 0;
  for (const auto& o : overlays) legend += o.label.empty() ? 0 : 1;
  const int band = 16 + 20 * legend;
  const double s = options.pixels_per_metre;
  const cv::Point2d centre((1.0 - extent.min().x()) * s, band + (extent.max().y() - 1.5) * s);
  int on_ring = 0, tried = 0;
  for (int k = 0; k < 72; ++k) {
    const double a = 2 * kPi * k / 72;
    const cv::Point p(static_cast<int>(std::lround(centre.x + ring->glyph_radius * std::cos(a))),
                      static_cast<int>(std::lround(centre.y + ring->glyph_radius * std::sin(a))));
    const cv::Vec3b bgr = image.at<cv::Vec3b>(p);
    ++tried;
    // The check arm's blue (0, 114, 178), antialiased: blue high, red low.
    if (bgr[0] > 140 && bgr[2] < 60) ++on_ring;
  }
  EXPECT_GT(on_ring, tried / 2) << "the ring is drawn in the check arm's colour";
}

TEST(SummaryIntervals, AnIntervalThatSpansZeroIsMarked) {
  EXPECT_EQ(intervalMarkdown(-0.083, -0.25, 0.083), "-0.083 [-0.250, 0.083] (spans 0)");
  EXPECT_EQ(intervalMarkdown(0.0, 0.0, 0.0), "0.000 [0.000, 0.000] (spans 0)");
  EXPECT_EQ(intervalMarkdown(0.25, 0.083, 0.417), "0.250 [0.083, 0.417]");
  EXPECT_EQ(intervalMarkdown(-0.5, -0.75, -0.25), "-0.500 [-0.750, -0.250]");
  EXPECT_TRUE(spansZero(-1e-12, 1e-12));
  EXPECT_FALSE(spansZero(1e-12, 1.0));
}

}  // namespace
}  // namespace aonav::evaluation
