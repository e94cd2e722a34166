// SPDX-License-Identifier: Apache-2.0
// Robustness: behaviour trees and the configuration (issue 11, items 3, 5, 6 and 10). Each hostile
// tree or config is written here, run through `aonav run` (one built-in episode) or `aonav config
// --print`, and must be refused with exit 2 naming the key or file, within seconds and a memory
// cap, with stderr and the transition log staying small.
#include <gtest/gtest.h>

#include "command_runner.hpp"
#include "support/fan_out_trees.hpp"

namespace aonav::testing {
namespace {

namespace fs = std::filesystem;

// A few seconds and 2 GiB for every hostile input; the runaway trees hung before the tick bound.
const CommandLimits kLimits{15.0, 2ull << 30, 0};

std::string treeXml(const std::string& body, const std::string& extra_trees = "") {
  return "<root BTCPP_format=\"4\" main_tree_to_execute=\"Navigate\"><BehaviorTree ID=\"Navigate\">" + body +
         "</BehaviorTree>" + extra_trees + "</root>\n";
}

// `aonav run` of one small built-in episode with the tree file and extra --set options.
CommandResult runTree(const ScratchDirectory& dir, const std::string& xml, const std::vector<std::string>& sets = {},
                      const CommandLimits& limits = kLimits) {
  const std::string tree = dir / "tree.xml";
  writeWholeFile(tree, xml);
  std::vector<std::string> args{"run", "--out", dir / "run", "--set", "executive.tree=" + tree,
                                "--set", "run.episodes=1", "--set", "sim.view_size=64"};
  for (const std::string& s : sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  return runAonav(args, limits);
}

std::uintmax_t sizeOr0(const fs::path& file) {
  std::error_code error;
  const auto size = fs::file_size(file, error);
  return error ? 0 : size;
}

// BehaviorTree.CPP reads -1 as "forever": around a node that always fails, the retry never ends
// inside one tick. Here it ends at executive.max_ticks_per_step with FAILURE and a named error.
TEST(HostileTrees, RetryForeverEndsAtTheTickBoundWithANamedError) {
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<RetryUntilSuccessful num_attempts="-1"><AlwaysFailure/></RetryUntilSuccessful>)"));
  EXPECT_REFUSED(r, "executive.max_ticks_per_step");
  EXPECT_NE(r.err.find("tree.xml"), std::string::npos) << r.describe();
  EXPECT_LT(r.err.size(), 2000u) << r.describe();
  EXPECT_LT(sizeOr0(dir.path() / "run" / "bt_transitions.log"), 17u << 20) << "the log is capped";
}

TEST(HostileTrees, RepeatForeverEndsAtTheTickBound) {
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<Repeat num_cycles="-1"><AlwaysSuccess/></Repeat>)"));
  EXPECT_REFUSED(r, "executive.max_ticks_per_step");
  EXPECT_LT(sizeOr0(dir.path() / "run" / "bt_transitions.log"), 17u << 20);
}

TEST(HostileTrees, ARecoveryNodeWithTwoBillionRetriesEndsAtTheTickBound) {
  ScratchDirectory dir;
  const CommandResult r = runTree(
      dir, treeXml(R"(<RecoveryNode number_of_retries="2000000000"><AlwaysFailure/><AlwaysSuccess/></RecoveryNode>)"));
  EXPECT_REFUSED(r, "executive.max_ticks_per_step");
}

// A root that stays RUNNING without ever acting or deciding used to be ticked 100000 times and end
// the episode as "RUNNING" with exit 0: a silent no-op. The tick budget spans root ticks too.
TEST(HostileTrees, ARunningRootThatNeverActsIsANamedError) {
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>)"));
  EXPECT_REFUSED(r, "executive.max_ticks_per_step");
}

TEST(HostileTrees, NegativeCountsOtherThanMinusOneAreRefusedAtLoad) {
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<Repeat num_cycles="-7"><AlwaysSuccess/></Repeat>)"));
  EXPECT_REFUSED(r, "num_cycles");
  EXPECT_NE(r.err.find("-7"), std::string::npos) << r.describe();
}

