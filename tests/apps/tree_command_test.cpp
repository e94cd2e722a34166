// SPDX-License-Identifier: Apache-2.0
// `aonav tree` end to end: the built binary runs as a child. --models must be read back by the
// engine's own reader and declare every node of the shipped tree; --validate reports every problem
// with its line; the nav2 dialect names what aonav does not implement.
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tinyxml2.h>

#include "aonav/bt/tree_nodes_model.hpp"
#include "robustness/command_runner.hpp"
#include "support/fan_out_trees.hpp"

namespace aonav::testing {
namespace {

const std::string kShippedTree = std::string(AONAV_TREES_DIR) + "/navigate.xml";

// Every node ID the shipped tree uses, read with tinyxml2 directly (not with aonav's reader).
std::set<std::string> nodeIdsOf(const std::string& file) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile(file.c_str()), tinyxml2::XML_SUCCESS) << file;
  std::set<std::string> ids;
  std::vector<const tinyxml2::XMLElement*> stack;
  for (const tinyxml2::XMLElement* t = doc.FirstChildElement("root")->FirstChildElement("BehaviorTree"); t != nullptr;
       t = t->NextSiblingElement("BehaviorTree")) {
    stack.push_back(t->FirstChildElement());
  }
  while (!stack.empty()) {
    const tinyxml2::XMLElement* e = stack.back();
    stack.pop_back();
    ids.insert(e->Name());
    for (const tinyxml2::XMLElement* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) stack.push_back(c);
  }
  return ids;
}

TEST(TreeCommand, TheModelsAreReadBackByTheEngineAndDeclareEveryNodeOfTheShippedTree) {
  const CommandResult r = runAonav({"tree", "--models"});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::vector<bt::NodeModel> models = bt::readTreeNodesModel(r.out, "aonav tree --models");
  std::set<std::string> declared;
  for (const bt::NodeModel& m : models) declared.insert(m.id);
  const std::set<std::string> used = nodeIdsOf(kShippedTree);
  ASSERT_GT(used.size(), 10u);
  for (const std::string& id : used) EXPECT_EQ(declared.count(id), 1u) << id << " is used in navigate.xml";
  // The ports navigate.xml sets, as the navigation nodes declare them.
  for (const bt::NodeModel& m : models) {
    if (m.id == "CheckProgress") {
      ASSERT_EQ(m.ports.size(), 2u);
      EXPECT_EQ(m.kind, bt::NodeKind::kCondition);
      EXPECT_EQ(m.ports[0].name, "window");
      EXPECT_EQ(m.ports[0].type, "int");
      EXPECT_EQ(m.ports[0].default_value, "4");
      EXPECT_EQ(m.ports[1].name, "min_distance");
      EXPECT_EQ(m.ports[1].type, "double");
    }
    if (m.id == "Propose") {
      ASSERT_EQ(m.ports.size(), 2u);  // provider, and the proposal it writes (an output port)
      EXPECT_EQ(m.ports[0].name, "provider");
      EXPECT_EQ(m.ports[0].default_value, "primary");
      EXPECT_FALSE(m.ports[0].description.empty());
      EXPECT_EQ(m.ports[1].name, "proposal");
      EXPECT_EQ(m.ports[1].direction, bt::PortDirection::kOutput);
      EXPECT_EQ(m.ports[1].default_value, "{proposal}");
    }
  }
}

TEST(TreeCommand, TheShippedTreeIsValid) {
  const CommandResult r = runAonav({"tree", "--validate", kShippedTree});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const nlohmann::json answer = nlohmann::json::parse(r.out);
  EXPECT_TRUE(answer["valid"].get<bool>());
  EXPECT_TRUE(answer["problems"].empty());
}

