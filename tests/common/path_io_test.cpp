// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/path_io.hpp"

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"

namespace aonav {
namespace {

TEST(PathJson, RoundTripsPoints) {
  const Path3 path{{0.0, 0.0, 0.0}, {1.5, -2.25, 0.125}};
  const Path3 back = parsePathJson(pathToJson(path), "inline");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[1].x(), 1.5);
  EXPECT_DOUBLE_EQ(back[1].y(), -2.25);
  EXPECT_DOUBLE_EQ(back[1].z(), 0.125);
}

TEST(PathJson, RejectsMalformedPointNamingItsIndex) {
  try {
    parsePathJson(R"({"points": [[0,0,0], [1, "a", 0]]})", "p.json");
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("p.json: points[1]"), std::string::npos) << e.what();
  }
}

TEST(PathJson, RejectsMissingPointsAndBadJson) {
  EXPECT_THROW(parsePathJson(R"({"pts": []})", "x"), InvalidArgument);
  EXPECT_THROW(parsePathJson("{not json", "x"), InvalidArgument);
  EXPECT_THROW(parsePathJson(R"({"points": []})", "x"), InvalidArgument);
  EXPECT_THROW(parsePathJson(R"({"points": [[0, 0]]})", "x"), InvalidArgument);
  // A number JSON cannot hold (found by aonav_path_json_fuzz) is a named error, not an abort.
  EXPECT_THROW(parsePathJson(R"({"points": [[1e400, 0, 0]]})", "x"), InvalidArgument);
}

TEST(PathJson, MissingFileIsANamedError) {
  try {
    readPathFile("/nonexistent/path.json");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/path.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace aonav
