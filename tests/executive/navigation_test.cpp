// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/navigation.hpp"
#include "aonav/evaluation/regression.hpp"

#include <filesystem>
#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>

#include "aonav/resources.hpp"
#include "aonav/sim/episode_generator.hpp"

namespace aonav::executive {
namespace {

sim::Episode oneEpisode(const sim::Scene& scene, unsigned seed, double min_geodesic, double max_geodesic) {
  sim::EpisodeGenParams gen;
  gen.count = 1;
  gen.seed = seed;
  gen.min_geodesic = min_geodesic;
  gen.max_geodesic = max_geodesic;
  return sim::generateEpisodes(scene, gen).front();
}

std::optional<std::string> none(const std::string&) { return std::nullopt; }

TEST(Navigation, EveryShippedTreeLoadsWithTheRegisteredNodes) {
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  const std::string* xml = resources::find("trees/navigate.xml");
  ASSERT_NE(xml, nullptr);
  factory.registerTreesFromText(*xml, "config/trees/navigate.xml");
  EXPECT_EQ(factory.mainTree(), "Navigate");
  auto bb = bt::Blackboard::create();
  const bt::Tree tree = factory.createTree(factory.mainTree(), bb);
  EXPECT_GT(tree.nodes().size(), 10u);
}

TEST(Navigation, AnOracleEpisodeEndsWithStopAndJudgedProposals) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=8"});
  const std::string log = (std::filesystem::temp_directory_path() / "aonav_nav_bt.log").string();
  std::filesystem::remove(log);
  const EpisodeOutcome out = runEpisode(episode, scene, config, none, log);
  EXPECT_GT(out.stats.decisions, 0);
  EXPECT_LE(out.stats.decisions, 8);
  EXPECT_GT(out.stats.candidates, 0);
  EXPECT_EQ(static_cast<int>(out.judgements.size()), out.stats.candidates);
  EXPECT_EQ(out.stats.true_positives + out.stats.false_positives + out.stats.false_negatives + out.stats.true_negatives,
            out.stats.candidates);
  EXPECT_GT(out.trajectory.steps, 0);
  EXPECT_LE(out.trajectory.steps, config.sim.max_steps);
  EXPECT_LT(out.metrics.navigation_error, episode.geodesic_distance) << "the oracle gets closer";
  std::ifstream in(log);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_GE(lines.size(), 3u);
  EXPECT_EQ(lines.front(), "=== episode " + episode.episode_id + " arm repair begins ===");
  EXPECT_NE(lines[1].find("IDLE -> "), std::string::npos) << "transition log written";
  EXPECT_EQ(lines.back().rfind("=== episode " + episode.episode_id + " arm repair ends: SUCCESS, " +
                                   std::to_string(out.trajectory.steps) + " steps, " +
                                   std::to_string(out.stats.decisions) + " decisions",
                               0),
            0u)
      << lines.back();
  // What run writes per decision and per step comes from these.
  ASSERT_EQ(static_cast<int>(out.decisions.size()), out.stats.decisions);
  int candidates = 0;
  for (size_t k = 0; k < out.decisions.size(); ++k) {
    EXPECT_EQ(out.decisions[k].decision, static_cast<int>(k) + 1);
    candidates += static_cast<int>(out.decisions[k].candidates.size());
  }
  EXPECT_EQ(candidates, out.stats.candidates);
  EXPECT_EQ(out.decisions.front().agent.p_WB, out.trajectory.positions.front()) << "the first decision is at the start";
  ASSERT_EQ(out.yaws.size(), out.trajectory.positions.size());
  ASSERT_EQ(out.collided.size(), out.trajectory.positions.size());
  EXPECT_DOUBLE_EQ(out.yaws.front(), wrapToPi(episode.start.yaw));
  EXPECT_EQ(static_cast<int>(std::count(out.collided.begin(), out.collided.end(), true)), out.trajectory.collisions);
}

// At the decision cap the tree gives up safely: STOP where the robot is, so the episode ends with
// a stop (and VLN-CE's success counts it when the robot is near the goal).
TEST(Navigation, TheDecisionCapEndsTheEpisodeWithStop) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 4, 6.0, 9.0);
  const AonavConfig config = loadConfig("", {"sim.view_size=96", "executive.max_decisions=1"});
  const EpisodeOutcome out = runEpisode(episode, scene, config, none, "");
  EXPECT_EQ(out.stats.decisions, 1);
  EXPECT_EQ(out.stats.give_ups, 1);
  EXPECT_TRUE(out.trajectory.called_stop);
  EXPECT_EQ(out.tree_status, "SUCCESS");
}

