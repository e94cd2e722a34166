// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/behavior_tree.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "aonav/bt/bt_factory.hpp"
#include "aonav/bt/bt_nodes.hpp"

namespace aonav::bt {
namespace {

// A scripted leaf: returns the statuses of its `script` port ("SRF" = SUCCESS, RUNNING, FAILURE) in
// turn and counts ticks and halts on the blackboard.
class Scripted : public SyncActionNode {
 public:
  using SyncActionNode::SyncActionNode;
  static inline std::map<std::string, int> ticks, halts;

 protected:
  NodeStatus tick() override {
    const std::string script = getInput<std::string>("script");
    const int k = ticks[name()]++;
    const char c = script[static_cast<size_t>(std::min<int>(k, static_cast<int>(script.size()) - 1))];
    return c == 'S' ? NodeStatus::kSuccess : c == 'R' ? NodeStatus::kRunning : NodeStatus::kFailure;
  }
  void halt() override { ++halts[name()]; }
};

// A stateful async action that needs `steps` ticks.
class Work : public StatefulActionNode {
 public:
  using StatefulActionNode::StatefulActionNode;
  static inline int halted = 0;
  NodeStatus onStart() override {
    left_ = getInput<int>("steps");
    return left_ > 0 ? NodeStatus::kRunning : NodeStatus::kSuccess;
  }
  NodeStatus onRunning() override { return --left_ > 0 ? NodeStatus::kRunning : NodeStatus::kSuccess; }
  void onHalted() override { ++halted; }

