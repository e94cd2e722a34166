// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/waypoint_labels.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/reference_waypoints.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::sim {
namespace {

constexpr double kDeg = kPi / 180.0;

std::vector<std::optional<double>> nothingBlocked() {
  return std::vector<std::optional<double>>(static_cast<size_t>(kLabelAngles));
}

TEST(WaypointLabels, PolarAnglesAreClockwiseFromTheHeading) {
  AgentPose agent;
  agent.p_WB = {1, 2, 0};
  agent.yaw = kPi / 2;  // facing +y
  const PolarPoint ahead = toPolar(agent, {1, 4, 0});
  EXPECT_NEAR(ahead.angle, 0.0, 1e-12);
  EXPECT_NEAR(ahead.distance, 2.0, 1e-12);
  const PolarPoint right = toPolar(agent, {2, 2, 5});  // +x is the right of an agent facing +y
  EXPECT_NEAR(right.angle, kPi / 2, 1e-12);
  EXPECT_NEAR(right.distance, 1.0, 1e-12);
  const PolarPoint left = toPolar(agent, {0, 2, 0});
  EXPECT_NEAR(left.angle, 3 * kPi / 2, 1e-12);
  const Eigen::Vector3d back = fromPolar(agent, {kPi / 2, 1.0}, 0.3);
  EXPECT_NEAR((back - Eigen::Vector3d(2, 2, 0.3)).norm(), 0.0, 1e-12);
}

TEST(WaypointLabels, BinsFollowEtpnavsRules) {
  // Nearest of 120 bins of 3 degrees; the last half bin wraps to 0.
  EXPECT_EQ(angleIndex(0.0), 0);
  EXPECT_EQ(angleIndex(1.4 * kDeg), 0);
  EXPECT_EQ(angleIndex(1.6 * kDeg), 1);
  EXPECT_EQ(angleIndex(90 * kDeg), 30);
  EXPECT_EQ(angleIndex(358.6 * kDeg), 0);
  EXPECT_EQ(angleIndex(358.4 * kDeg), 119);
  // floor(d / 0.25) - 1 for d in [0.25, 3.25).
  EXPECT_EQ(distanceIndex(0.24), -1);
  EXPECT_EQ(distanceIndex(0.25), 0);
  EXPECT_EQ(distanceIndex(0.49), 0);
  EXPECT_EQ(distanceIndex(1.6), 5);
  EXPECT_EQ(distanceIndex(3.24), 11);
  EXPECT_EQ(distanceIndex(3.25), -1);
  // floor(d / 0.25), -1 past 11 or without a collision.
  EXPECT_EQ(obstacleIndex(std::nullopt), -1);
  EXPECT_EQ(obstacleIndex(0.1), 0);
  EXPECT_EQ(obstacleIndex(1.1), 4);
  EXPECT_EQ(obstacleIndex(2.99), 11);
  EXPECT_EQ(obstacleIndex(3.0), -1);
}

TEST(WaypointLabels, OneWaypointGivesAGaussianPeakOfTenAtItsCell) {
  // 90 degrees to the right, 1.6 m: heading bin 30, distance bin 5.
  const WaypointHeatmap map = buildHeatmap({{90 * kDeg, 1.6}}, nothingBlocked());
  EXPECT_EQ(map.dropped, "");
  ASSERT_EQ(map.target.size(), 120u * 12u);
  ASSERT_EQ(map.used.size(), 1u);
  EXPECT_FLOAT_EQ(map.at(30, 5), 10.0F);
  // A separable Gaussian, sigma 1 bin over headings and 2 over distances, peak-normalised:
  // 10 exp(-da^2 / 2 - dd^2 / 8).
  EXPECT_NEAR(map.at(31, 5), 10 * std::exp(-0.5), 1e-5);
  EXPECT_NEAR(map.at(29, 5), 10 * std::exp(-0.5), 1e-5);
  EXPECT_NEAR(map.at(30, 6), 10 * std::exp(-1.0 / 8), 1e-5);
  EXPECT_NEAR(map.at(32, 3), 10 * std::exp(-2.0 - 4.0 / 8), 1e-5);
  EXPECT_NEAR(map.at(34, 5), 10 * std::exp(-8.0), 1e-6);  // the kernel reaches 4 sigma ...
  EXPECT_EQ(map.at(35, 5), 0.0F);                          // ... and no farther
  EXPECT_EQ(map.at(90, 5), 0.0F);
  float max = 0;
  for (float v : map.target) max = std::max(max, v);
  EXPECT_FLOAT_EQ(max, 10.0F);
}

TEST(WaypointLabels, HeadingsWrapAndTheFartherWaypointOfABinIsKept) {
  // 359 degrees is bin 0 (nearest): its Gaussian wraps to bin 119. A second waypoint in bin 0 that
  // is nearer (0.6 m, bin 1) is left out; a farther one would replace it.
  const WaypointHeatmap map = buildHeatmap({{359 * kDeg, 2.1}, {0.5 * kDeg, 0.6}}, nothingBlocked());
  ASSERT_EQ(map.used.size(), 1u);
  EXPECT_DOUBLE_EQ(map.used[0].distance, 2.1);
  EXPECT_FLOAT_EQ(map.at(0, 7), 10.0F);  // floor(2.1 / 0.25) - 1 = 7
  EXPECT_NEAR(map.at(119, 7), 10 * std::exp(-0.5), 1e-5);
  EXPECT_NEAR(map.at(1, 7), 10 * std::exp(-0.5), 1e-5);
  EXPECT_NEAR(map.at(0, 1), 10 * std::exp(-36.0 / 8), 1e-5) << "only the Gaussian of the 2.1 m waypoint";
  // Out of range (0.2 m, 3.3 m): no cell, so the location is dropped as ETPNav drops it.
  const WaypointHeatmap none = buildHeatmap({{0.0, 0.2}, {1.0, 3.3}}, nothingBlocked());
  EXPECT_TRUE(none.used.empty());
  EXPECT_EQ(none.dropped, "no waypoint between 0.25 and 3.25 m");
  for (float v : none.target) EXPECT_EQ(v, 0.0F);
}

TEST(WaypointLabels, BlockedCellsAreZeroedFromTheProbesBinOn) {
  // Two waypoints at bins (30, 5) and (60, 2); the probe of heading 30 collided after 1.1 m
  // (obstacle bin 4), so cells 4..11 of heading 30 are blocked and zero, cells 0..3 keep the
  // Gaussian. Heading 60 is blocked after 2.0 m (bin 8): its peak at bin 2 stays.
  auto probe = nothingBlocked();
  probe[30] = 1.1;
  probe[60] = 2.0;
  const WaypointHeatmap map = buildHeatmap({{90 * kDeg, 1.6}, {180 * kDeg, 0.8}}, probe);
  EXPECT_EQ(map.dropped, "");
  for (int d = 0; d < 12; ++d) {
    EXPECT_EQ(map.obstacle[30 * 12 + d], d >= 4 ? 1 : 0) << d;
    EXPECT_EQ(map.obstacle[60 * 12 + d], d >= 8 ? 1 : 0) << d;
    EXPECT_EQ(map.obstacle[31 * 12 + d], 0) << d;
  }
  EXPECT_EQ(map.at(30, 5), 0.0F);
  EXPECT_EQ(map.at(30, 4), 0.0F);
  EXPECT_NEAR(map.at(30, 3), 10 * std::exp(-4.0 / 8), 1e-5);
  EXPECT_NEAR(map.at(31, 5), 10 * std::exp(-0.5), 1e-5) << "the next heading is not blocked";
  EXPECT_FLOAT_EQ(map.at(60, 2), 10.0F);
  EXPECT_EQ(map.at(60, 8), 0.0F);
}

TEST(WaypointLabels, ALocationWhosePeaksAreAllBlockedIsDropped) {
  auto probe = nothingBlocked();
  probe[30] = 0.3;  // blocked from bin 1 on: the peak at (30, 5) is gone, the best left is 6.07
  const WaypointHeatmap map = buildHeatmap({{90 * kDeg, 1.6}}, probe);
  EXPECT_EQ(map.dropped, "peak below 7.5 after masking");
  EXPECT_NEAR(map.at(29, 5), 10 * std::exp(-0.5), 1e-5);
  EXPECT_THROW(buildHeatmap({}, std::vector<std::optional<double>>(12)), InvalidArgument);
}

TEST(WaypointLabels, ChamferAndHausdorffFromTheirDefinitions) {
  // a = {(0,0), (2,0)}, b = {(0,1)}: a->b nearest 1 and sqrt(5); b->a nearest 1.
  const auto d = setDistance({{0, 0, 0}, {2, 0, 0}}, {{0, 1, 7}});
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(d->chamfer, 0.5 * (1 + std::sqrt(5.0)) / 2 + 0.5 * 1.0, 1e-12);
  EXPECT_NEAR(d->hausdorff, std::sqrt(5.0), 1e-12);
  EXPECT_FALSE(setDistance({}, {{0, 0, 0}}).has_value());
}

TEST(WaypointLabels, NpyFilesHaveNumpysHeaderAndLittleEndianData) {
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_labels_test.npy").string();
  writeNpy(file, std::vector<float>{1.0F, 2.0F, 3.0F, 4.0F, 5.0F, 6.0F}, {2, 3});
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GE(bytes.size(), 10u + 24u);
  EXPECT_EQ(bytes.substr(0, 6), "\x93NUMPY");
  const size_t header = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  EXPECT_EQ((10 + header) % 64, 0u) << "NumPy aligns the data to 64 bytes";
  const std::string dict = bytes.substr(10, header);
  EXPECT_NE(dict.find("'descr': '<f4'"), std::string::npos) << dict;
  EXPECT_NE(dict.find("'fortran_order': False"), std::string::npos) << dict;
  EXPECT_NE(dict.find("'shape': (2, 3)"), std::string::npos) << dict;
  ASSERT_EQ(bytes.size(), 10 + header + 24);
  float last = 0;
  std::memcpy(&last, bytes.data() + 10 + header + 20, 4);
  EXPECT_EQ(last, 6.0F);
  EXPECT_THROW(writeNpy(file, std::vector<std::uint8_t>{1, 2}, {3}), InvalidArgument);
  std::remove(file.c_str());
}

TEST(ReferenceWaypoints, PeaksOfTheFreeLengthProfile) {
  ReferenceWaypointParams p;
  p.window = 2;
  p.max_run = 4;
  p.min_distance = 0.5;
  // 12 headings: a plateau of 3 at 2..4 (middle 3), a single peak 2.0 at 8; heading 10 (0.4) is a
  // local maximum but under min_distance.
  const std::vector<double> profile = {1, 1, 3, 3, 3, 1, 1, 1.5, 2.0, 0.3, 0.4, 0.3};
  EXPECT_EQ(freeLengthPeaks(profile, p), (std::vector<int>{3, 8}));
  // Open all round: split into runs of at most 4 -> 3 waypoints at the middles of 0..3, 4..7, 8..11.
  EXPECT_EQ(freeLengthPeaks(std::vector<double>(12, 3.0), p), (std::vector<int>{1, 5, 9}));
  // A run across the wrap (11, 0, 1) gives its middle, 0.
  const std::vector<double> wrap = {3, 3, 0.4, 0.3, 0.2, 0.1, 0.1, 0.2, 0.3, 0.4, 0.45, 3};
  EXPECT_EQ(freeLengthPeaks(wrap, p), (std::vector<int>{0}));
}

TEST(ReferenceWaypoints, DownACorridorTheWaypointIsAtTheEndOfTheFreeSegment) {
  // A straight corridor 1 m wide along +x from x = 0 to 10 (the navmesh is 0.1 m narrower on each
  // side). From (0.5, 0.5) facing +x: the longest straight free move is along the corridor, 3 m;
  // sideways and back the navmesh ends within 0.4 m, and the back corners (0.57 m) are under
  // min_distance (1 m).
  TriangleMesh mesh;
  const auto floor = mesh.addObject({"floor", "", {150, 120, 90}, {}});
  mesh.addBox({0, 0, -0.1}, {10, 1, 0}, floor, {150, 120, 90});
  const Scene scene("corridor", mesh, NavMeshParams{}, 1);
  AgentPose agent;
  agent.p_WB = {0.5, 0.5, 0};
  const auto wps = referenceWaypoints(scene, agent);
  ASSERT_EQ(wps.size(), 1u);
  EXPECT_NEAR(wps[0].x(), 3.5, 0.06);
  EXPECT_NEAR(wps[0].y(), 0.5, 0.06);
  EXPECT_NEAR(wps[0].z(), 0.0, 0.01);
  // The forward probe: heading 0 runs 3 m free; heading 30 (to the right, -y) collides within 0.4 m.
  const auto probe = forwardProbe(scene.navmesh(), agent);
  EXPECT_FALSE(probe[0].has_value());
  ASSERT_TRUE(probe[30].has_value());
  EXPECT_LT(*probe[30], 0.45);
  EXPECT_EQ(obstacleIndex(probe[30]), 1);
}

}  // namespace
}  // namespace aonav::sim