// 2 KB of SubTrees that each use the next twice: 2^20 nodes, cut at the configured bound.
TEST(HostileTrees, SubTreeFanOutStopsAtTheConfiguredNodeBound) {
  const std::string trees = subTreeFanOut(20);
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<SubTree ID="t0"/>)", trees), {"executive.max_tree_nodes=5000"});
  EXPECT_REFUSED(r, "more than 5000 nodes");
  EXPECT_NE(r.err.find("executive.max_tree_nodes"), std::string::npos) << r.describe();
}

// A typo in provider="..." used to run the primary model silently.
TEST(HostileTrees, AnUnknownProposeProviderIsALoadTimeErrorListingTheValidOnes) {
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<Sequence>
  <UpdateMap/>
  <Propose name="my_propose" provider="fallbak"/>
</Sequence>)"));
  EXPECT_REFUSED(r, "fallbak");
  for (const char* needle : {"tree.xml", "line 3", "my_propose", "primary", "fallback"}) {
    EXPECT_NE(r.err.find(needle), std::string::npos) << needle << ": " << r.describe();
  }
}

// The tree is built when the configuration is loaded, so even `aonav config --print` refuses it.
TEST(HostileTrees, ABadTreeIsRefusedWhenTheConfigurationIsLoaded) {
  ScratchDirectory dir;
  writeWholeFile(dir / "typo.xml", treeXml(R"(<Sequence><UpdateMap/><Repeat num_cylces="2"><Propose/></Repeat></Sequence>)"));
  const CommandResult r = runAonav({"config", "--print", "--set", "executive.tree=" + (dir / "typo.xml")}, kLimits);
  EXPECT_REFUSED(r, "num_cylces");
  EXPECT_NE(r.err.find("typo.xml"), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find("num_cycles"), std::string::npos) << r.describe();
}

// Names are bounded and port values quoted by a prefix: no error or log line repeats 300 KB.
TEST(HostileTrees, HugeNamesAndPortValuesAreNeverEchoedWhole) {
  const std::string big(300000, 'n');
  ScratchDirectory a;
  const CommandResult value = runTree(a, treeXml("<Repeat num_cycles=\"" + big + "\"><AlwaysSuccess/></Repeat>"));
  EXPECT_REFUSED(value, "num_cycles");
  EXPECT_LT(value.err.size(), 2000u) << value.describe();
  ScratchDirectory b;
  const CommandResult name = runTree(b, treeXml("<AlwaysSuccess name=\"" + big + "\"/>"));
  EXPECT_REFUSED(name, "longer than 256 bytes");
  EXPECT_LT(name.err.size(), 2000u) << name.describe();
  EXPECT_LT(sizeOr0(b.path() / "run" / "bt_transitions.log"), 1u << 20);
}

TEST(HostileTrees, ATreeFileOverItsFixedSizeLimitIsRefusedBeforeParsing) {
  ScratchDirectory dir;
  const std::string padding = "<!--" + std::string(2u << 20, 'x') + "-->";
  const CommandResult r = runTree(dir, treeXml("<AlwaysSuccess/>") + padding);
  EXPECT_REFUSED(r, "tree.xml");
  EXPECT_NE(r.err.find("1048576"), std::string::npos) << r.describe();
  EXPECT_LT(r.err.size(), 2000u);
}

// The transition log stops at executive.max_transition_log_bytes with one line saying so.
TEST(HostileTrees, TheTransitionLogIsCappedWithOneTruncationLine) {
  ScratchDirectory dir;
  const CommandResult r = runAonav({"run", "--out", dir / "run", "--set", "run.episodes=1", "--set", "sim.view_size=64",
                                    "--set", "executive.max_decisions=2", "--set",
                                    "executive.max_transition_log_bytes=3000"},
                                   CommandLimits{60.0, 2ull << 30, 0});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::string log = readWholeFile(dir.path() / "run" / "bt_transitions.log");
  EXPECT_LE(log.size(), 3000u + 200u);
  EXPECT_NE(log.find("truncated"), std::string::npos) << log.substr(log.size() > 300 ? log.size() - 300 : 0);
  EXPECT_NE(log.find("executive.max_transition_log_bytes"), std::string::npos);
}

