// SPDX-License-Identifier: Apache-2.0
// Every error aonav prints on stderr is redacted as its last step (issue 27): a message quoting an
// input or the command line never shows a base_url's user:password@ or ?key=, nor the value of a key
// variable. Runs the built aonav as a child.
#include <string>

#include <gtest/gtest.h>

#include "robustness/command_runner.hpp"

namespace aonav {
namespace {

using testing::CommandResult;
using testing::runAonav;
using testing::ScratchDirectory;

TEST(ErrorMessages, AnErrorQuotingAKeysValueOrAUrlsCredentialsIsRedacted) {
  ScratchDirectory dir;
  const std::string key = "mysecret9";  // short and plain: no shape detector would call it a key
  // The missing episode file's name holds the key and a URL with credentials; the error names it.
  const CommandResult r = runAonav({"run", "--episodes", "http://alice:pw123@host/" + key + "?key=QKEY77", "--out",
                                    dir / "out", "--set", "llm.low.api_key_env=AONAV_TEST_KEY"},
                                   {}, "", {{"AONAV_TEST_KEY", key}});
  EXPECT_REFUSED(r, "[REDACTED]");
  for (const char* secret : {"pw123", "QKEY77", "mysecret9"}) EXPECT_EQ(r.err.find(secret), std::string::npos) << secret;
  // A command-line error (CLI11) quoting an unexpected argument.
  const CommandResult parse = runAonav({"config", "--print", "http://bob:pw456@host/v1"});
  EXPECT_EQ(parse.exit_code, 2) << parse.describe();
  EXPECT_NE(parse.err.find("[REDACTED]@host"), std::string::npos) << parse.describe();
  EXPECT_EQ(parse.err.find("pw456"), std::string::npos) << parse.describe();
}

}  // namespace
}  // namespace aonav