TEST(TreeCommand, ValidateReportsEveryProblemWithItsLineAndExitsTwo) {
  ScratchDirectory dir;
  const std::string file = dir / "typos.xml";
  writeWholeFile(file, R"(<root BTCPP_format="4"><BehaviorTree ID="Navigate">
  <Sequence>
    <CheckProgress window="four" min_distance="0.5"/>
    <TurnAndReobserve degres="90"/>
    <Propose provider="fallbak"/>
  </Sequence>
</BehaviorTree></root>
)");
  const CommandResult r = runAonav({"tree", "--validate", file});
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  EXPECT_NE(r.err.find("aonav tree: error: "), std::string::npos) << r.describe();
  const nlohmann::json answer = nlohmann::json::parse(r.out);
  EXPECT_FALSE(answer["valid"].get<bool>());
  ASSERT_EQ(answer["problems"].size(), 3u) << r.out;
  EXPECT_EQ(answer["problems"][0]["line"], 3);
  EXPECT_EQ(answer["problems"][0]["port"], "window");
  EXPECT_EQ(answer["problems"][1]["line"], 4);
  EXPECT_EQ(answer["problems"][1]["port"], "degres");
  EXPECT_EQ(answer["problems"][2]["line"], 5);
  EXPECT_NE(answer["problems"][2]["message"].get<std::string>().find("fallbak"), std::string::npos);
  // Malformed XML is one problem, not a crash; an unreadable file is an input error.
  writeWholeFile(file, "<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\"><Sequence>");
  const CommandResult malformed = runAonav({"tree", "--validate", file});
  EXPECT_EQ(malformed.exit_code, 2) << malformed.describe();
  EXPECT_NE(malformed.out.find("malformed XML"), std::string::npos) << malformed.describe();
  const CommandResult missing = runAonav({"tree", "--validate", dir / "none.xml"});
  EXPECT_EQ(missing.exit_code, 2) << missing.describe();
  EXPECT_NE(missing.err.find("none.xml"), std::string::npos) << missing.describe();
}

// Written here in the shape of Nav2's navigate_to_pose_w_replanning_and_recovery.xml.
TEST(TreeCommand, TheNav2DialectNamesTheNodesAonavDoesNotImplement) {
  ScratchDirectory dir;
  const std::string file = dir / "nav2.xml";
  writeWholeFile(file, R"(<root BTCPP_format="4" main_tree_to_execute="NavigateToPose">
  <BehaviorTree ID="NavigateToPose">
    <RecoveryNode number_of_retries="6" name="navigate">
      <PipelineSequence name="replan_and_follow">
        <RateController hz="1.0">
          <RecoveryNode number_of_retries="1" name="plan">
            <GoalUpdater input_goal="{goal}" output_goal="{updated_goal}">
              <ComputePathToPose goal="{updated_goal}" path="{path}" planner_id="GridBased"/>
            </GoalUpdater>
            <ClearEntireCostmap service_name="global_costmap/clear_entirely_global_costmap"/>
          </RecoveryNode>
        </RateController>
        <RecoveryNode number_of_retries="1" name="follow">
          <FollowPath path="{path}" controller_id="FollowPath"/>
          <ClearEntireCostmap service_name="local_costmap/clear_entirely_local_costmap"/>
        </RecoveryNode>
      </PipelineSequence>
      <ReactiveFallback name="recoveries_unless_goal_updated">
        <GoalUpdated/>
        <RoundRobin name="recoveries">
          <Spin spin_dist="1.57"/>
          <Wait wait_duration="5"/>
          <BackUp backup_dist="0.3" backup_speed="0.05"/>
        </RoundRobin>
      </ReactiveFallback>
    </RecoveryNode>
  </BehaviorTree>
</root>
)");
  const CommandResult aonav = runAonav({"tree", "--validate", file});
  EXPECT_EQ(aonav.exit_code, 2) << "not an aonav tree: " << aonav.describe();
  const CommandResult r = runAonav({"tree", "--validate", "--dialect", "nav2", file});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const nlohmann::json answer = nlohmann::json::parse(r.out);
  EXPECT_TRUE(answer["valid"].get<bool>()) << r.out;
  std::set<std::string> ids;
  for (const auto& u : answer["unimplemented"]) ids.insert(u["id"].get<std::string>());
  const std::set<std::string> expected{"BackUp", "ClearEntireCostmap", "ComputePathToPose", "FollowPath",
                                       "GoalUpdated", "Spin", "Wait"};
  EXPECT_EQ(ids, expected) << "GoalUpdater, RecoveryNode, PipelineSequence, RateController, RoundRobin are known";
}

// --- Nav2's own trees (BehaviorTree.CPP v3, as Humble and Iron ship them) ---

