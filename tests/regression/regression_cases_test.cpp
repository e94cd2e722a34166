// SPDX-License-Identifier: Apache-2.0
// One GoogleTest test per case folder under tests/regression/cases (or AONAV_REGRESSION_CASES, a
// path list separated by ':'), discovered when the tests run, so a new case needs no rebuild.
#include <cctype>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/evaluation/regression.hpp"
#include "aonav/planning/path_repairer.hpp"

namespace {

class RegressionCaseTest : public testing::Test {
 public:
  explicit RegressionCaseTest(std::string directory) : directory_(std::move(directory)) {}

  void TestBody() override {
    const aonav::evaluation::RegressionCase c = aonav::evaluation::readCase(directory_);
    const aonav::evaluation::CaseResult r = aonav::evaluation::runCase(c);
    ASSERT_NE(r.status, "error") << directory_ << ": " << r.error;
    ASSERT_TRUE(c.has_expectations) << directory_ << ": no expect.yaml (aonav regress --update " << directory_ << ")";
    for (const auto& p : r.proposals) {
      for (const auto& f : p.failures) ADD_FAILURE() << directory_ << " proposal " << p.id << ": " << f;
    }
    EXPECT_EQ(r.status, "pass");
  }

 private:
  std::string directory_;
};

std::string testName(const std::string& name) {
  std::string out;
  for (char ch : name) out += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  aonav::planning::setPlannerSeed(1);
  std::vector<std::string> roots;
  const char* env = std::getenv("AONAV_REGRESSION_CASES");
  std::stringstream list(env != nullptr && *env != '\0' ? env : AONAV_REGRESSION_CASES_DIR);
  std::string root;
  while (std::getline(list, root, ':')) {
    if (!root.empty()) roots.push_back(root);
  }
  std::vector<std::string> cases;
  try {
    cases = aonav::evaluation::findCases(roots);
  } catch (const std::exception& e) {
    std::cerr << "regression cases: " << e.what() << "\n";
    return 1;
  }
  for (const std::string& dir : cases) {
    std::string name = dir.substr(dir.find_last_of('/') + 1);
    testing::RegisterTest("RegressionCase", testName(name).c_str(), nullptr, nullptr, __FILE__, __LINE__,
                          [dir]() -> testing::Test* { return new RegressionCaseTest(dir); });
  }
  return RUN_ALL_TESTS();
}