// Writes past RLIMIT_FSIZE fail with EFBIG, as on a full disk: the log write is checked and the
// error names the file. The limit lies above every file written before the episode (setup.json,
// about 4.6 kB, is the largest) and below the transition log of five decisions (about 13 kB).
TEST(HostileTrees, AFailedTransitionLogWriteIsAnErrorNamingTheFile) {
  ScratchDirectory dir;
  const CommandResult r = runAonav({"run", "--out", dir / "run", "--set", "run.episodes=1", "--set", "sim.view_size=64",
                                    "--set", "executive.max_decisions=5"},
                                   CommandLimits{60.0, 2ull << 30, 8000});
  // Under an 8000-byte file limit the first transition log to pass it is named: the text log or
  // the episode's Groot2 replay file (its tree XML alone is over 8000 bytes).
  EXPECT_REFUSED(r, "aonav run: error: ");
  EXPECT_TRUE(r.err.find("bt_transitions.log") != std::string::npos ||
              r.err.find("btlog/repair/1.btlog") != std::string::npos)
      << r.describe();
}

// ---- configuration ----

TEST(HostileConfig, AConfigFileOverItsFixedSizeLimitIsRefusedBeforeParsing) {
  ScratchDirectory dir;
  std::string list = "map:\n  resolution:\n";
  while (list.size() < (3u << 20)) list += "    - 1\n";
  writeWholeFile(dir / "big.yaml", list);
  const CommandResult r = runAonav({"config", "--print", "--config", dir / "big.yaml"}, kLimits);
  EXPECT_REFUSED(r, "big.yaml");
  EXPECT_NE(r.err.find("262144"), std::string::npos) << r.describe();
  EXPECT_LT(r.err.size(), 2000u) << "the value is not echoed";
}

// Under the size limit, a bad value that is a long list is described, not echoed.
TEST(HostileConfig, ABadValueIsQuotedByAShortPrefixOnly) {
  ScratchDirectory dir;
  std::string list = "map:\n  resolution: [";
  while (list.size() < (200u << 10)) list += "1, ";
  list += "1]\n";
  writeWholeFile(dir / "list.yaml", list);
  const CommandResult a = runAonav({"config", "--print", "--config", dir / "list.yaml"}, kLimits);
  EXPECT_REFUSED(a, "map.resolution");
  EXPECT_LT(a.err.size(), 2000u) << a.describe();
  writeWholeFile(dir / "text.yaml", "llm:\n  low:\n    provider: " + std::string(200000, 'q') + "\n");
  const CommandResult b = runAonav({"config", "--print", "--config", dir / "text.yaml"}, kLimits);
  EXPECT_REFUSED(b, "llm.low.provider");
  EXPECT_LT(b.err.size(), 2000u) << b.describe();
}

TEST(HostileConfig, AHugeSetValueOrKeyIsQuotedByAShortPrefixOnly) {
  const std::string huge(100000, 'z');
  const CommandResult a = runAonav({"config", "--print", "--set", "llm.high.provider=" + huge}, kLimits);
  EXPECT_REFUSED(a, "llm.high.provider");
  EXPECT_LT(a.err.size(), 2000u) << a.describe();
  const CommandResult b = runAonav({"config", "--print", "--set", "map." + huge + "=1"}, kLimits);
  EXPECT_REFUSED(b, "unknown key");
  EXPECT_LT(b.err.size(), 2000u) << b.describe();
  const CommandResult c = runAonav({"config", "--print", "--set", huge}, kLimits);
  EXPECT_REFUSED(c, "--set");
  EXPECT_LT(c.err.size(), 2000u) << c.describe();
  const CommandResult d = runAonav({"config", "--print", "--set", "sim.scene=" + huge}, kLimits);
  EXPECT_REFUSED(d, "sim.scene");
  EXPECT_LT(d.err.size(), 2000u) << d.describe();
}

