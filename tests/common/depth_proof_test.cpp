// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/depth_proof.hpp"

#include <bitset>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

namespace aonav {
namespace {

constexpr double kRes = 0.05;
constexpr std::uint16_t kOrigin = 32768;  // the key of the voxel [0, res) on an axis
// The farthest apart a proving view's rays may pass (m): the narrow camera's are 7.9 mm apart at
// 2.02 m (the map builder's limit, a sub-cell, 6.25 mm, is AViewWhoseRaysLieTooFarApart's).
constexpr double kSpacing = 0.01;

// A narrow camera at the origin looking along +z (OpenCV axes = W): 64 x 64 px, f = 256 px, so a
// pixel's footprint is 7.9 mm at 2.02 m.
CameraModel narrowCamera() {
  CameraIntrinsics k;
  k.width = 64;
  k.height = 64;
  k.fx = k.fy = 256.0;
  k.cx = k.cy = 31.5;
  return CameraModel(k);
}

// A flat wall facing the camera at z = 2.02, inside the voxels [2.00, 2.05).
DepthImage wallAt(double z) { return DepthImage(64, 64, 1, static_cast<float>(z)); }

const std::array<std::uint16_t, 3> kWallVoxel{kOrigin, kOrigin, static_cast<std::uint16_t>(kOrigin + 40)};

// The wall's surface box in its voxel (as the map builder marks a return's).
void markWall(DepthProof& proof) {
  proof.markSurface(kWallVoxel, Eigen::Vector3f(0.0f, 0.0f, 2.019f), Eigen::Vector3f(0.05f, 0.05f, 2.021f));
}

int count(const DepthProof::Mask& m) {
  int n = 0;
  for (std::uint64_t w : m) n += static_cast<int>(std::bitset<64>(w).count());
  return n;
}

bool isSet(const DepthProof::Mask& m, unsigned i) { return ((m[i / 64] >> (i % 64)) & 1u) != 0; }

TEST(DepthProof, CellBoxesTileTheVoxelInMortonOrder) {
  const DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  const Eigen::AlignedBox3d voxel = proof.cellBox(kWallVoxel, 0, 0);
  EXPECT_NEAR(voxel.min().z(), 2.0, 1e-12);
  EXPECT_NEAR(voxel.max().z(), 2.05, 1e-12);
  EXPECT_NEAR(voxel.min().x(), 0.0, 1e-12);
  // Sub-cell (1, 2, 3): Morton bits x0 y0 z0 x1 y1 z1 x2 y2 z2 = 1 0 1, 0 1 1, 0 0 0.
  const unsigned index = 0b000'110'101;
  const Eigen::AlignedBox3d c = proof.cellBox(kWallVoxel, 3, index);
  EXPECT_NEAR(c.min().x(), 1 * kRes / 8, 1e-12);
  EXPECT_NEAR(c.min().y(), 2 * kRes / 8, 1e-12);
  EXPECT_NEAR(c.min().z(), 2.0 + 3 * kRes / 8, 1e-12);
  EXPECT_NEAR(c.sizes().x(), kRes / 8, 1e-12);
  // An octant is the top three bits: octant 4 (z high) holds sub-cells 256..319.
  EXPECT_NEAR(proof.cellBox(kWallVoxel, 1, 4).min().z(), 2.025, 1e-12);
  EXPECT_NEAR(proof.cellBox(kWallVoxel, 3, 256).min().z(), 2.025, 1e-12);
  EXPECT_THROW(DepthProof(0.0, 0.005, 10.0, 1, kSpacing), InvalidArgument);
  EXPECT_THROW(DepthProof(kRes, -1.0, 10.0, 1, kSpacing), InvalidArgument);
  EXPECT_THROW(DepthProof(kRes, 0.005, 0.0, 1, kSpacing), InvalidArgument);
  EXPECT_THROW(DepthProof(kRes, 0.005, 10.0, 0, kSpacing), InvalidArgument);
  EXPECT_THROW(DepthProof(kRes, 0.005, 10.0, 1, 0.0), InvalidArgument);
  EXPECT_THROW(DepthProof(kRes, 0.005, 10.0, 1, std::numeric_limits<double>::quiet_NaN()), InvalidArgument);
}

// In front of the wall by more than the noise (5 mm) and a pixel's footprint (7.9 mm): the first
// layer of sub-cells [2.000, 2.00625) is proven (13.75 mm before the wall), the next [2.00625,
// 2.0125) is not (7.5 mm), the wall's own layer and everything behind it are not.
TEST(DepthProof, ProvesOnlyWhatAViewSawThroughByTheMargin) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  markWall(proof);
  EXPECT_EQ(count(proof.proven(kWallVoxel)), 0) << "control: no view, no proof";
  proof.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
  const DepthProof::Mask m = proof.proven(kWallVoxel);
  EXPECT_EQ(count(m), 64);
  for (unsigned i = 0; i < 512; ++i) {
    const double z0 = proof.cellBox(kWallVoxel, 3, i).min().z();
    EXPECT_EQ(isSet(m, i), z0 < 2.003) << "sub-cell " << i << " from z = " << z0;
  }
  // With no noise assumed, a wall at 2.024 proves the second layer too (its far face 2.0125 lies
  // 11.5 mm before it, more than the footprint's 7.9 mm), not the third (5.25 mm).
  DepthProof exact(kRes, 0.0, 10.0, 1 << 20, kSpacing);
  exact.markSurface(kWallVoxel, Eigen::Vector3f(0.0f, 0.0f, 2.0235f), Eigen::Vector3f(0.05f, 0.05f, 2.0245f));
  exact.addView(wallAt(2.024), narrowCamera(), Eigen::Isometry3d::Identity());
  EXPECT_EQ(count(exact.proven(kWallVoxel)), 128);
}

TEST(DepthProof, AVoxelWithoutRecordedReturnsProvesNothing) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  proof.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
  EXPECT_EQ(count(proof.proven(kWallVoxel)), 0) << "an occupied voxel whose returns nobody recorded counts whole";
  proof.markWhole(kWallVoxel);
  EXPECT_EQ(count(proof.proven(kWallVoxel)), 0) << "a voxel marked whole proves nothing";
}

