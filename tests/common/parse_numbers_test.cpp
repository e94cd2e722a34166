// SPDX-License-Identifier: Apache-2.0
#include <string>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav {
namespace {

// The message parseNumbers throws for `text`, or "" when it accepts it.
std::string refusal(const std::string& text, size_t expected = 0) {
  try {
    parseNumbers(text, "--pose", expected);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(ParseNumbers, ReadsFiniteNumbers) {
  const std::vector<double> v = parseNumbers("1 2.5 -3e-2 0x10", "--pose", 4);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_DOUBLE_EQ(v[1], 2.5);
  EXPECT_DOUBLE_EQ(v[2], -0.03);
  EXPECT_DOUBLE_EQ(v[3], 16.0);
}

TEST(ParseNumbers, RefusesNonFiniteTokensNamingTheOptionAndToken) {
  for (const std::string token : {"nan", "NaN", "-nan", "inf", "-inf", "infinity", "nan(0x1)"}) {
    const std::string message = refusal("1 " + token + " 3");
    EXPECT_NE(message.find("--pose"), std::string::npos) << token << ": " << message;
    EXPECT_NE(message.find("\"" + token + "\""), std::string::npos) << token << ": " << message;
    EXPECT_NE(message.find("not a finite number"), std::string::npos) << token << ": " << message;
  }
}

TEST(ParseNumbers, RefusesNumbersBeyondADouble) {
  const std::string message = refusal("1e400 0");
  EXPECT_NE(message.find("\"1e400\""), std::string::npos) << message;
  EXPECT_NE(message.find("out of the range"), std::string::npos) << message;
}

TEST(ParseNumbers, QuotesAHugeTokenShortened) {
  const std::string token(100000, '7');  // 1e99999: out of range
  const std::string message = refusal(token);
  EXPECT_LT(message.size(), 400u);
  EXPECT_NE(message.find("100000 bytes"), std::string::npos) << message.substr(0, 300);
}

TEST(ParseNumbers, StillCountsAndRejectsText) {
  EXPECT_NE(refusal("1 2 3", 4).find("expected 4 numbers, found 3"), std::string::npos);
  EXPECT_NE(refusal("1 x 3").find("\"x\" is not a number"), std::string::npos);
  EXPECT_NE(refusal("1.5.5").find("\"1.5.5\" is not a number"), std::string::npos);
}

}  // namespace
}  // namespace aonav