const std::string kNav2Trees = AONAV_NAV2_TREES_DIR;

// The report of a tree: the answer without the file name and the warnings of reading it.
nlohmann::json dialectReport(nlohmann::json answer) {
  answer.erase("file");
  answer.erase("warnings");
  return answer;
}

std::set<std::string> unimplementedIds(const nlohmann::json& answer) {
  std::set<std::string> ids;
  for (const auto& u : answer["unimplemented"]) ids.insert(u["id"].get<std::string>());
  return ids;
}

std::string replaceOnce(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// Each file's v4 form is what a Nav2 user writes by hand today: BTCPP_format="4" on the root,
// nothing else. The expected leaves are the Nav2 action and condition plugins each tree uses (aonav
// implements none of them).
TEST(TreeCommand, Nav2HumbleTreesGetOneWarningForTheirV3RootAndTheReportOfTheirV4Form) {
  const std::vector<std::pair<std::string, std::set<std::string>>> trees{
      {"navigate_to_pose_w_replanning_and_recovery.xml",
       {"BackUp", "ClearEntireCostmap", "ComputePathToPose", "FollowPath", "GoalUpdated", "Spin", "Wait"}},
      {"navigate_through_poses_w_replanning_and_recovery.xml",
       {"BackUp", "ClearEntireCostmap", "ComputePathThroughPoses", "FollowPath", "GoalUpdated", "RemovePassedGoals",
        "Spin", "Wait"}},
      {"navigate_w_replanning_speed.xml", {"ComputePathToPose", "FollowPath"}},
      {"follow_point.xml", {"ComputePathToPose", "ControllerSelector", "FollowPath", "PlannerSelector", "TruncatePath"}},
      {"odometry_calibration.xml", {"DriveOnHeading", "Spin"}},
  };
  ScratchDirectory dir;
  for (const auto& [name, leaves] : trees) {
    SCOPED_TRACE(name);
    const std::string v3 = kNav2Trees + "/" + name;
    const std::string v4 = dir / name;
    writeWholeFile(v4, replaceOnce(readWholeFile(v3), "<root main_tree_to_execute=",
                                   "<root BTCPP_format=\"4\" main_tree_to_execute="));
    const CommandResult run_format = runAonav({"tree", "--validate", v3});
    EXPECT_EQ(run_format.exit_code, 2) << "aonav's own dialect reads v4 only, as `run` does: " << run_format.describe();
    EXPECT_NE(run_format.out.find("BTCPP_format"), std::string::npos) << run_format.describe();
    const CommandResult read_v3 = runAonav({"tree", "--validate", "--dialect", "nav2", v3});
    ASSERT_EQ(read_v3.exit_code, 0) << read_v3.describe();
    const CommandResult read_v4 = runAonav({"tree", "--validate", "--dialect", "nav2", v4});
    ASSERT_EQ(read_v4.exit_code, 0) << read_v4.describe();
    const nlohmann::json a3 = nlohmann::json::parse(read_v3.out), a4 = nlohmann::json::parse(read_v4.out);
    ASSERT_EQ(a3["warnings"].size(), 1u) << read_v3.out;
    EXPECT_EQ(a3["warnings"][0]["line"], 2) << "the <root> element, after the file's comment";
    EXPECT_NE(a3["warnings"][0]["message"].get<std::string>().find("v3"), std::string::npos) << read_v3.out;
    EXPECT_NE(read_v3.err.find("warning"), std::string::npos) << read_v3.describe();
    EXPECT_TRUE(a4["warnings"].empty()) << read_v4.out;
    EXPECT_EQ(dialectReport(a3), dialectReport(a4));
    EXPECT_TRUE(a3["valid"].get<bool>());
    EXPECT_EQ(unimplementedIds(a3), leaves);
  }
}

// BehaviorTree.CPP's v3 to v4 rules (its convert_v3_to_v4.py and migration guide), one warning each;
// the v4 form is converted here by hand.
TEST(TreeCommand, V3OnlySyntaxIsReadWithBehaviorTreeCppsRulesAWarningEach) {
  ScratchDirectory dir;
  const std::string v3 = dir / "v3.xml", v4 = dir / "v4.xml";
  // The subtrees both forms share (only MainTree differs).
  const std::string subtrees = R"(  <BehaviorTree ID="Plan">
    <ComputePathToPose goal="{goal}" path="{planned_path}" planner_id="GridBased"/>
  </BehaviorTree>
  <BehaviorTree ID="Follow">
    <FollowPath path="{path}" controller_id="FollowPath"/>
  </BehaviorTree>
</root>
)";
  writeWholeFile(v3, R"(<root main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <SequenceStar name="steps">
      <RetryUntilSuccesful num_attempts="3">
        <SubTreePlus ID="Plan" __autoremap="true"/>
      </RetryUntilSuccesful>
      <SubTree ID="Follow" path="planned_path" __shared_blackboard="false"/>
    </SequenceStar>
  </BehaviorTree>
)" + subtrees);
  writeWholeFile(v4, R"(<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <SequenceWithMemory name="steps">
      <RetryUntilSuccessful num_attempts="3">
        <SubTree ID="Plan" _autoremap="true"/>
      </RetryUntilSuccessful>
      <SubTree ID="Follow" path="{planned_path}"/>
    </SequenceWithMemory>
  </BehaviorTree>
)" + subtrees);
  const CommandResult read_v3 = runAonav({"tree", "--validate", "--dialect", "nav2", v3});
  ASSERT_EQ(read_v3.exit_code, 0) << read_v3.describe();
  const CommandResult read_v4 = runAonav({"tree", "--validate", "--dialect", "nav2", v4});
  ASSERT_EQ(read_v4.exit_code, 0) << read_v4.describe();
  const nlohmann::json a3 = nlohmann::json::parse(read_v3.out), a4 = nlohmann::json::parse(read_v4.out);
  std::multiset<int> lines;
  for (const auto& w : a3["warnings"]) lines.insert(w["line"].get<int>());
  // The root; SequenceStar; RetryUntilSuccesful; SubTreePlus; the v3 SubTree's port and its
  // __shared_blackboard.
  EXPECT_EQ(lines, (std::multiset<int>{1, 3, 4, 5, 7, 7})) << read_v3.out;
  for (const char* needle : {"SequenceWithMemory", "RetryUntilSuccessful", "SubTreePlus", "{planned_path}",
                             "__shared_blackboard"}) {
    EXPECT_NE(a3["warnings"].dump().find(needle), std::string::npos) << needle << ": " << read_v3.out;
  }
  EXPECT_TRUE(a3["valid"].get<bool>()) << read_v3.out;
  EXPECT_EQ(dialectReport(a3), dialectReport(a4));
  EXPECT_EQ(unimplementedIds(a3), (std::set<std::string>{"ComputePathToPose", "FollowPath"}));
}