TEST(HostileConfig, ADirectoryGivenAsTheConfigIsRefusedByName) {
  ScratchDirectory dir;
  fs::create_directories(dir.path() / "confdir");
  const CommandResult r = runAonav({"config", "--print", "--config", dir / "confdir"}, kLimits);
  EXPECT_REFUSED(r, "confdir");
}

TEST(HostileConfig, AComplexKeyIsRefused) {
  ScratchDirectory dir;
  writeWholeFile(dir / "complex.yaml", "? [a, b]\n: 1\n");
  EXPECT_REFUSED(runAonav({"config", "--print", "--config", dir / "complex.yaml"}, kLimits), "plain text");
  writeWholeFile(dir / "nested.yaml", "map:\n  ? {x: 1}\n  : 2\n");
  EXPECT_REFUSED(runAonav({"config", "--print", "--config", dir / "nested.yaml"}, kLimits), "plain text");
}

TEST(HostileConfig, DeepNestingIsRefusedNotAStackOverflow) {
  ScratchDirectory dir;
  writeWholeFile(dir / "deep.yaml", "map:\n  resolution: " + std::string(100000, '[') + "\n");
  EXPECT_REFUSED(runAonav({"config", "--print", "--config", dir / "deep.yaml"}, kLimits), "deep.yaml");
}

TEST(HostileConfig, IncludedFilesHaveTheirOwnFixedSizeLimit) {
  ScratchDirectory dir;
  writeWholeFile(dir / "prompt.txt", std::string(2u << 20, 'p'));
  const CommandResult r = runAonav({"config", "--print", "--set", "llm.prompts.retry=" + (dir / "prompt.txt")}, kLimits);
  EXPECT_REFUSED(r, "prompt.txt");
  EXPECT_NE(r.err.find("llm.prompts.retry"), std::string::npos) << r.describe();
  fs::create_directories(dir.path() / "treedir");
  EXPECT_REFUSED(runAonav({"config", "--print", "--set", "executive.tree=" + (dir / "treedir")}, kLimits), "treedir");
}

// The new keys exist (config --print shows them) and their values are checked by name.
TEST(HostileConfig, TheTreeBoundsAreValidatedAndNamed) {
  const CommandResult printed = runAonav({"config", "--print"}, kLimits);
  ASSERT_EQ(printed.exit_code, 0) << printed.describe();
  for (const char* key : {"max_ticks_per_step:", "max_tree_nodes:", "max_transition_log_bytes:"}) {
    EXPECT_NE(printed.out.find(key), std::string::npos) << key;
  }
  EXPECT_REFUSED(runAonav({"config", "--print", "--set", "executive.max_ticks_per_step=0"}, kLimits),
                 "executive.max_ticks_per_step = 0");
  EXPECT_REFUSED(runAonav({"config", "--print", "--set", "executive.max_tree_nodes=-3"}, kLimits),
                 "executive.max_tree_nodes = -3");
  EXPECT_REFUSED(runAonav({"config", "--print", "--set", "executive.max_transition_log_bytes=many"}, kLimits),
                 "executive.max_transition_log_bytes = many");
}

// Found by the hostile-input campaign: degrees="1e308" was quoted as a 309-digit number.
TEST(HostileTrees, AnAbsurdPortNumberIsQuotedShort) {
  ScratchDirectory dir;
  const CommandResult r = runTree(dir, treeXml(R"(<TurnAndReobserve degrees="1e308"/>)"));
  EXPECT_REFUSED(r, "port degrees = 1e+308");
  EXPECT_LT(r.err.size(), 400u) << r.err;
}

}  // namespace
}  // namespace aonav::testing