// Capture: decisions with truly colliding raw proposals become cases that regress can run, and
// their recorded ground truth agrees with the episode's own judgement.
TEST(Navigation, CapturedFailuresAreRunnableRegressionCases) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=4",
                                             "safety.mode=off", "proposer.corner_cut_rate=1.0"});
  const std::string dir = (std::filesystem::temp_directory_path() / "aonav_captured").string();
  std::filesystem::remove_all(dir);
  const EpisodeOutcome out = runEpisode(episode, scene, config, none, "", dir);
  ASSERT_GT(out.stats.truly_colliding_proposals, 0) << "the error model makes colliding proposals";
  ASSERT_GT(out.stats.captured_cases, 0);
  const std::vector<std::string> cases = findCases({dir});
  EXPECT_EQ(static_cast<int>(cases.size()), out.stats.captured_cases);
  int colliding = 0;
  for (const std::string& c : cases) {
    const RegressionCase rc = readCase(c);
    EXPECT_EQ(rc.scene, "builtin:2");
    EXPECT_FALSE(rc.tags.empty());
    const CaseResult r = runCase(rc);
    EXPECT_NE(r.status, "error") << r.error;
    for (const auto& p : r.proposals) colliding += p.raw_truly_collides.value_or(false);
  }
  EXPECT_GT(colliding, 0);
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

// Issue 10, defect 6: the repair arm's safety figures on a fixed seed, each measured against the
// scene mesh: no executed FORWARD touches it (judged by the displacement that happened, whether or
// not the navmesh reported a collision), the validator misses nothing the map observed, and no
// repaired path truly collides, not even inside the cameras' blind region (which the policy would
// allow, and which is counted apart).
TEST(Navigation, TheRepairArmHasNoContactNoMissAndNoCollidingRepairOnAFixedSeed) {
  const auto scene = sim::Scene::load("builtin:2");
  sim::EpisodeGenParams gen;
  gen.count = 3;
  gen.seed = 6;
  gen.min_geodesic = 3.0;
  gen.max_geodesic = 6.0;
  const std::vector<sim::Episode> episodes = sim::generateEpisodes(*scene, gen);
  EpisodeStats repair{}, off{};
  for (const char* arm : {"repair", "off"}) {
    const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=6",
                                               std::string("safety.mode=") + arm, "proposer.corner_cut_rate=0.6"});
    EpisodeStats& total = std::string(arm) == "repair" ? repair : off;
    for (const sim::Episode& e : episodes) {
      const EpisodeOutcome out = runEpisode(e, scene, config, none, "");
      total.contact_collisions += out.stats.contact_collisions;
      total.false_negatives += out.stats.false_negatives;
      total.unobserved_misses += out.stats.unobserved_misses;
      total.true_positives += out.stats.true_positives;
      total.repaired_truly_colliding += out.stats.repaired_truly_colliding;
      total.repaired_unobserved_colliding += out.stats.repaired_unobserved_colliding;
      total.truly_colliding_proposals += out.stats.truly_colliding_proposals;
      total.decisions += out.stats.decisions;
    }
  }
  EXPECT_GT(repair.decisions, 5);
  EXPECT_GT(repair.truly_colliding_proposals, 0) << "the error model makes colliding proposals to catch";
  EXPECT_GT(repair.true_positives, 0);
  EXPECT_EQ(repair.contact_collisions, 0);
  EXPECT_EQ(repair.false_negatives, 0);
  EXPECT_EQ(repair.unobserved_misses, 0) << "on this seed nothing hides in the blind region either";
  EXPECT_EQ(repair.repaired_truly_colliding, 0) << repair.repaired_unobserved_colliding << " in the blind region";
  // The same judges count what the off arm executes unchecked (seeds 5 and 7 show a repaired
  // detour into the blind region truly colliding: counted, and told apart, never hidden).
  EXPECT_GT(off.truly_colliding_proposals, 0);
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

std::string treeFile(const std::string& name, const std::string& body) {
  const std::string file = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(file) << "<root BTCPP_format=\"4\" main_tree_to_execute=\"Navigate\">\n<BehaviorTree ID=\"Navigate\">\n"
                      << body << "\n</BehaviorTree>\n</root>\n";
  return file;
}

// A typo in provider="..." used to run the primary model silently.
TEST(Navigation, AnUnknownProposeProviderIsALoadTimeErrorNamingFileLineNodeAndValidValues) {
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  factory.registerTreesFromText(
      "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"T\">\n<Sequence>\n<Propose name=\"ask\" provider=\"fallbak\"/>\n"
      "</Sequence>\n</BehaviorTree>\n</root>",
      "my_tree.xml");
  try {
    factory.createTree("T");
    ADD_FAILURE() << "the typo was accepted";
  } catch (const bt::TreeError& e) {
    const std::string what = e.what();
    for (const char* needle : {"my_tree.xml", "line 4", "\"ask\"", "fallbak", "primary, fallback"}) {
      EXPECT_NE(what.find(needle), std::string::npos) << needle << ": " << what;
    }
  }
  bt::BehaviorTreeFactory ok;
  registerNavigationNodes(ok);
  ok.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><Propose provider="primary"/>
      <Propose provider="fallback"/><Propose provider="{chosen}"/><Propose/></Sequence></BehaviorTree></root>)", "ok.xml");
  EXPECT_NO_THROW(ok.createTree("T"));
}