// Every pixel whose ray may pass through a cell must hold a return beyond it: one pixel without a
// measurement (NaN), without a return (+inf) or nearer (a thin post) spoils the cells it may see.
TEST(DepthProof, APixelWithoutAFarReturnSpoilsTheCellsItMaySee) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 0.0f, 1.9f}) {
    DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
    markWall(proof);
    DepthImage depth = wallAt(2.02);
    // The pixel column u = 34 sees x = (34 - 31.5) / 256 * z: 19.5 mm at z = 2.0, in sub-cell x = 3.
    for (int v = 0; v < 64; ++v) depth.at(34, v) = bad;
    proof.addView(depth, narrowCamera(), Eigen::Isometry3d::Identity());
    const DepthProof::Mask m = proof.proven(kWallVoxel);
    EXPECT_GT(count(m), 0) << bad << ": the cells this column cannot see stay proven";
    EXPECT_LT(count(m), 64) << bad;
    for (unsigned i = 0; i < 512; ++i) {
      const Eigen::AlignedBox3d c = proof.cellBox(kWallVoxel, 3, i);
      if (c.min().x() < 0.0195 && c.max().x() > 0.0195) {
        EXPECT_FALSE(isSet(m, i)) << bad << " sub-cell " << i;
      }
    }
  }
}

TEST(DepthProof, ACellOutsideTheImageOrBehindTheCameraIsNotProven) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  const std::array<std::uint16_t, 3> aside{static_cast<std::uint16_t>(kOrigin + 20), kOrigin,
                                           static_cast<std::uint16_t>(kOrigin + 40)};  // x = 1 m at 2 m: u = 160
  const std::array<std::uint16_t, 3> behind{kOrigin, kOrigin, static_cast<std::uint16_t>(kOrigin - 40)};
  proof.markSurface(aside, Eigen::Vector3f(1.0f, 0.0f, 2.049f), Eigen::Vector3f(1.05f, 0.05f, 2.05f));
  proof.markSurface(behind, Eigen::Vector3f(0.0f, 0.0f, -1.951f), Eigen::Vector3f(0.05f, 0.05f, -1.95f));
  proof.addView(DepthImage(64, 64, 1, 50.0f), narrowCamera(), Eigen::Isometry3d::Identity());
  EXPECT_EQ(count(proof.proven(aside)), 0);
  EXPECT_EQ(count(proof.proven(behind)), 0);
}

