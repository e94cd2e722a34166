// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/answer_parser.hpp"

#include <chrono>

#include <gtest/gtest.h>

namespace aonav::llm {
namespace {

const std::set<int> kIds = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};

TEST(LowLevelParser, FencedJsonWithProseAround) {
  const auto a = parseLowLevelAnswer(
      "Looking at the image, the sofa is on the left.\n```json\n{\"Waypoints\": [7, 12], \"Paths\": [[1, 4, 7], [2, 12]]}\n```\nHope this helps!",
      kIds);
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->waypoints, (std::vector<int>{7, 12}));
  EXPECT_EQ(a->paths[0], (std::vector<int>{1, 4, 7}));
  EXPECT_TRUE(a->repairs.empty());
}

TEST(LowLevelParser, BareJsonStringIdsAndOddKeys) {
  const auto a = parseLowLevelAnswer(R"(Answer: {"waypoints": ["3"], "paths": [["#1", "marker 3"]]} done)", kIds);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->paths[0], (std::vector<int>{1, 3}));
}

TEST(LowLevelParser, CountsDisagreeAndUnknownIdsAreRepaired) {
  const auto a = parseLowLevelAnswer(R"({"Waypoints": [5], "Paths": [[1, 99, 5], [2, 6], [3], [4, 8]]})", kIds);
  ASSERT_TRUE(a);
  ASSERT_EQ(a->paths.size(), 3u) << "at most three";
  EXPECT_EQ(a->paths[0], (std::vector<int>{1, 5}));
  EXPECT_EQ(a->waypoints, (std::vector<int>{5, 6, 3})) << "each path's end is its waypoint";
  EXPECT_FALSE(a->repairs.empty());
}

TEST(LowLevelParser, FlatPathAndWaypointsOnly) {
  const auto flat = parseLowLevelAnswer(R"({"Waypoints": [4], "Paths": [1, 2, 4]})", kIds);
  ASSERT_TRUE(flat);
  EXPECT_EQ(flat->paths[0], (std::vector<int>{1, 2, 4}));
  const auto only = parseLowLevelAnswer(R"({"Waypoints": [4, 9]})", kIds);
  ASSERT_TRUE(only);
  EXPECT_EQ(only->paths.size(), 2u);
}

TEST(LowLevelParser, FailuresAreNamed) {
  EXPECT_EQ(parseLowLevelAnswer("", kIds).error().code, "empty_answer");
  EXPECT_EQ(parseLowLevelAnswer("I cannot see any floor.", kIds).error().code, "no_json");
  EXPECT_EQ(parseLowLevelAnswer(R"({"Waypoints": [], "Paths": [[77, 88]]})", kIds).error().code, "no_paths");
  EXPECT_EQ(parseLowLevelAnswer(R"({"Paths": [[1, 2)", kIds).error().code, "no_json") << "truncated JSON";
}

TEST(HighLevelParser, ActionIdsStopAndErrors) {
  const auto a = parseHighLevelAnswer(
      "```json\n{\"Thought\": \"the kitchen is ahead\", \"New Planning\": \"go in\", \"Action\": \"2\"}\n```", {1, 2, 3});
  ASSERT_TRUE(a);
  EXPECT_EQ(a->candidate, 2);
  EXPECT_EQ(a->thought, "the kitchen is ahead");
  EXPECT_EQ(a->new_planning, "go in");
  EXPECT_EQ(parseHighLevelAnswer(R"({"Thought": "here", "Action": "Stop"})", {1})->candidate, -1);
  EXPECT_EQ(parseHighLevelAnswer(R"({"Action": 7})", {1, 2}).error().code, "unknown_candidate");
  EXPECT_EQ(parseHighLevelAnswer(R"({"Action": "left"})", {1}).error().code, "no_action");
  EXPECT_EQ(parseHighLevelAnswer("no idea", {1}).error().code, "no_json");
}

}  // namespace
}  // namespace aonav::llm

namespace aonav::llm {
namespace {

// An id too large for an int (found by aonav_answer_parser_fuzz under UBSan) is not an id.
TEST(LowLevelParser, IdsBeyondTheIntRangeAreNotIds) {
  const std::set<int> ids = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  const auto a = parseLowLevelAnswer(R"({"Waypoints": [7, 12], "Paths": [[1, 4, 7e12], [2, -9e18, 12]]})", ids);
  ASSERT_TRUE(a);
  for (const auto& path : a->paths) {
    for (int id : path) EXPECT_TRUE(ids.count(id)) << id;
  }
}

}  // namespace
}  // namespace aonav::llm

namespace aonav::llm {
namespace {

// Issue 11, item 6: the JSON search is quadratic in the worst case, so answers are bounded
// (kMaxAnswerChars) and the worst answers within the bound still parse quickly.
TEST(AnswerParsers, HostileAnswersAreBoundedInSizeAndTime) {
  const std::set<int> ids = {1, 2, 3};
  const std::string too_long(kMaxAnswerChars + 1, ' ');
  std::string padded = R"({"Waypoints": [1], "Paths": [[1]]})";
  padded += std::string(kMaxAnswerChars, ' ');
  EXPECT_EQ(parseLowLevelAnswer(padded, ids).error().code, "answer_too_long");
  EXPECT_EQ(parseHighLevelAnswer(padded, ids).error().code, "answer_too_long");
  EXPECT_NE(parseLowLevelAnswer(padded, ids).error().message.find(std::to_string(kMaxAnswerChars)), std::string::npos);
  for (const std::string& unit : {std::string("{"), std::string("{\""), std::string("{[1,"), std::string("{}")}) {
    std::string hostile;
    while (hostile.size() + unit.size() <= kMaxAnswerChars) hostile += unit;
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_FALSE(parseLowLevelAnswer(hostile, ids));
    EXPECT_FALSE(parseHighLevelAnswer(hostile, ids));
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.0) << unit;
  }
}

}  // namespace
}  // namespace aonav::llm
