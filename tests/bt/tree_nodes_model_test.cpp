// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/tree_nodes_model.hpp"

#include <gtest/gtest.h>
#include <tinyxml2.h>

#include "aonav/bt/bt_factory.hpp"

namespace aonav::bt {
namespace {

TEST(TreeNodesModel, TheWrittenModelsAreBehaviorTreeCppV4XmlAndReadBackTheSame) {
  const BehaviorTreeFactory f;
  const std::vector<NodeModel> models = f.models();
  const std::string xml = writeTreeNodesModel(models);
  // The shape Groot2 reads, checked with tinyxml2 directly.
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.Parse(xml.c_str()), tinyxml2::XML_SUCCESS) << xml;
  const tinyxml2::XMLElement* root = doc.FirstChildElement("root");
  ASSERT_NE(root, nullptr);
  EXPECT_STREQ(root->Attribute("BTCPP_format"), "4");
  const tinyxml2::XMLElement* section = root->FirstChildElement("TreeNodesModel");
  ASSERT_NE(section, nullptr);
  bool saw_rate = false;
  for (const tinyxml2::XMLElement* e = section->FirstChildElement(); e != nullptr; e = e->NextSiblingElement()) {
    if (std::string(e->Attribute("ID")) != "RateController") continue;
    saw_rate = true;
    EXPECT_STREQ(e->Name(), "Decorator");
    const tinyxml2::XMLElement* port = e->FirstChildElement("input_port");
    ASSERT_NE(port, nullptr);
    EXPECT_STREQ(port->Attribute("name"), "hz");
    EXPECT_STREQ(port->Attribute("type"), "double");
    EXPECT_STREQ(port->Attribute("default"), "10");
    EXPECT_NE(std::string(port->GetText()).find("Hz"), std::string::npos);
  }
  EXPECT_TRUE(saw_rate);
  // And the engine's reader gives the same models back.
  const std::vector<NodeModel> back = readTreeNodesModel(xml, "models.xml");
  ASSERT_EQ(back.size(), models.size());
  for (size_t i = 0; i < models.size(); ++i) {
    EXPECT_EQ(back[i].id, models[i].id);
    EXPECT_EQ(back[i].kind, models[i].kind);
    EXPECT_EQ(back[i].description, models[i].description);
    ASSERT_EQ(back[i].ports.size(), models[i].ports.size()) << models[i].id;
    for (size_t k = 0; k < models[i].ports.size(); ++k) {
      EXPECT_EQ(back[i].ports[k].name, models[i].ports[k].name);
      EXPECT_EQ(back[i].ports[k].direction, models[i].ports[k].direction);
      EXPECT_EQ(back[i].ports[k].type, models[i].ports[k].type);
      EXPECT_EQ(back[i].ports[k].default_value, models[i].ports[k].default_value);
      EXPECT_EQ(back[i].ports[k].description, models[i].ports[k].description);
    }
  }
}

TEST(TreeNodesModel, EveryBuiltInNodeIsDeclared) {
  const BehaviorTreeFactory f;
  std::vector<std::string> ids;
  for (const NodeModel& m : f.models()) ids.push_back(m.id);
  // The built-ins bt_factory.hpp lists, by ID order.
  const std::vector<std::string> expected{
      "AlwaysFailure", "AlwaysSuccess", "Fallback", "ForceFailure", "ForceSuccess", "Inverter",
      "KeepRunningUntilFailure", "PipelineSequence", "RateController", "ReactiveFallback", "ReactiveSequence",
      "RecoveryNode", "Repeat", "RetryUntilSuccessful", "RoundRobin", "Sequence", "Timeout"};
  EXPECT_EQ(ids, expected);
}

TEST(TreeNodesModel, MalformedModelsAreNamedErrors) {
  EXPECT_THROW(readTreeNodesModel("<root BTCPP_format=\"4\"/>", "m.xml"), TreeError);
  EXPECT_THROW(readTreeNodesModel("<root><TreeNodesModel><Widget ID=\"x\"/></TreeNodesModel></root>", "m.xml"), TreeError);
  EXPECT_THROW(readTreeNodesModel("<root><TreeNodesModel><Action/></TreeNodesModel></root>", "m.xml"), TreeError);
  EXPECT_THROW(readTreeNodesModel("<root><TreeNodesModel><Action ID=\"a\"><input_port/></Action></TreeNodesModel></root>", "m.xml"),
               TreeError);
}

TEST(TreeNodesModel, PortLiteralsAreCheckedByType) {
  auto port = [](const char* type) { return optionalInputPort("p", type, ""); };
  EXPECT_EQ(checkPortLiteral(port("int"), "-3"), "");
  EXPECT_NE(checkPortLiteral(port("int"), "3.5"), "");
  EXPECT_NE(checkPortLiteral(port("int"), "99999999999"), "") << "out of the range of an int";
  EXPECT_EQ(checkPortLiteral(port("unsigned"), "7"), "");
  EXPECT_NE(checkPortLiteral(port("unsigned"), "-1"), "");
  EXPECT_EQ(checkPortLiteral(port("double"), "1e-3"), "");
  EXPECT_NE(checkPortLiteral(port("double"), "1.0m"), "");
  EXPECT_EQ(checkPortLiteral(port("bool"), "true"), "");
  EXPECT_NE(checkPortLiteral(port("bool"), "True"), "");
  EXPECT_EQ(checkPortLiteral(port("std::string"), "anything"), "");
}

// BehaviorTree.CPP v4's OutputPort<T>("path", "{path}", ...): an output port may name the key it
// writes when the tree does not give it, and Groot2's model shows that default.
TEST(TreeNodesModel, AnOutputPortsDefaultKeyIsUsedWhenTheTreeLeavesThePortOutAndIsExported) {
  NodeModel model;
  model.id = "Plan";
  model.ports = {inputPort("goal", "std::string", "{goal}", "where to"), outputPort("path", "Path", "{path}", "the plan"),
                 outputPort("cost", "double", "the cost")};
  ASSERT_EQ(model.port("path")->default_value, std::optional<std::string>("{path}"));
  EXPECT_FALSE(model.port("cost")->default_value.has_value()) << "an output without a default stays without";
  std::map<std::string, std::string> left_out;
  applyPortDefaults(model, left_out);
  EXPECT_EQ(left_out, (std::map<std::string, std::string>{{"goal", "{goal}"}, {"path", "{path}"}}));
  std::map<std::string, std::string> remapped{{"path", "{p2}"}};
  applyPortDefaults(model, remapped);
  EXPECT_EQ(remapped.at("path"), "{p2}") << "a port the tree gives keeps its value";

  const std::string xml = writeTreeNodesModel({model});
  EXPECT_NE(xml.find(R"(<output_port name="path" type="Path" default="{path}">the plan</output_port>)"), std::string::npos)
      << xml;
  const std::vector<NodeModel> back = readTreeNodesModel(xml, "models.xml");
  ASSERT_EQ(back.size(), 1u);
  ASSERT_NE(back[0].port("path"), nullptr);
  EXPECT_EQ(back[0].port("path")->direction, PortDirection::kOutput);
  EXPECT_EQ(back[0].port("path")->default_value, std::optional<std::string>("{path}"));
}

TEST(TreeNodesModel, AnOutputPortsDefaultMustBeAKey) {
  EXPECT_THROW(outputPort("path", "Path", "path", "the plan"), TreeError);
  EXPECT_THROW(outputPort("path", "Path", "{}", "the plan"), TreeError);
}

// A node wired to a key nobody wrote fails naming itself, the port and the key; a data port given
// a literal says that it takes a key.
TEST(TreeNodesModel, ReadingAKeyNobodyWroteNamesNodePortAndKey) {
  NodeConfig config;
  config.name = "follow";
  config.id = "Follow";
  config.ports = {{"path", "{p3}"}, {"plan", "a literal"}};
  struct Leaf : SyncActionNode {
    using SyncActionNode::SyncActionNode;
    NodeStatus tick() override { return NodeStatus::kSuccess; }
  };
  const Leaf leaf(config);
  try {
    leaf.getInput<std::shared_ptr<const std::vector<double>>>("path");
    ADD_FAILURE() << "an unset key was read";
  } catch (const TreeError& e) {
    const std::string what = e.what();
    for (const char* needle : {"\"follow\"", "(Follow)", "port path", "\"p3\"", "unset"}) {
      EXPECT_NE(what.find(needle), std::string::npos) << needle << ": " << what;
    }
  }
  try {
    leaf.getInput<std::shared_ptr<const std::vector<double>>>("plan");
    ADD_FAILURE() << "a literal was read as a pointer";
  } catch (const TreeError& e) {
    EXPECT_NE(std::string(e.what()).find("{key}"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace aonav::bt
