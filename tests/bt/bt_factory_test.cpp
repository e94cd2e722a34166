// SPDX-License-Identifier: Apache-2.0
// Strict loading against declared ports, checkTrees (every problem with its line) and the Nav2
// dialect.
#include "aonav/bt/bt_factory.hpp"

#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "aonav/bt/nav2_dialect.hpp"

namespace aonav::bt {
namespace {

// A leaf that records the ports it read.
class Move : public SyncActionNode {
 public:
  using SyncActionNode::SyncActionNode;
  static inline double speed = 0.0;
  static inline std::string target;

 protected:
  NodeStatus tick() override {
    speed = getInput<double>("speed");
    target = getInput<std::string>("target");
    setOutput<int>("done", 1);
    return NodeStatus::kSuccess;
  }
};

BehaviorTreeFactory moveFactory() {
  BehaviorTreeFactory f;
  NodeModel m;
  m.id = "Move";
  m.kind = NodeKind::kAction;
  m.ports = {inputPort("speed", "double", "1.5", "m/s"), requiredInputPort("target", "std::string", "where to"),
             inputPort("laps", "int", "1", "how often"), inputPort("careful", "bool", "false", "slow down"),
             outputPort("done", "int", "set when arrived")};
  f.registerNodeType<Move>(m);
  return f;
}

std::string doc(const std::string& body) {
  return "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"T\">\n" + body + "\n</BehaviorTree>\n</root>\n";
}

std::string loadError(BehaviorTreeFactory& f, const std::string& body) {
  try {
    f.registerTreesFromText(doc(body), "my_tree.xml");
    f.createTree("T");
  } catch (const TreeError& e) {
    return e.what();
  }
  return "";
}

void expectAll(const std::string& text, std::initializer_list<const char*> needles) {
  EXPECT_FALSE(text.empty()) << "no error";
  for (const char* needle : needles) EXPECT_NE(text.find(needle), std::string::npos) << needle << ": " << text;
}

TEST(DeclaredPorts, AMisspeltPortFailsToLoadNamingFileLineNodeAndTheValidPorts) {
  auto f = moveFactory();
  // Line 3 of the document: <root>, <BehaviorTree>, then the node.
  expectAll(loadError(f, R"(<Move name="go" sped="2" target="door"/>)"),
            {"my_tree.xml", "line 3", "\"go\"", "(Move)", "\"sped\"", "speed, target, laps, careful, done"});
}

TEST(DeclaredPorts, ARequiredPortLeftOutFailsToLoad) {
  auto f = moveFactory();
  expectAll(loadError(f, R"(<Sequence>
<Move name="go" speed="2"/>
</Sequence>)"), {"my_tree.xml", "line 4", "\"go\"", "target"});
}

TEST(DeclaredPorts, ALiteralThatDoesNotParseAsThePortTypeFailsToLoad) {
  auto f = moveFactory();
  expectAll(loadError(f, R"(<Move target="door" speed="fast"/>)"), {"line 3", "speed", "\"fast\"", "number"});
  expectAll(loadError(f, R"(<Move target="door" laps="2.5"/>)"), {"laps", "\"2.5\"", "integer"});
  expectAll(loadError(f, R"(<Move target="door" careful="yes"/>)"), {"careful", "\"yes\"", "true or false"});
  expectAll(loadError(f, R"(<Move target="door" done="7"/>)"), {"done", "{key}"});
  // Blackboard references are checked when read, not at load.
  EXPECT_EQ(loadError(f, R"(<Move target="{where}" speed="{v}" laps="3" careful="1" done="{arrived}"/>)"), "");
}

TEST(DeclaredPorts, AnUnknownNodeAndAWrongNumberOfChildrenFailToLoad) {
  auto f = moveFactory();
  expectAll(loadError(f, R"(<Mvoe target="door"/>)"), {"line 3", "Mvoe", "not registered"});
  expectAll(loadError(f, "<Inverter/>"), {"line 3", "Inverter", "exactly one child"});
  expectAll(loadError(f, R"(<RecoveryNode><AlwaysFailure/></RecoveryNode>)"), {"RecoveryNode", "exactly 2 children"});
  expectAll(loadError(f, R"(<Move target="d"><AlwaysSuccess/></Move>)"), {"Move", "no children"});
  expectAll(loadError(f, R"(<Timeout><AlwaysSuccess/></Timeout>)"), {"Timeout", "msec"});
}

TEST(DeclaredPorts, APortLeftOutGetsItsDefault) {
  auto f = moveFactory();
  f.registerTreesFromText(doc(R"(<Move target="door" done="{d}"/>)"), "t.xml");
  Move::speed = 0.0;
  Tree t = f.createTree("T");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Move::speed, 1.5) << "the declared default";
  EXPECT_EQ(Move::target, "door");
}

