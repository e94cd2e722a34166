// SPDX-License-Identifier: Apache-2.0
// `aonav compare --arms` refuses an arm given twice (issue 27: off,off was accepted, the arm run into
// one folder and compared with itself), naming the arm, before anything is written. Runs the built
// aonav as a child.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "robustness/command_runner.hpp"

namespace aonav {
namespace {

using testing::CommandResult;
using testing::runAonav;
using testing::ScratchDirectory;

TEST(CompareCommand, AnArmGivenTwiceIsRefusedNamingItBeforeAnythingIsWritten) {
  ScratchDirectory dir;
  const std::string out = dir / "cmp";
  for (const char* arms : {"off,off", "off,repair,off", "check,check"}) {
    const CommandResult r = runAonav({"compare", "--arms", arms, "--out", out, "--set", "run.episodes=1"});
    const std::string arm = std::string(arms).substr(0, std::string(arms).find(','));
    EXPECT_REFUSED(r, "--arms = " + std::string(arms) + ": arm " + arm + " twice");
    EXPECT_FALSE(std::filesystem::exists(out)) << arms;
    const CommandResult dry = runAonav({"compare", "--arms", arms, "--out", out, "--dry-run"});
    EXPECT_REFUSED(dry, "arm " + arm + " twice");
  }
}

TEST(CompareCommand, DistinctArmsArePlanned) {
  ScratchDirectory dir;
  const CommandResult r =
      runAonav({"compare", "--arms", "off,check,repair", "--out", dir / "cmp", "--set", "run.episodes=1", "--dry-run"});
  EXPECT_EQ(r.exit_code, 0) << r.describe();
}

}  // namespace
}  // namespace aonav
