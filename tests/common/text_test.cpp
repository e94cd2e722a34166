// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/text.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/common/path_io.hpp"

namespace aonav {
namespace {

std::string message(const std::function<void()>& call) {
  try {
    call();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(ReadTextFile, RefusesAFileLargerThanItsLimitNamingTheLimit) {
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_text_limit_test.txt").string();
  std::ofstream(file) << std::string(1000, 'x');
  EXPECT_EQ(readTextFile(file, 1000, "limits.x").size(), 1000u);
  const std::string why = message([&] { readTextFile(file, 999, "limits.x"); });
  EXPECT_NE(why.find(file), std::string::npos) << why;
  EXPECT_NE(why.find("1000 bytes"), std::string::npos) << why;
  EXPECT_NE(why.find("limits.x = 999"), std::string::npos) << why;
  std::filesystem::remove(file);
}

TEST(JsonNesting, CountsBracketsOutsideStringsOnly) {
  EXPECT_NO_THROW(requireJsonNesting("[[[1]]]", "a", 3));
  EXPECT_NE(message([] { requireJsonNesting("[[[[1]]]]", "doc.json", 3); }).find("doc.json"), std::string::npos);
  // Brackets and escaped quotes inside strings do not count.
  EXPECT_NO_THROW(requireJsonNesting(R"(["[[[[\"[[[[", {"k": "{{{{"}])", "a", 2));
}

TEST(JsonNesting, ADeepPathFileIsAnErrorNotAStackOverflow) {
  const std::string deep = "{\"points\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  const std::string why = message([&] { parsePathJson(deep, "deep.json"); });
  EXPECT_NE(why.find("deep.json"), std::string::npos) << why;
  EXPECT_NE(why.find("deeper than"), std::string::npos) << why;
}

TEST(ShortPrefix, CutsLongValuesAndSaysHowLongTheyWere) {
  EXPECT_EQ(shortPrefix("short", 80), "short");
  EXPECT_EQ(shortPrefix(std::string(200, 'a'), 10), std::string(10, 'a') + "... (200 bytes)");
  // Never cuts a UTF-8 character in half: "é" is two bytes.
  const std::string cut = shortPrefix("a\xc3\xa9" + std::string(20, 'b'), 2);
  EXPECT_EQ(cut.substr(0, 1), "a");
  EXPECT_EQ(cut.substr(1, 3), "...");
}

}  // namespace
}  // namespace aonav