 private:
  int left_ = 0;
};

BehaviorTreeFactory factory() {
  BehaviorTreeFactory f;
  f.registerNodeType<Scripted>("Scripted");
  f.registerNodeType<Work>("Work");
  Scripted::ticks.clear();
  Scripted::halts.clear();
  Work::halted = 0;
  return f;
}

Tree load(BehaviorTreeFactory& f, const std::string& body) {
  f.registerTreesFromText("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\">" + body + "</BehaviorTree></root>", "test");
  return f.createTree("T");
}

TEST(BehaviorTree, SequenceResumesTheRunningChild) {
  auto f = factory();
  Tree t = load(f, R"(<Sequence><Scripted name="a" script="S"/><Scripted name="b" script="RS"/><Scripted name="c" script="S"/></Sequence>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Scripted::ticks["a"], 1) << "not re-ticked while b runs";
  EXPECT_EQ(Scripted::ticks["c"], 1);
}

TEST(BehaviorTree, ReactiveSequenceRechecksAndHaltsTheRunningChild) {
  auto f = factory();
  Tree t = load(f, R"(<ReactiveSequence><Scripted name="cond" script="SSF"/><Work name="w" steps="5"/></ReactiveSequence>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kFailure) << "the condition failed";
  EXPECT_EQ(Scripted::ticks["cond"], 3);
  EXPECT_EQ(Work::halted, 1) << "the running action was halted";
}

TEST(BehaviorTree, FallbacksAndRoundRobin) {
  auto f = factory();
  Tree a = load(f, R"(<Fallback><Scripted name="x" script="F"/><Scripted name="y" script="S"/></Fallback>)");
  EXPECT_EQ(a.tickOnce(), NodeStatus::kSuccess);
  auto g = factory();
  Tree b = load(g, R"(<ReactiveFallback><Scripted name="p" script="FFS"/><Work name="w" steps="9"/></ReactiveFallback>)");
  EXPECT_EQ(b.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(b.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(b.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Work::halted, 1);
  auto h = factory();
  Tree r = load(h, R"(<RoundRobin><Scripted name="r1" script="S"/><Scripted name="r2" script="F"/><Scripted name="r3" script="S"/></RoundRobin>)");
  EXPECT_EQ(r.tickOnce(), NodeStatus::kSuccess);  // r1
  EXPECT_EQ(r.tickOnce(), NodeStatus::kSuccess);  // r2 fails, r3 succeeds
  EXPECT_EQ(Scripted::ticks["r1"], 1);
  EXPECT_EQ(Scripted::ticks["r3"], 1);
}

TEST(BehaviorTree, PipelineSequenceReticksEarlierChildren) {
  auto f = factory();
  Tree t = load(f, R"(<PipelineSequence><Scripted name="plan" script="SRRRR"/><Work name="follow" steps="2"/></PipelineSequence>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Scripted::ticks["plan"], 3) << "replanning ticked every time";
}

TEST(BehaviorTree, RecoveryNodeRetriesAfterASuccessfulRecovery) {
  auto f = factory();
  Tree t = load(f, R"(<RecoveryNode number_of_retries="2"><Scripted name="nav" script="FFS"/><Scripted name="spin" script="S"/></RecoveryNode>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Scripted::ticks["nav"], 3);
  EXPECT_EQ(Scripted::ticks["spin"], 2);
  auto g = factory();
  Tree u = load(g, R"(<RecoveryNode number_of_retries="1"><Scripted name="nav" script="F"/><Scripted name="spin" script="S"/></RecoveryNode>)");
  EXPECT_EQ(u.tickOnce(), NodeStatus::kFailure) << "out of retries";
}

TEST(BehaviorTree, Decorators) {
  auto f = factory();
  Tree inv = load(f, R"(<Inverter><Scripted name="a" script="S"/></Inverter>)");
  EXPECT_EQ(inv.tickOnce(), NodeStatus::kFailure);
  auto g = factory();
  Tree retry = load(g, R"(<RetryUntilSuccessful num_attempts="3"><Scripted name="a" script="FFS"/></RetryUntilSuccessful>)");
  EXPECT_EQ(retry.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Scripted::ticks["a"], 3);
  auto h = factory();
  Tree rep = load(h, R"(<Repeat num_cycles="4"><Scripted name="a" script="S"/></Repeat>)");
  EXPECT_EQ(rep.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(Scripted::ticks["a"], 4);
  auto i = factory();
  Tree keep = load(i, R"(<KeepRunningUntilFailure><Scripted name="a" script="SSF"/></KeepRunningUntilFailure>)");
  EXPECT_EQ(keep.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(keep.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(keep.tickOnce(), NodeStatus::kFailure);
  auto j = factory();
  Tree timeout = load(j, R"(<Timeout msec="30"><Work name="w" steps="1000"/></Timeout>)");
  EXPECT_EQ(timeout.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(timeout.tickWhileRunning(std::chrono::milliseconds(5)), NodeStatus::kFailure);
  EXPECT_EQ(Work::halted, 1);
  auto k = factory();
  Tree force = load(k, R"(<Sequence><ForceSuccess><AlwaysFailure/></ForceSuccess><ForceFailure><AlwaysSuccess/></ForceFailure></Sequence>)");
  EXPECT_EQ(force.tickOnce(), NodeStatus::kFailure);
}

TEST(BehaviorTree, RateControllerThrottlesItsChild) {
  auto f = factory();
  Tree t = load(f, R"(<RateController hz="0.5"><Scripted name="a" script="S"/></RateController>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning) << "too soon";
  EXPECT_EQ(Scripted::ticks["a"], 1);
}

TEST(BehaviorTree, HaltPropagatesToRunningDescendants) {
  auto f = factory();
  Tree t = load(f, R"(<Sequence><Fallback><Work name="w" steps="10"/></Fallback></Sequence>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kRunning);
  t.haltTree();
  EXPECT_EQ(Work::halted, 1);
  for (const TreeNode* n : t.nodes()) EXPECT_EQ(n->status(), NodeStatus::kIdle) << n->name();
}

TEST(BehaviorTree, BlackboardPortsAndSubTreeRemapping) {
  BehaviorTreeFactory f;
  f.registerSimpleAction("Produce", [](TreeNode& n) {
    n.setOutput<int>("value", n.getInput<int>("seed") * 2);
    return NodeStatus::kSuccess;
  });
  f.registerSimpleCondition("IsAbove", [](TreeNode& n) {
    return n.getInput<int>("value") > n.getInput<int>("limit") ? NodeStatus::kSuccess : NodeStatus::kFailure;
  });
  f.registerTreesFromText(R"(<root BTCPP_format="4" main_tree_to_execute="Main">
      <BehaviorTree ID="Main"><Sequence>
        <Produce seed="{start}" value="{doubled}"/>
        <SubTree ID="Check" number="{doubled}" limit="5"/>
      </Sequence></BehaviorTree>
      <BehaviorTree ID="Check"><IsAbove value="{number}" limit="{limit}"/></BehaviorTree>
    </root>)", "inline");
  EXPECT_EQ(f.mainTree(), "Main");
  auto bb = Blackboard::create();
  bb->set<int>("start", 4);
  Tree t = f.createTree("Main", bb);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  EXPECT_EQ(bb->get<int>("doubled"), 8);
  bb->set<int>("start", 2);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kFailure) << "4 is not above 5";
  EXPECT_THROW(bb->get<std::string>("doubled"), TreeError) << "typed blackboard";
}

TEST(BehaviorTree, TransitionLogUsesBehaviorTreeCppStyle) {
  auto f = factory();
  std::vector<std::string> lines;
  f.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence name="seq"><Scripted name="a" script="S"/></Sequence></BehaviorTree></root>)", "t");
  Tree t = f.createTree("T", Blackboard::create(), [&](double s, const std::string& node, NodeStatus a, NodeStatus b) {
    std::ostringstream line;
    line << "[" << s << "]: " << node << " " << toString(a) << " -> " << toString(b);
    lines.push_back(line.str());
  });
  t.tickOnce();
  ASSERT_GE(lines.size(), 3u);
  EXPECT_NE(lines[0].find("a IDLE -> SUCCESS"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("a SUCCESS -> IDLE"), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find("seq IDLE -> SUCCESS"), std::string::npos) << lines[2];
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_bt.log").string();
  std::filesystem::remove(file);
  Tree logged = f.createTree("T", Blackboard::create(), fileTransitionLog(file));
  logged.tickOnce();
  std::ifstream in(file);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.rfind("[", 0), 0u);
  EXPECT_NE(first.find("]: a IDLE -> SUCCESS"), std::string::npos) << first;
}

TEST(BehaviorTree, BadTreesAreNamedErrors) {
  auto f = factory();
  auto message = [&](const std::string& xml) {
    try {
      f.registerTreesFromText(xml, "bad.xml");
      f.createTree(f.mainTree());
    } catch (const TreeError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("<root><BehaviorTree ID=\"T\"><AlwaysSuccess/></BehaviorTree></root>").find("BTCPP_format"), std::string::npos);
  EXPECT_NE(message("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\"><Flying/></BehaviorTree></root>").find("Flying"), std::string::npos);
  // SubTrees that each use the next one twice, 40 deep: 2^40 nodes (found by aonav_bt_xml_fuzz).
  std::string fan = "<root BTCPP_format=\"4\">";
  for (int i = 0; i < 40; ++i) {
    fan += "<BehaviorTree ID=\"t" + std::to_string(i) + "\"><Sequence><SubTree ID=\"t" + std::to_string(i + 1) +
           "\"/><SubTree ID=\"t" + std::to_string(i + 1) + "\"/></Sequence></BehaviorTree>";
  }
  fan += "<BehaviorTree ID=\"t40\"><AlwaysSuccess/></BehaviorTree></root>";
  EXPECT_NE(message(fan).find("more than 100000 nodes"), std::string::npos);
  EXPECT_NE(message("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\"><Sequence>").find("malformed"), std::string::npos);
  EXPECT_NE(message("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\"><SubTree ID=\"Nope\"/></BehaviorTree></root>").find("Nope"), std::string::npos);
  EXPECT_NE(message("<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\"><Inverter><AlwaysSuccess/><AlwaysSuccess/></Inverter></BehaviorTree></root>").find("one child"), std::string::npos);
  auto g = factory();
  Tree missing = load(g, R"(<Scripted name="s"/>)");
  EXPECT_EQ(missing.tickOnce(), NodeStatus::kFailure) << "a missing input port fails the node at the catch boundary";
  EXPECT_NE(missing.blackboard().get<std::string>(kLastErrorKey).value_or("").find("script"), std::string::npos);
}

// ---- The catch boundary: an exception in a node's tick is that node's FAILURE. ----

BehaviorTreeFactory throwingFactory() {
  auto f = factory();
  f.registerSimpleAction("Throws", [](TreeNode&) -> NodeStatus { throw std::runtime_error("sensor unplugged"); });
  f.registerSimpleAction("ThrowsInt", [](TreeNode&) -> NodeStatus { throw 42; });
  return f;
}

TEST(CatchBoundary, AThrowingNodeIsFailureAndTheFallbackMovesToItsNextChild) {
  auto f = throwingFactory();
  f.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T">
  <Fallback name="try">
    <Throws name="boom"/>
    <Scripted name="next" script="S"/>
  </Fallback>
</BehaviorTree></root>)", "catch.xml");
  std::vector<std::string> transitions, errors;
  TransitionObserver observer(
      [&](double, const std::string& node, NodeStatus a, NodeStatus b) {
        transitions.push_back(node + " " + toString(a) + " -> " + toString(b));
      },
      [&](double, const std::string& node, const std::string& message) { errors.push_back(node + ": " + message); });
  auto bb = Blackboard::create();
  Tree t = f.createTree("T", bb, observer);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess) << "the tree went on past the exception";
  EXPECT_EQ(Scripted::ticks["next"], 1) << "the Fallback ticked its next child";
  ASSERT_FALSE(transitions.empty());
  EXPECT_EQ(transitions.front(), "boom IDLE -> FAILURE") << "the parent saw FAILURE";
  ASSERT_EQ(errors.size(), 1u);
  const std::string last = bb->get<std::string>(kLastErrorKey).value_or("");
  for (const char* needle : {"sensor unplugged", "\"boom\"", "(Throws)", "catch.xml", "line 3"}) {
    EXPECT_NE(last.find(needle), std::string::npos) << needle << ": " << last;
    EXPECT_NE(errors.front().find(needle), std::string::npos) << needle << ": " << errors.front();
  }
  EXPECT_FALSE(t.error()) << "a node's exception is not the tree's error (that is the tick budget's)";
}

TEST(CatchBoundary, ASequenceFailsAtAThrowingChildAndTicksNothingAfterIt) {
  auto f = throwingFactory();
  Tree t = load(f, R"(<Sequence><Scripted name="before" script="S"/><ThrowsInt name="odd"/><Scripted name="after" script="S"/></Sequence>)");
  EXPECT_EQ(t.tickOnce(), NodeStatus::kFailure);
  EXPECT_EQ(Scripted::ticks["before"], 1);
  EXPECT_EQ(Scripted::ticks.count("after"), 0u);
  EXPECT_NE(t.blackboard().get<std::string>(kLastErrorKey).value_or("").find("not a std::exception"), std::string::npos);
  // The tree keeps working: the next tick runs the sequence again.
  EXPECT_EQ(t.tickOnce(), NodeStatus::kFailure);
  EXPECT_EQ(Scripted::ticks["before"], 2);
}

TEST(CatchBoundary, AnErrorInsideASubTreeReachesTheRootBlackboard) {
  auto f = throwingFactory();
  f.registerTreesFromText(R"(<root BTCPP_format="4" main_tree_to_execute="Main">
    <BehaviorTree ID="Main"><Inverter><SubTree ID="Inner"/></Inverter></BehaviorTree>
    <BehaviorTree ID="Inner"><Throws name="deep"/></BehaviorTree></root>)", "sub.xml");
  auto bb = Blackboard::create();
  Tree t = f.createTree("Main", bb);
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess) << "the inverted FAILURE";
  EXPECT_NE(bb->get<std::string>(kLastErrorKey).value_or("").find("\"deep\""), std::string::npos);
}

TEST(CatchBoundary, TheFileLogCarriesTheErrorLine) {
  auto f = throwingFactory();
  f.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><ForceSuccess><Throws name="boom"/></ForceSuccess></BehaviorTree></root>)", "t");
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_bt_catch.log").string();
  std::filesystem::remove(file);
  Tree t = f.createTree("T", Blackboard::create(), fileTransitionLog(file));
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_GE(lines.size(), 2u);
  EXPECT_NE(lines[0].find("]: boom ERROR: node \"boom\" (Throws)"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("sensor unplugged"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("]: boom IDLE -> FAILURE"), std::string::npos) << lines[1];
}

// The engine's own guarantees are not a node's failure: a log that cannot be written ends the run.
TEST(CatchBoundary, ATransitionLogThatCannotBeWrittenStillEndsTheRun) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full to make writes fail";
  auto g = throwingFactory();
  g.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><Scripted name="a" script="S"/></Sequence></BehaviorTree></root>)", "t");
  Tree logged = g.createTree("T", Blackboard::create(), fileTransitionLog("/dev/full"));
  EXPECT_THROW(logged.tickOnce(), TransitionLogError);
}

}  // namespace
}  // namespace aonav::bt

namespace aonav::bt {
namespace {

BehaviorTreeFactory boundedFactory(std::uint64_t max_ticks, bool reset_each_tick = true) {
  BehaviorTreeFactory f = factory();
  TreeLimits limits;
  limits.ticks.max_ticks = max_ticks;
  limits.ticks.limit_name = "test.max_ticks";
  limits.ticks.reset_each_tick = reset_each_tick;
  f.setLimits(limits);
  return f;
}

std::string buildError(BehaviorTreeFactory& f, const std::string& xml) {
  try {
    f.registerTreesFromText(xml, "bad.xml");
    f.createTree(f.mainTree());
  } catch (const TreeError& e) {
    return e.what();
  }
  return "";
}

// BehaviorTree.CPP reads -1 as "forever"; inside one tick that never returns. Here the loop ends at
// the tick budget: FAILURE, the tree halted, and an error naming the limit.
TEST(TreeLimits, LoopsThatNeverEndStopAtTheTickBudgetWithFailureAndANamedError) {
  for (const std::string body : {R"(<RetryUntilSuccessful num_attempts="-1"><Scripted name="a" script="F"/></RetryUntilSuccessful>)",
                                 R"(<Repeat num_cycles="-1"><Scripted name="a" script="S"/></Repeat>)",
                                 R"(<RecoveryNode number_of_retries="2000000000"><Scripted name="a" script="F"/><Scripted name="r" script="S"/></RecoveryNode>)",
                                 R"(<RecoveryNode number_of_retries="-1"><Scripted name="a" script="F"/><Scripted name="r" script="S"/></RecoveryNode>)"}) {
    auto f = boundedFactory(500);
    Tree t = load(f, body);
    EXPECT_EQ(t.tickOnce(), NodeStatus::kFailure) << body;
    ASSERT_TRUE(t.error().has_value()) << body;
    EXPECT_NE(t.error()->find("test.max_ticks"), std::string::npos) << *t.error();
    EXPECT_NE(t.error()->find("more than 500 node ticks"), std::string::npos) << *t.error();
    EXPECT_LT(Scripted::ticks["a"], 500) << body;
    for (const TreeNode* n : t.nodes()) EXPECT_EQ(n->status(), NodeStatus::kIdle) << "halted: " << n->name();
  }
}

TEST(TreeLimits, TheBudgetIsPerTickByDefaultOrBetweenResetsWhenAskedFor) {
  auto f = boundedFactory(3);
  Tree per_tick = load(f, R"(<Sequence><Work name="w" steps="20"/></Sequence>)");
  EXPECT_EQ(per_tick.tickWhileRunning(), NodeStatus::kSuccess) << "two node ticks per tick, 20 ticks";
  auto g = boundedFactory(7, /*reset_each_tick=*/false);
  Tree spanning = load(g, R"(<Sequence><Work name="w" steps="20"/></Sequence>)");
  EXPECT_EQ(spanning.tickWhileRunning(), NodeStatus::kFailure) << "a RUNNING tree that never resets";
  ASSERT_TRUE(spanning.error().has_value());
  EXPECT_EQ(spanning.tickOnce(), NodeStatus::kFailure) << "stays spent";
  spanning.resetTickBudget();
  EXPECT_FALSE(spanning.error().has_value());
  EXPECT_EQ(spanning.tickOnce(), NodeStatus::kRunning) << "renewed";
}

TEST(TreeLimits, CountsBelowMinusOneAndBadRatesAreRefusedWhenTheTreeIsBuilt) {
  const std::string head = "<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\">\n";
  const std::string tail = "</BehaviorTree></root>";
  auto f = factory();
  const std::string retry = buildError(f, head + R"(<RetryUntilSuccessful num_attempts="-2"><AlwaysSuccess/></RetryUntilSuccessful>)" + tail);
  EXPECT_NE(retry.find("num_attempts = -2"), std::string::npos) << retry;
  EXPECT_NE(retry.find("bad.xml, line 2"), std::string::npos) << retry;
  EXPECT_NE(buildError(f, head + R"(<Repeat num_cycles="many"><AlwaysSuccess/></Repeat>)" + tail).find("num_cycles"), std::string::npos);
  EXPECT_NE(buildError(f, head + R"(<RecoveryNode number_of_retries="-5"><AlwaysFailure/><AlwaysSuccess/></RecoveryNode>)" + tail)
                .find("number_of_retries = -5"),
            std::string::npos);
  EXPECT_NE(buildError(f, head + R"(<Timeout msec="-1"><AlwaysSuccess/></Timeout>)" + tail).find("msec = -1"), std::string::npos);
  EXPECT_NE(buildError(f, head + R"(<RateController hz="0"><AlwaysSuccess/></RateController>)" + tail).find("hz"), std::string::npos);
  EXPECT_EQ(buildError(f, head + R"(<Repeat num_cycles="{n}"><AlwaysSuccess/></Repeat>)" + tail), "")
      << "a {key} port is checked when it is read";
}

TEST(TreeLimits, TheNodeBoundIsASettingNamedInTheError) {
  auto f = factory();
  TreeLimits limits;
  limits.max_nodes = 3;
  limits.max_nodes_name = "test.max_nodes";
  f.setLimits(limits);
  const std::string e = buildError(
      f, R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><AlwaysSuccess/><AlwaysSuccess/><AlwaysSuccess/></Sequence></BehaviorTree></root>)");
  EXPECT_NE(e.find("more than 3 nodes"), std::string::npos) << e;
  EXPECT_NE(e.find("test.max_nodes"), std::string::npos) << e;
  limits.max_nodes = 0;
  EXPECT_THROW(f.setLimits(limits), TreeError);
  limits.max_nodes = 10;
  limits.ticks.max_ticks = 0;
  EXPECT_THROW(f.setLimits(limits), TreeError);
}

// tinyxml2 stops elements at 100 deep; SubTrees multiply that. Building, ticking and halting recurse.
TEST(TreeLimits, NestingThroughSubTreesIsBounded) {
  std::string xml = "<root BTCPP_format=\"4\" main_tree_to_execute=\"t0\">";
  for (int i = 0; i < 30; ++i) {
    xml += "<BehaviorTree ID=\"t" + std::to_string(i) + "\">";
    for (int k = 0; k < 50; ++k) xml += "<Inverter>";
    xml += i == 29 ? "<AlwaysSuccess/>" : "<SubTree ID=\"t" + std::to_string(i + 1) + "\"/>";
    for (int k = 0; k < 50; ++k) xml += "</Inverter>";
    xml += "</BehaviorTree>";
  }
  xml += "</root>";
  auto f = factory();
  const std::string e = buildError(f, xml);
  EXPECT_NE(e.find("deeper than 1000"), std::string::npos) << e;
}

TEST(TransitionLog, StopsAtItsLimitWithOneLineSayingSo) {
  auto f = factory();
  f.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Repeat num_cycles="100"><Scripted name="a" script="S"/></Repeat></BehaviorTree></root>)", "t");
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_bt_capped.log").string();
  std::filesystem::remove(file);
  Tree t = f.createTree("T", Blackboard::create(), fileTransitionLog(file, 300, "test.max_log_bytes"));
  EXPECT_EQ(t.tickOnce(), NodeStatus::kSuccess);
  std::ifstream in(file);
  std::vector<std::string> lines;
  size_t bytes = 0;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(line);
    bytes += line.size() + 1;
  }
  ASSERT_GE(lines.size(), 2u);
  EXPECT_LE(bytes, 300u + 200u) << "the limit and one truncation line";
  size_t truncations = 0;
  for (const auto& line : lines) truncations += line.find("truncated") != std::string::npos;
  EXPECT_EQ(truncations, 1u);
  EXPECT_NE(lines.back().find("truncated"), std::string::npos) << lines.back();
  EXPECT_NE(lines.back().find("test.max_log_bytes"), std::string::npos) << lines.back();
  EXPECT_NE(lines.front().find("a IDLE -> SUCCESS"), std::string::npos) << "normal lines before it";
}

TEST(TransitionLog, AFailedWriteIsAnErrorNamingTheFile) {
  ASSERT_TRUE(std::filesystem::exists("/dev/full"));
  auto f = factory();
  f.registerTreesFromText(R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Scripted name="a" script="S"/></BehaviorTree></root>)", "t");
  Tree t = f.createTree("T", Blackboard::create(), fileTransitionLog("/dev/full"));
  try {
    t.tickOnce();
    ADD_FAILURE() << "the write to /dev/full (no space left) was not noticed";
  } catch (const TreeError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
  }
}

TEST(BehaviorTreeFiles, AFileOverTheFixedLimitOrNotAFileIsRefusedByName) {
  const auto dir = std::filesystem::temp_directory_path() / "aonav_bt_files";
  std::filesystem::create_directories(dir);
  const std::string big = (dir / "big.xml").string();
  std::ofstream(big) << "<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\"><AlwaysSuccess/></BehaviorTree></root><!--"
                     << std::string(BehaviorTreeFactory::kMaxTreeFileBytes, 'x') << "-->";
  BehaviorTreeFactory f;
  for (const std::string& file : {big, dir.string()}) {
    try {
      f.registerTreesFromFile(file);
      ADD_FAILURE() << file << " was read";
    } catch (const TreeError& e) {
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove_all(dir);
}

// A misspelt port used to be ignored (the node ran with its default); declared ports catch it.
TEST(TreePorts, AnAttributeThatIsNotADeclaredPortIsRefusedListingTheValidOnes) {
  auto f = factory();
  const std::string e = buildError(f, R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Repeat name="r" num_cylces="3"><AlwaysSuccess/></Repeat></BehaviorTree></root>)");
  EXPECT_NE(e.find("\"num_cylces\""), std::string::npos) << e;
  EXPECT_NE(e.find("its ports: num_cycles"), std::string::npos) << e;
  EXPECT_NE(e.find("bad.xml"), std::string::npos) << e;
  EXPECT_NE(buildError(f, R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence _skipIf="true"><AlwaysSuccess/></Sequence></BehaviorTree></root>)")
                .find("_skipIf"),
            std::string::npos)
      << "BehaviorTree.CPP's scripting attributes are not supported: refused, not ignored";
  EXPECT_EQ(buildError(f, R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Scripted name="s" script="S" anything="1"/></BehaviorTree></root>)"), "")
      << "a type without a declaration takes any attribute";
  f.registerSimpleAction("Repeat", [](TreeNode&) { return NodeStatus::kSuccess; });
  EXPECT_EQ(buildError(f, R"(<root BTCPP_format="4"><BehaviorTree ID="T"><Repeat other="1"/></BehaviorTree></root>)"), "")
      << "a new type under an old ID does not inherit its declaration";
}

}  // namespace
}  // namespace aonav::bt