TEST(CheckTrees, EveryProblemIsReportedWithItsLineNotOnlyTheFirst) {
  auto f = moveFactory();
  f.registerTreesFromText(doc(R"(<Sequence>
<Move name="a" target="x" sped="1"/>
<Move name="b"/>
<Flying/>
<Repeat num_cycles="-7"><AlwaysSuccess/></Repeat>
<Move name="e" target="y" laps="many"/>
</Sequence>)"), "many.xml");
  const TreeCheck check = f.checkTrees();
  EXPECT_FALSE(check.valid());
  std::vector<std::pair<int, std::string>> got;
  for (const TreeProblem& p : check.problems) got.emplace_back(p.line, p.port.empty() ? p.id : p.port);
  const std::vector<std::pair<int, std::string>> expected{
      {4, "sped"}, {5, "target"}, {6, "Flying"}, {7, "Repeat"}, {8, "laps"}};
  EXPECT_EQ(got, expected);
  for (const TreeProblem& p : check.problems) {
    EXPECT_EQ(p.file, "many.xml");
    EXPECT_EQ(p.tree, "T");
    EXPECT_NE(p.describe().find("many.xml, line " + std::to_string(p.line)), std::string::npos) << p.describe();
  }
  EXPECT_NE(check.problems[3].message.find("-7"), std::string::npos) << "the node type's own check, at load";
  // createTree stops at the first of them.
  try {
    f.createTree("T");
    ADD_FAILURE() << "loaded";
  } catch (const TreeLoadError& e) {
    EXPECT_EQ(e.problem().line, 4);
    EXPECT_EQ(e.problem().port, "sped");
  }
}

TEST(CheckTrees, AValidDocumentHasNoProblems) {
  auto f = moveFactory();
  f.registerTreesFromText(doc(R"(<Sequence><Move target="x"/><SubTree ID="Other"/></Sequence>
</BehaviorTree><BehaviorTree ID="Other"><AlwaysSuccess/>)"), "ok.xml");
  const TreeCheck check = f.checkTrees();
  EXPECT_TRUE(check.valid()) << (check.problems.empty() ? "" : check.problems.front().describe());
  EXPECT_TRUE(check.unimplemented.empty());
}

// A tree in the shape of Nav2's navigate_to_pose_w_replanning_and_recovery.xml (written here):
// replanning at 1 Hz inside a pipeline, recoveries that clear costmaps, spin, wait and back up.
const char* kNav2Tree = R"(<root BTCPP_format="4" main_tree_to_execute="NavigateWithRecovery">
  <BehaviorTree ID="NavigateWithRecovery">
    <RecoveryNode number_of_retries="6" name="navigate_recovery">
      <PipelineSequence name="navigate_with_replanning">
        <ControllerSelector selected_controller="{controller}" default_controller="FollowPath" topic_name="controller_selector"/>
        <PlannerSelector selected_planner="{planner}" default_planner="GridBased" topic_name="planner_selector"/>
        <RateController hz="1.0">
          <RecoveryNode number_of_retries="1" name="plan_recovery">
            <Fallback>
              <ReactiveSequence>
                <Inverter>
                  <GlobalUpdatedGoal/>
                </Inverter>
                <IsPathValid path="{path}"/>
              </ReactiveSequence>
              <ComputePathToPose goal="{goal}" path="{path}" planner_id="{planner}" error_code_id="{plan_error}"/>
            </Fallback>
            <ClearEntireCostmap name="clear_global" service_name="global_costmap/clear_entirely_global_costmap"/>
          </RecoveryNode>
        </RateController>
        <RecoveryNode number_of_retries="1" name="follow_recovery">
          <FollowPath path="{path}" controller_id="{controller}" error_code_id="{follow_error}"/>
          <ClearEntireCostmap name="clear_local" service_name="local_costmap/clear_entirely_local_costmap"/>
        </RecoveryNode>
      </PipelineSequence>
      <ReactiveFallback name="recovery_fallback">
        <GoalUpdated/>
        <RoundRobin name="recovery_actions">
          <Sequence name="clear_both">
            <ClearEntireCostmap name="clear_local_again" service_name="local_costmap/clear_entirely_local_costmap"/>
            <ClearEntireCostmap name="clear_global_again" service_name="global_costmap/clear_entirely_global_costmap"/>
          </Sequence>
          <Spin spin_dist="1.57" error_code_id="{spin_error}"/>
          <Wait wait_duration="5.0"/>
          <BackUp backup_dist="0.30" backup_speed="0.05" error_code_id="{backup_error}"/>
        </RoundRobin>
      </ReactiveFallback>
    </RecoveryNode>
  </BehaviorTree>
</root>)";

TreeCheckOptions nav2() {
  TreeCheckOptions options;
  options.foreign = nav2ControlAndDecoratorModels();
  options.dialect_leaves = true;
  return options;
}

TEST(Nav2Dialect, ANav2TreeIsAcceptedAndItsUnimplementedLeavesAreNamed) {
  BehaviorTreeFactory f;
  // aonav has a FollowPath of its own, without Nav2's ports.
  NodeModel follow;
  follow.id = "FollowPath";
  f.registerSimpleAction("FollowPath", [](TreeNode&) { return NodeStatus::kSuccess; });
  f.declareNode(follow);
  f.registerTreesFromText(kNav2Tree, "nav2.xml");
  const TreeCheck check = f.checkTrees(nav2());
  EXPECT_TRUE(check.valid()) << (check.problems.empty() ? "" : check.problems.front().describe());
  std::set<std::string> ids;
  for (const UnimplementedNode& u : check.unimplemented) ids.insert(u.id);
  // Every action and condition of the tree above; the controls and decorators are known.
  const std::set<std::string> expected{"BackUp", "ClearEntireCostmap", "ComputePathToPose", "ControllerSelector",
                                       "FollowPath", "GlobalUpdatedGoal", "GoalUpdated", "IsPathValid",
                                       "PlannerSelector", "Spin", "Wait"};
  EXPECT_EQ(ids, expected);
  for (const UnimplementedNode& u : check.unimplemented) {
    if (u.id == "ClearEntireCostmap") {
      EXPECT_EQ(u.lines, (std::vector<int>{18, 23, 30, 31}));
    }
    if (u.id == "FollowPath") {
      EXPECT_NE(u.reason.find("another node"), std::string::npos) << u.reason;
    }
  }
  // In aonav's own dialect the same tree is invalid: every unknown node is a problem.
  EXPECT_EQ(f.checkTrees().problems.size(), 16u) << "13 unknown leaves and the 3 Nav2 ports of FollowPath";
}

TEST(Nav2Dialect, Nav2DecoratorsAreCheckedAgainstTheirPorts) {
  BehaviorTreeFactory f;
  f.registerTreesFromText(doc(R"(<Sequence>
<DistanceController distance="0.5" global_frame="map"><Spin/></DistanceController>
<SpeedController min_rate="0.1" max_rate="fast"><Wait/></SpeedController>
<GoalUpdater input_goal="{goal}" output_goal="{updated}" ouput_goals="{g}"><Spin/></GoalUpdater>
<PipelineSequense><Spin/></PipelineSequense>
<SingleTrigger><Spin/><Wait/></SingleTrigger>
</Sequence>)"), "dec.xml");
  const TreeCheck check = f.checkTrees(nav2());
  std::vector<std::pair<int, std::string>> got;
  for (const TreeProblem& p : check.problems) got.emplace_back(p.line, p.port.empty() ? p.id : p.port);
  const std::vector<std::pair<int, std::string>> expected{
      {5, "max_rate"}, {6, "ouput_goals"}, {7, "PipelineSequense"}, {8, "SingleTrigger"}};
  EXPECT_EQ(got, expected) << "a typo in a control node is a problem, not an unimplemented leaf";
  ASSERT_EQ(check.unimplemented.size(), 2u);
  EXPECT_EQ(check.unimplemented[0].id, "Spin");
  EXPECT_EQ(check.unimplemented[1].id, "Wait");
}

// --- BehaviorTree.CPP v3 documents (Nav2 Humble and Iron) ---

const char* const kV3Document = R"(<root main_tree_to_execute="Main">
<BehaviorTree ID="Main">
<SequenceStar><Control ID="SequenceStar"><Spin/></Control><SubTree ID="Sub" goal="target"/></SequenceStar>
</BehaviorTree>
<BehaviorTree ID="Sub"><Wait/></BehaviorTree>
</root>)";

TEST(V3Documents, AreRefusedUnlessAcceptedThenReadWithAWarningForTheRootAndEachRule) {
  BehaviorTreeFactory refusing;
  EXPECT_THROW(refusing.registerTreesFromText(kV3Document, "v3.xml"), TreeError) << "the run reads v4 only";
  BehaviorTreeFactory f;
  TreeReadOptions read;
  read.accept_v3 = true;
  const std::vector<TreeProblem> warnings = f.registerTreesFromText(kV3Document, "v3.xml", read);
  std::vector<std::pair<int, std::string>> got;
  for (const TreeProblem& w : warnings) {
    EXPECT_EQ(w.file, "v3.xml");
    got.emplace_back(w.line, w.id);
  }
  // The root; the SequenceStar element and the generic Control of that ID; the SubTree's port.
  const std::vector<std::pair<int, std::string>> expected{
      {1, ""}, {3, "SequenceWithMemory"}, {3, "SequenceWithMemory"}, {3, "SubTree"}};
  EXPECT_EQ(got, expected);
  const TreeCheck check = f.checkTrees(nav2());
  EXPECT_TRUE(check.valid()) << (check.problems.empty() ? "" : check.problems.front().describe());
  // The same rules on a v4 document would be wrong: there SequenceStar is an unknown node.
  BehaviorTreeFactory v4;
  EXPECT_TRUE(v4.registerTreesFromText(doc("<SequenceStar><Spin/></SequenceStar>"), "v4.xml", read).empty());
  EXPECT_FALSE(v4.checkTrees(nav2()).valid());
}

TEST(V3Documents, AV3SubTreesPortIsARemapOfTheKeyItNames) {
  BehaviorTreeFactory f = moveFactory();
  TreeReadOptions read;
  read.accept_v3 = true;
  f.registerTreesFromText(R"(<root main_tree_to_execute="Main">
<BehaviorTree ID="Main"><SubTree ID="Sub" inner="outer"/></BehaviorTree>
<BehaviorTree ID="Sub"><Move target="{inner}" done="{arrived}"/></BehaviorTree>
</root>)", "v3.xml", read);
  Tree tree = f.createTree("Main");
  tree.blackboard().set<std::string>("outer", "kitchen");
  EXPECT_EQ(tree.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Move::target, "kitchen") << "v3's inner=\"outer\" reads the parent's key outer (v4: inner=\"{outer}\")";
}

TEST(TreeDocuments, TwoBehaviorTreesOfOneIdAreRefusedNamingBothLines) {
  BehaviorTreeFactory f;
  try {
    f.registerTreesFromText("<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"T\"><AlwaysSuccess/></BehaviorTree>\n"
                            "<BehaviorTree ID=\"U\"><AlwaysSuccess/></BehaviorTree>\n"
                            "<BehaviorTree ID=\"T\"><AlwaysFailure/></BehaviorTree>\n</root>",
                            "twice.xml");
    FAIL() << "the second T would silently replace the first";
  } catch (const TreeLoadError& e) {
    EXPECT_EQ(e.problem().line, 4);
    EXPECT_EQ(e.problem().tree, "T");
    expectAll(e.what(), {"twice.xml", "line 4", "line 2"});
  }
}

TEST(CheckTrees, ForeignLeavesDoNotHideTheNodeBound) {
  BehaviorTreeFactory f;
  TreeLimits limits;
  limits.max_nodes = 4;
  limits.max_nodes_name = "the test's bound";
  f.setLimits(limits);
  // Sequence, SubTree, Sequence, Spin, Wait: five nodes as createTree counts them.
  f.registerTreesFromText(R"(<root BTCPP_format="4" main_tree_to_execute="Main">
<BehaviorTree ID="Main"><Sequence><SubTree ID="Sub"/></Sequence></BehaviorTree>
<BehaviorTree ID="Sub"><Sequence><Spin/><Wait/></Sequence></BehaviorTree>
</root>)", "big.xml");
  const TreeCheck over = f.checkTrees(nav2());
  ASSERT_EQ(over.problems.size(), 1u);
  expectAll(over.problems[0].describe(), {"more than 4 nodes", "the test's bound"});
  EXPECT_EQ(over.unimplemented.size(), 2u);
  limits.max_nodes = 5;
  f.setLimits(limits);
  EXPECT_TRUE(f.checkTrees(nav2()).valid());
}

}  // namespace
}  // namespace aonav::bt
