// SPDX-License-Identifier: Apache-2.0
// `aonav tree` end to end: the built binary runs as a child. --models must be read back by the
// engine's own reader and declare every node of the shipped tree; --validate reports every problem
// with its line; the nav2 dialect names what aonav does not implement.
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tinyxml2.h>

#include "aonav/bt/tree_nodes_model.hpp"
#include "robustness/command_runner.hpp"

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
      ASSERT_EQ(m.ports.size(), 1u);
      EXPECT_EQ(m.ports[0].name, "provider");
      EXPECT_EQ(m.ports[0].default_value, "primary");
      EXPECT_FALSE(m.ports[0].description.empty());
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

}  // namespace
}  // namespace aonav::testing