TEST(TreeCommand, TwoBehaviorTreesOfOneIdAreRefusedNamingTheSecondsLineAsTheRunRefusesThem) {
  ScratchDirectory dir;
  const std::string file = dir / "twice.xml";
  writeWholeFile(file, R"(<root BTCPP_format="4" main_tree_to_execute="Navigate">
  <BehaviorTree ID="Navigate">
    <AlwaysSuccess/>
  </BehaviorTree>
  <BehaviorTree ID="Navigate">
    <AlwaysFailure/>
  </BehaviorTree>
</root>
)");
  for (const char* dialect : {"aonav", "nav2"}) {
    const CommandResult r = runAonav({"tree", "--validate", "--dialect", dialect, file});
    EXPECT_EQ(r.exit_code, 2) << r.describe();
    const nlohmann::json answer = nlohmann::json::parse(r.out);
    EXPECT_FALSE(answer["valid"].get<bool>());
    ASSERT_EQ(answer["problems"].size(), 1u) << r.out;
    EXPECT_EQ(answer["problems"][0]["line"], 5) << r.out;
    EXPECT_EQ(answer["problems"][0]["tree"], "Navigate") << r.out;
    EXPECT_NE(answer["problems"][0]["message"].get<std::string>().find("line 2"), std::string::npos) << r.out;
  }
  // The run loads its tree with the same reader: the configuration is refused too.
  EXPECT_REFUSED(runAonav({"config", "--print", "--set", "executive.tree=" + file}), "twice.xml, line 5");
}

