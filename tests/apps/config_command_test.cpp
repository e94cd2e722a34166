// SPDX-License-Identifier: Apache-2.0
// `aonav config --print` refuses settings that would make the run's accounts meaningless: a price in
// llm.prices that is negative, not finite or absurd (issue 27: with a negative price llm.budget_usd
// never stopped a run), and a budget that is not a finite amount >= 0. Runs the built aonav as a child.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "robustness/command_runner.hpp"

namespace aonav {
namespace {

using testing::CommandResult;
using testing::runAonav;

CommandResult printConfig(const std::vector<std::string>& sets) {
  std::vector<std::string> args = {"config", "--print", "--set", "llm.low.provider=openai",
                                   "--set", "llm.low.model=m1"};
  for (const std::string& s : sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  return runAonav(args);
}

TEST(ConfigCommand, APriceThatIsNegativeNotFiniteOrAbsurdIsRefusedNamingTheKeyAndValue) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"{input_per_mtok: -1, output_per_mtok: 2}", "llm.prices[\"m1\"].input_per_mtok = -1"},
      {"{input_per_mtok: 1, output_per_mtok: .nan}", "llm.prices[\"m1\"].output_per_mtok = nan"},
      {"{input_per_mtok: .inf, output_per_mtok: 2}", "llm.prices[\"m1\"].input_per_mtok = inf"},
      {"{input_per_mtok: 1e308, output_per_mtok: 2}", "llm.prices[\"m1\"].input_per_mtok = 1e+308"}};
  for (const auto& [price, message] : bad) {
    const CommandResult r = printConfig({"llm.prices.m1=" + price});
    EXPECT_REFUSED(r, message);
  }
  const CommandResult fine = printConfig({"llm.prices.m1={input_per_mtok: 2.5, output_per_mtok: 10}"});
  EXPECT_EQ(fine.exit_code, 0) << fine.describe();
}

TEST(ConfigCommand, ABudgetThatIsNegativeOrNotFiniteIsRefused) {
  for (const char* budget : {"-1", ".nan", ".inf"}) {
    const CommandResult r = printConfig({std::string("llm.budget_usd=") + budget});
    EXPECT_REFUSED(r, "llm.budget_usd = ");
  }
}

// Issue 27: a key in base_url (user:password@ or ?key=) and the configured key's value were printed.
TEST(ConfigCommand, PrintRedactsCredentialsInBaseUrlAndTheKeysValue) {
  const std::string key = "ab\"cd\\ef/gh";  // short, few class changes, with JSON's special characters
  const CommandResult r = runAonav({"config", "--print", "--set", "llm.low.provider=openai",
                                    "--set", "llm.low.base_url=https://alice:pw123@llm.example/v1?key=QKEY77",
                                    "--set", "llm.low.api_key_env=AONAV_TEST_KEY",
                                    "--set", "llm.high.model=model-" + std::string("ab%22cd%5Cef%2Fgh")},
                                   {}, "", {{"AONAV_TEST_KEY", key}});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.out.find("base_url: https://[REDACTED]@llm.example/v1?key=[REDACTED]"), std::string::npos) << r.out;
  for (const std::string& secret : {std::string("pw123"), std::string("alice"), std::string("QKEY77"),
                                    std::string("ab%22cd%5Cef%2Fgh")}) {
    EXPECT_EQ(r.out.find(secret), std::string::npos) << secret;
  }
  EXPECT_NE(r.out.find("api_key_env: AONAV_TEST_KEY"), std::string::npos) << "the variable's name is kept";
}

}  // namespace
}  // namespace aonav
