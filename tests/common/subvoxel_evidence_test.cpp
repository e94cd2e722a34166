// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/subvoxel_evidence.hpp"

#include <algorithm>
#include <vector>

#include <gtest/gtest.h>

namespace aonav {
namespace {

using Box = SubVoxelEvidence::Box;

Box box(float lo_y, float hi_y, bool partial) {
  return Box{Eigen::Vector3f(0.0f, lo_y, 0.0f), Eigen::Vector3f(0.05f, hi_y, 0.05f), partial};
}

// Issue 23: how views' accounts of one voxel join (SubVoxelEvidence::join): the box is the union of
// every account; the voxel is partial until an account with returns in it and none partial arrives.
TEST(SubVoxelEvidence, AccountsJoinAsAUnionAndOnlyAWholeOwnAccountVouches) {
  SubVoxelEvidence e;
  // A box reaching in from a neighbouring voxel's return vouches for nothing here.
  e.join(1, 2, 3, box(0.040f, 0.050f, false), /*own=*/false);
  const Box* b = e.find(1, 2, 3);
  ASSERT_NE(b, nullptr);
  EXPECT_TRUE(b->partial) << "a spill alone is no account of the voxel";
  // A partial account with returns in the voxel widens the box; still partial.
  e.join(1, 2, 3, box(0.010f, 0.020f, true), true);
  EXPECT_TRUE(b->partial);
  EXPECT_FLOAT_EQ(b->lo.y(), 0.010f);
  EXPECT_FLOAT_EQ(b->hi.y(), 0.050f);
  // A whole account vouches, and every box joined so far stays in the union.
  e.join(1, 2, 3, box(0.030f, 0.032f, false), true);
  EXPECT_FALSE(b->partial);
  EXPECT_FLOAT_EQ(b->lo.y(), 0.010f);
  EXPECT_FLOAT_EQ(b->hi.y(), 0.050f);
  // A partial account after it still widens the box, and leaves the voxel vouched for.
  e.join(1, 2, 3, box(0.000f, 0.045f, true), true);
  EXPECT_FALSE(b->partial);
  EXPECT_FLOAT_EQ(b->lo.y(), 0.000f);
  // Other voxels are untouched; a first whole account is whole at once.
  EXPECT_EQ(e.find(1, 2, 4), nullptr);
  e.join(1, 2, 4, box(0.0f, 0.01f, false), true);
  EXPECT_FALSE(e.find(1, 2, 4)->partial);
  EXPECT_EQ(e.size(), 2u);
}

// The same accounts in any order give the same box and the same flag.
TEST(SubVoxelEvidence, AccountsJoinTheSameInAnyOrder) {
  struct Account {
    Box box;
    bool own;
  };
  const std::vector<Account> accounts = {{box(0.040f, 0.050f, false), false},
                                         {box(0.010f, 0.020f, true), true},
                                         {box(0.030f, 0.032f, false), true}};
  std::vector<size_t> order = {0, 1, 2};
  SubVoxelEvidence first;
  for (size_t i : order) first.join(0, 0, 0, accounts[i].box, accounts[i].own);
  int orders = 0;
  while (std::next_permutation(order.begin(), order.end())) {
    SubVoxelEvidence e;
    for (size_t i : order) e.join(0, 0, 0, accounts[i].box, accounts[i].own);
    EXPECT_EQ(e.find(0, 0, 0)->lo, first.find(0, 0, 0)->lo);
    EXPECT_EQ(e.find(0, 0, 0)->hi, first.find(0, 0, 0)->hi);
    EXPECT_EQ(e.find(0, 0, 0)->partial, first.find(0, 0, 0)->partial);
    ++orders;
  }
  EXPECT_EQ(orders, 5);
  EXPECT_FALSE(first.find(0, 0, 0)->partial) << "control: the whole account vouches in every order";
}

}  // namespace
}  // namespace aonav