// Marks made after a proof take their sub-cells out of it; views added later prove more; views
// beyond the budget go, oldest first.
TEST(DepthProof, LaterReturnsUnproveAndLaterViewsProveMore) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  markWall(proof);
  EXPECT_EQ(count(proof.proven(kWallVoxel)), 0);
  proof.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
  EXPECT_EQ(count(proof.proven(kWallVoxel)), 64) << "the cached voxel tries the new view";
  proof.markSurface(kWallVoxel, Eigen::Vector3f(0.0f, 0.0f, 2.0f), Eigen::Vector3f(0.001f, 0.001f, 2.001f));
  EXPECT_EQ(count(proof.proven(kWallVoxel)), 63) << "a later return's sub-cell is no longer proven";
  proof.clear();
  EXPECT_EQ(proof.views(), 0u);
  EXPECT_EQ(proof.markedVoxels(), 0u);

  DepthProof small(kRes, 0.005, 10.0, 64 * 64 * sizeof(float) + 1024, kSpacing);
  small.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
  small.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
  EXPECT_EQ(small.views(), 1u) << "the budget holds one image: the oldest went";
  markWall(small);
  EXPECT_EQ(count(small.proven(kWallVoxel)), 64) << "the kept view still proves";
}

// A surface box reaching beyond the spill limit (or not finite) marks its own voxel whole too.
TEST(DepthProof, ABoxBeyondTheSpillLimitOrNotFiniteMarksItsVoxelWhole) {
  for (bool finite : {true, false}) {
    DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
    const float far = finite ? 2.0f : std::numeric_limits<float>::infinity();  // 2 m: 40 voxels
    proof.markSurface(kWallVoxel, Eigen::Vector3f(0.0f, 0.0f, 2.019f), Eigen::Vector3f(far, 0.05f, 2.021f));
    proof.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
    EXPECT_EQ(count(proof.proven(kWallVoxel)), 0) << (finite ? "beyond the spill limit" : "not finite");
  }
}


// A camera turned and moved (not the identity pose) at negative coordinates: the wall x = -2.02
// seen from (-0.01, -1.02, 0.48) looking along -x proves the layer of sub-cells in front of it by
// the margin, in the voxel [-2.05, -2.00) x [-1.05, -1.00) x [0.45, 0.50).
TEST(DepthProof, ProvesThroughATurnedCameraAtNegativeCoordinates) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  const std::array<std::uint16_t, 3> voxel{static_cast<std::uint16_t>(kOrigin - 41),
                                           static_cast<std::uint16_t>(kOrigin - 21),
                                           static_cast<std::uint16_t>(kOrigin + 9)};
  const Eigen::AlignedBox3d v = proof.cellBox(voxel, 0, 0);
  ASSERT_NEAR(v.min().x(), -2.05, 1e-12);
  ASSERT_NEAR(v.max().y(), -1.00, 1e-12);
  proof.markSurface(voxel, Eigen::Vector3f(-2.021f, -1.05f, 0.45f), Eigen::Vector3f(-2.019f, -1.0f, 0.5f));
  // Camera axes (OpenCV): z along -x of W, x along +y of W, y along -z of W.
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() << 0, 0, -1,  //
      1, 0, 0,                //
      0, -1, 0;
  X_WC.translation() = Eigen::Vector3d(-0.01, -1.025, 0.475);
  proof.addView(wallAt(2.01), narrowCamera(), X_WC);  // the wall x = -2.02 lies 2.01 m along the axis
  const DepthProof::Mask m = proof.proven(voxel);
  int front = 0;
  for (unsigned i = 0; i < 512; ++i) {
    const Eigen::AlignedBox3d c = proof.cellBox(voxel, 3, i);
    // Proven exactly when the cell's far face (toward -x) lies before the wall by the margin
    // (5 mm + 2.01 m / 256 = 12.9 mm): x_min >= -2.02 + 0.0129.
    const bool expected = c.min().x() >= -2.02 + 0.005 + 2.01 / 256.0 - 1e-9;
    EXPECT_EQ(isSet(m, i), expected) << "sub-cell " << i << " from x = " << c.min().x();
    front += expected;
  }
  EXPECT_EQ(front, 64) << "control: one layer of the voxel lies before the wall by the margin";
}