// One Sequence and three SubTrees of a tree of nine nodes: 1 + 3 x (1 + 9) = 31 nodes once expanded,
// as `run` counts them (a SubTree is a node).
std::string thirtyOneNodes(const std::string& extra_leaf = "") {
  std::string leaves;
  for (int i = 0; i < 8; ++i) leaves += "<AlwaysSuccess/>";
  return R"(<root BTCPP_format="4" main_tree_to_execute="Navigate"><BehaviorTree ID="Navigate"><Sequence>)"
         R"(<SubTree ID="B"/><SubTree ID="B"/><SubTree ID="B"/>)" +
         extra_leaf + "</Sequence></BehaviorTree><BehaviorTree ID=\"B\"><Sequence>" + leaves +
         "</Sequence></BehaviorTree></root>\n";
}

TEST(TreeCommand, ValidateAppliesTheRunsNodeBoundAndAgreesWithTheRunAtTheBoundary) {
  ScratchDirectory dir;
  const std::string file = dir / "tree.xml";
  writeWholeFile(file, thirtyOneNodes());
  for (const auto& [bound, accepted] : std::vector<std::pair<int, bool>>{{30, false}, {31, true}}) {
    const std::string set = "executive.max_tree_nodes=" + std::to_string(bound);
    const CommandResult validate = runAonav({"tree", "--validate", file, "--set", set});
    const CommandResult run = runAonav({"config", "--print", "--set", "executive.tree=" + file, "--set", set});
    EXPECT_EQ(validate.exit_code, accepted ? 0 : 2) << validate.describe();
    EXPECT_EQ(run.exit_code, accepted ? 0 : 2) << run.describe();
    if (!accepted) {
      EXPECT_NE(validate.out.find("more than 30 nodes"), std::string::npos) << validate.describe();
      EXPECT_NE(validate.out.find("executive.max_tree_nodes"), std::string::npos) << validate.describe();
    }
  }
  // In the nav2 dialect a leaf aonav does not implement keeps the tree from being built; its 32
  // nodes are still counted.
  writeWholeFile(file, thirtyOneNodes(R"(<ComputePathToPose goal="{goal}" path="{path}"/>)"));
  for (const auto& [bound, accepted] : std::vector<std::pair<int, bool>>{{31, false}, {32, true}}) {
    const CommandResult r = runAonav({"tree", "--validate", "--dialect", "nav2", file, "--set",
                                      "executive.max_tree_nodes=" + std::to_string(bound)});
    EXPECT_EQ(r.exit_code, accepted ? 0 : 2) << r.describe();
  }
}

// SubTrees that use each other twice, 12 levels deep: 2^14 - 2 = 16382 nodes, more than the
// configured default and fewer than the factory's own bound (100000) that --validate applied before.
TEST(TreeCommand, ValidateRefusesWithTheConfiguredDefaultBoundWhatTheRunRefuses) {
  const std::string trees = subTreeFanOut(12);
  ScratchDirectory dir;
  const std::string file = dir / "fan_out.xml";
  writeWholeFile(file, "<root BTCPP_format=\"4\" main_tree_to_execute=\"Navigate\"><BehaviorTree ID=\"Navigate\">"
                       "<SubTree ID=\"t0\"/></BehaviorTree>" + trees + "</root>\n");
  const CommandResult run = runAonav({"config", "--print", "--set", "executive.tree=" + file});
  EXPECT_REFUSED(run, "executive.max_tree_nodes");
  const CommandResult validate = runAonav({"tree", "--validate", file});
  EXPECT_EQ(validate.exit_code, 2) << validate.describe();
  EXPECT_NE(validate.out.find("executive.max_tree_nodes"), std::string::npos) << validate.describe();
  // With the bound raised past its size, both accept it.
  const std::string raised = "executive.max_tree_nodes=16382";
  EXPECT_EQ(runAonav({"tree", "--validate", file, "--set", raised}).exit_code, 0);
  EXPECT_EQ(runAonav({"config", "--print", "--set", "executive.tree=" + file, "--set", raised}).exit_code, 0);
}

}  // namespace
}  // namespace aonav::testing