TEST(Navigation, ARunawayTreeEndsTheEpisodeWithAnErrorNamingTheKey) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 4, 3.0, 6.0);
  const std::string tree = treeFile("aonav_runaway.xml", R"(<Sequence><UpdateMap/>
    <RetryUntilSuccessful num_attempts="-1"><AlwaysFailure/></RetryUntilSuccessful></Sequence>)");
  const AonavConfig config = loadConfig("", {"sim.view_size=64", "executive.tree=" + tree, "executive.max_ticks_per_step=2000"});
  try {
    runEpisode(episode, scene, config, none, "");
    ADD_FAILURE() << "the runaway tree ended normally";
  } catch (const bt::TreeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("executive.max_ticks_per_step"), std::string::npos) << what;
    EXPECT_NE(what.find("aonav_runaway.xml"), std::string::npos) << what;
    EXPECT_NE(what.find("more than 2000 node ticks"), std::string::npos) << what;
  }
}

// Steps renew the budget: the shipped tree runs a whole episode on a budget far below its total ticks.
TEST(Navigation, TheShippedTreeNeedsFewTicksPerStep) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"sim.view_size=64", "executive.max_decisions=3", "executive.max_ticks_per_step=100"});
  const EpisodeOutcome out = runEpisode(episode, scene, config, none, "");
  EXPECT_GT(out.trajectory.steps, 5);
  EXPECT_NE(out.tree_status, "RUNNING");
}

// A tree that proposes again and again without acting or checking the cap: each decision is a step,
// but past executive.max_decisions the episode ends (it used to run 100000 decisions).
TEST(Navigation, ATreeThatKeepsProposingEndsAtTheDecisionCap) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 4, 3.0, 6.0);
  const std::string tree = treeFile("aonav_proposer.xml", R"(<KeepRunningUntilFailure><Sequence><UpdateMap/>
    <Propose/></Sequence></KeepRunningUntilFailure>)");
  const AonavConfig config = loadConfig("", {"sim.view_size=64", "executive.tree=" + tree, "executive.max_decisions=3"});
  const auto t0 = std::chrono::steady_clock::now();
  const EpisodeOutcome out = runEpisode(episode, scene, config, none, "");
  EXPECT_EQ(out.stats.decisions, 4) << "cut one decision after the cap";
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
}

TEST(Navigation, MisspeltOrOutOfRangePortsOfTheNavigationNodesAreLoadTimeErrors) {
  auto message = [](const std::string& node) {
    bt::BehaviorTreeFactory factory;
    registerNavigationNodes(factory);
    try {
      factory.registerTreesFromText("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\">" + node + "</BehaviorTree></root>", "t.xml");
      factory.createTree("T");
    } catch (const bt::TreeError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"(<Propose provder="fallback"/>)").find("provder"), std::string::npos);
  EXPECT_NE(message(R"(<CheckProgress window="0"/>)").find("window = 0"), std::string::npos);
  EXPECT_NE(message(R"(<CheckProgress min_distance="-1"/>)").find("min_distance"), std::string::npos);
  EXPECT_NE(message(R"(<TurnAndReobserve degrees="1e300"/>)").find("degrees"), std::string::npos);
  EXPECT_NE(message(R"(<GiveUp now="yes"/>)").find("\"now\""), std::string::npos);
  EXPECT_EQ(message(R"(<Sequence><CheckProgress window="4" min_distance="0.5"/><TurnAndReobserve degrees="180"/></Sequence>)"), "");
}

// The tree is built when the configuration is loaded: `aonav config --print` and every command
// refuse a bad tree before an episode starts.
TEST(Navigation, TheConfiguredTreeIsCheckedWhenTheConfigurationIsLoaded) {
  const std::string tree = treeFile("aonav_typo_tree.xml", R"(<Propose provider="fallbak"/>)");
  try {
    loadConfig("", {"executive.tree=" + tree});
    ADD_FAILURE() << "loaded";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("aonav_typo_tree.xml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fallbak"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadConfig("", {"executive.max_tree_nodes=5"}), InvalidArgument) << "the shipped tree has 25 nodes";
}

}  // namespace
}  // namespace aonav::executive
