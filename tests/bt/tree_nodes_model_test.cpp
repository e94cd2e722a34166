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

}  // namespace
}  // namespace aonav::bt
