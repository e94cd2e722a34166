// SPDX-License-Identifier: Apache-2.0
// `aonav compare --arms` refuses an arm given twice (issue 27: off,off was accepted, the arm run into
// one folder and compared with itself), naming the arm, before anything is written. Runs the built
// aonav as a child.
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "robustness/command_runner.hpp"
#include "support/result_files.hpp"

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

// Review of issue 27 item 7 (L7): each arm's folder was checked only when that arm started, so the
// arms before it ran (and could spend model money) before a later arm's refusal. Every arm's folder
// is checked before the first arm runs.
TEST(CompareCommand, EveryArmsFolderIsCheckedBeforeTheFirstArmRuns) {
  namespace fs = std::filesystem;
  ScratchDirectory dir;
  const std::string out = dir / "cmp";
  const std::vector<std::string> args = {"compare", "--arms", "off,check", "--out", out, "--set", "run.episodes=1",
                                         "--set", "sim.view_size=64", "--set", "executive.max_decisions=2",
                                         "--set", "sim.max_steps=40"};
  const CommandResult first = runAonav(args, testing::CommandLimits{240.0});
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  // The first arm has its episode to run again; the second arm's row names a setup its folder does not hold.
  fs::remove(fs::path(out) / "off" / "results.jsonl");
  nlohmann::json row = testing::jsonLines(fs::path(out) / "check" / "results.jsonl").front();
  row["setup_sha256"] = std::string(64, 'f');
  testing::writeWholeFile(fs::path(out) / "check" / "results.jsonl", row.dump() + "\n");
  const CommandResult again = runAonav(args, testing::CommandLimits{240.0});
  EXPECT_REFUSED(again, "setup_sha256 ffffffffffffffff... of the row is not in");
  EXPECT_FALSE(fs::exists(fs::path(out) / "off" / "results.jsonl")) << "the first arm did not run: " << again.describe();
}

TEST(CompareCommand, DistinctArmsArePlanned) {
  ScratchDirectory dir;
  const CommandResult r =
      runAonav({"compare", "--arms", "off,check,repair", "--out", dir / "cmp", "--set", "run.episodes=1", "--dry-run"});
  EXPECT_EQ(r.exit_code, 0) << r.describe();
}

}  // namespace
}  // namespace aonav