// A box of more than 65,536 sub-cells marks every voxel it reaches whole.
TEST(DepthProof, AVeryLargeBoxMarksEveryVoxelItReachesWhole) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  // 0.49 x 0.49 x 0.29 m from the wall voxel's corner: 79 x 79 x 47 sub-cells in 10 x 10 x 6 voxels.
  proof.markSurface(kWallVoxel, Eigen::Vector3f(0.0f, 0.0f, 2.0f), Eigen::Vector3f(0.49f, 0.49f, 2.29f));
  const std::array<std::uint16_t, 3> inside{static_cast<std::uint16_t>(kOrigin + 5), static_cast<std::uint16_t>(kOrigin + 5),
                                            static_cast<std::uint16_t>(kOrigin + 43)};
  for (const auto& key : {kWallVoxel, inside}) {
    EXPECT_EQ(count(proof.marked(key)), 512);
  }
  EXPECT_EQ(proof.markedVoxels(), 10u * 10u * 6u);
}

// A view whose rays pass a cell farther apart than the limit proves nothing there (an object
// thinner than their spacing could lie between them); within the limit the same view proves the
// layer before the wall. The narrow camera's rays lie 2.02 / 256 = 7.9 mm apart at the wall.
TEST(DepthProof, AViewWhoseRaysLieTooFarApartProvesNothing) {
  // (7.83 mm: above the centre's 2.0031 / 256 = 7.825 mm, below the far corners' 7.837 mm.)
  for (const double spacing : {0.00625, 0.0078, 0.00783, 0.0080}) {
    DepthProof proof(kRes, 0.005, 10.0, 1 << 20, spacing);
    markWall(proof);
    proof.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
    // The layer [2.000, 2.00625) has its far corners 2.00625 deep: rays 7.84 mm apart there.
    EXPECT_EQ(count(proof.proven(kWallVoxel)), spacing > 2.00625 / 256.0 ? 64 : 0) << spacing;
  }
}

// safety.provisional's bound: what views from anywhere could still prove of a voxel is every
// sub-cell no return marked, so it holds whatever a view proves, now or later; a voxel whose own
// returns nobody recorded (or that only a neighbour's box reaches) counts whole, as in proven().
TEST(DepthProof, ProvableIsEverySubCellNoReturnMarkedAndHoldsEveryProof) {
  DepthProof proof(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  EXPECT_EQ(count(proof.provable(kWallVoxel)), 0) << "no return recorded: nothing";
  markWall(proof);
  const DepthProof::Mask provable = proof.provable(kWallVoxel);
  EXPECT_EQ(count(provable), 512 - 64) << "the wall's layer [2.01875, 2.025) is marked";
  for (unsigned i = 0; i < 512; ++i) EXPECT_NE(isSet(provable, i), isSet(proof.marked(kWallVoxel), i)) << i;
  proof.addView(wallAt(2.02), narrowCamera(), Eigen::Isometry3d::Identity());
  const DepthProof::Mask proven = proof.proven(kWallVoxel);
  ASSERT_GT(count(proven), 0) << "control: the view proves the layer in front";
  for (unsigned i = 0; i < 512; ++i) {
    EXPECT_TRUE(!isSet(proven, i) || isSet(provable, i)) << "proven but not provable: sub-cell " << i;
  }
  EXPECT_LT(count(proven), count(provable)) << "behind the face nothing is proven, yet no return lies there";
  // A box spilling in from the voxel in front (z in [1.95, 2.0)) marks this voxel without a return of its own.
  DepthProof spill(kRes, 0.005, 10.0, 1 << 20, kSpacing);
  const std::array<std::uint16_t, 3> in_front{kOrigin, kOrigin, static_cast<std::uint16_t>(kOrigin + 39)};
  spill.markSurface(in_front, Eigen::Vector3f(0.0f, 0.0f, 1.995f), Eigen::Vector3f(0.05f, 0.05f, 2.003f));
  EXPECT_GT(count(spill.marked(kWallVoxel)), 0) << "control: the box reaches in";
  EXPECT_EQ(count(spill.provable(kWallVoxel)), 0);
  EXPECT_GT(count(spill.provable(in_front)), 0);
  proof.markWhole(kWallVoxel);
  EXPECT_EQ(count(proof.provable(kWallVoxel)), 0) << "marked whole: nothing";
}

}  // namespace
}  // namespace aonav
