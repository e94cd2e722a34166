// SPDX-License-Identifier: Apache-2.0
// The .btlog (BehaviorTree.CPP's FileLogger2 file, what Groot2 replays), read back by a reader
// written here from the format's description, not from the writer: the header, the tree's XML
// with its uids, and the transitions of a known tree ticked in a known way.
#include "aonav/bt/groot2_log.hpp"

#include <tinyxml2.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/bt/bt_factory.hpp"
#include "aonav/bt/bt_nodes.hpp"

namespace aonav::bt {
namespace {

// ---- An independent reader of the format ----------------------------------------------------
// "BTCPP4-FileLogger2", protocol byte 1, int32 XML length, the XML, int64 start (microseconds
// since the epoch), then 9-byte records: 6 bytes of microseconds since the start, uint16 uid,
// uint8 status (IDLE 0, RUNNING 1, SUCCESS 2, FAILURE 3, SKIPPED 4); all little-endian.

struct Record {
  std::uint64_t usec = 0;
  int uid = 0;
  int status = 0;
};

struct Btlog {
  std::string xml;
  std::int64_t start_usec = 0;
  std::vector<Record> records;
  size_t header_bytes = 0;
  size_t trailing_bytes = 0;  // bytes after the last whole record (none in a whole file)
};

std::uint64_t littleEndian(const std::string& bytes, size_t at, int count) {
  std::uint64_t value = 0;
  for (int i = count - 1; i >= 0; --i) {
    value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<size_t>(i)]);
  }
  return value;
}

std::string readBytes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

Btlog decode(const std::string& file) {
  const std::string bytes = readBytes(file);
  Btlog log;
  const std::string magic = "BTCPP4-FileLogger2";
  EXPECT_GE(bytes.size(), magic.size() + 1 + 4) << file;
  if (bytes.size() < magic.size() + 1 + 4) return log;
  EXPECT_EQ(bytes.substr(0, magic.size()), magic);
  EXPECT_EQ(static_cast<int>(static_cast<unsigned char>(bytes[magic.size()])), 1) << "protocol";
  const auto xml_size = static_cast<std::int32_t>(littleEndian(bytes, magic.size() + 1, 4));
  const size_t xml_at = magic.size() + 1 + 4;
  EXPECT_GT(xml_size, 0);
  EXPECT_GE(bytes.size(), xml_at + static_cast<size_t>(xml_size) + 8);
  if (xml_size <= 0 || bytes.size() < xml_at + static_cast<size_t>(xml_size) + 8) return log;
  log.xml = bytes.substr(xml_at, static_cast<size_t>(xml_size));
  log.start_usec = static_cast<std::int64_t>(littleEndian(bytes, xml_at + static_cast<size_t>(xml_size), 8));
  log.header_bytes = xml_at + static_cast<size_t>(xml_size) + 8;
  size_t at = log.header_bytes;
  for (; at + 9 <= bytes.size(); at += 9) {
    log.records.push_back({littleEndian(bytes, at, 6), static_cast<int>(littleEndian(bytes, at + 6, 2)),
                           static_cast<int>(static_cast<unsigned char>(bytes[at + 8]))});
  }
  log.trailing_bytes = bytes.size() - at;
  return log;
}

// Every element of the trees (not of <TreeNodesModel>) that carries a `_uid`, in document order.
struct UidElement {
  std::string tag;
  std::string label;  // name="...", or ID="..." for a SubTree
  int uid = 0;
  std::string tree;   // the <BehaviorTree ID> it is in
};

void collectUids(const tinyxml2::XMLElement* e, const std::string& tree, std::vector<UidElement>& out) {
  for (const tinyxml2::XMLElement* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
    if (const char* uid = c->Attribute("_uid")) {
      const char* label = std::string(c->Name()) == "SubTree" ? c->Attribute("ID") : c->Attribute("name");
      out.push_back({c->Name(), label != nullptr ? label : "", std::stoi(uid), tree});
    }
    collectUids(c, tree, out);
  }
}

struct ParsedXml {
  std::vector<UidElement> nodes;
  std::vector<std::pair<std::string, std::string>> trees;  // (ID, _fullpath) of each <BehaviorTree>
  std::set<std::string> models;                            // IDs in <TreeNodesModel>
  std::string format;
};

ParsedXml parse(const std::string& xml) {
  ParsedXml parsed;
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.Parse(xml.c_str(), xml.size()), tinyxml2::XML_SUCCESS) << xml;
  const tinyxml2::XMLElement* root = doc.FirstChildElement("root");
  EXPECT_NE(root, nullptr);
  if (root == nullptr) return parsed;
  if (const char* format = root->Attribute("BTCPP_format")) parsed.format = format;
  for (const tinyxml2::XMLElement* t = root->FirstChildElement("BehaviorTree"); t != nullptr;
       t = t->NextSiblingElement("BehaviorTree")) {
    const char* id = t->Attribute("ID");
    const char* path = t->Attribute("_fullpath");
    parsed.trees.emplace_back(id != nullptr ? id : "", path != nullptr ? path : "(none)");
    collectUids(t, id != nullptr ? id : "", parsed.nodes);
  }
  if (const tinyxml2::XMLElement* models = root->FirstChildElement("TreeNodesModel")) {
    for (const tinyxml2::XMLElement* m = models->FirstChildElement(); m != nullptr; m = m->NextSiblingElement()) {
      if (const char* id = m->Attribute("ID")) parsed.models.insert(id);
    }
  }
  return parsed;
}

// ---- The known tree --------------------------------------------------------------------------

// A stateful action that needs `steps` ticks.
class Steps : public StatefulActionNode {
 public:
  using StatefulActionNode::StatefulActionNode;
  NodeStatus onStart() override {
    left_ = getInput<int>("steps");
    return left_ > 0 ? NodeStatus::kRunning : NodeStatus::kSuccess;
  }
  NodeStatus onRunning() override { return --left_ > 0 ? NodeStatus::kRunning : NodeStatus::kSuccess; }

 private:
  int left_ = 0;
};

// Two leaves share the name "dup": a log that told nodes apart by name would mix them up.
constexpr const char* kKnownTree = R"(<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="root">
      <Fallback name="choose">
        <AlwaysFailure name="dup"/>
        <AlwaysSuccess name="dup"/>
      </Fallback>
      <SubTree ID="Sub" name="sub"/>
      <Steps name="w" steps="2"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Inverter name="inv"><AlwaysFailure name="no"/></Inverter>
  </BehaviorTree>
</root>)";

BehaviorTreeFactory knownFactory() {
  BehaviorTreeFactory f;
  f.registerNodeType<Steps>("Steps");
  f.registerTreesFromText(kKnownTree, "known.xml");
  return f;
}

std::string tempFile(const std::string& name) {
  const std::string file = (std::filesystem::temp_directory_path() / name).string();
  std::filesystem::remove(file);
  return file;
}

// Ticks the known tree to its end (three ticks: Steps runs for two) and halts it.
void runKnownTree(const BehaviorTreeFactory& f, Groot2Log& log) {
  Tree tree = f.createTree("Main", Blackboard::create(), log.observer());
  log.start(tree, f);
  EXPECT_EQ(tree.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(tree.tickOnce(), NodeStatus::kRunning);
  EXPECT_EQ(tree.tickOnce(), NodeStatus::kSuccess);
  tree.haltTree();
}

// What runKnownTree logs to the temporary file `name` under the default limit: the file decoded,
// and whether the log said it dropped transitions.
struct KnownRun {
  Btlog decoded;
  bool dropped = false;
  bool truncated() const { return dropped; }
};

KnownRun knownTreeRun(const BehaviorTreeFactory& f, const std::string& name) {
  const std::string file = tempFile(name);
  Groot2Log log(file);
  runKnownTree(f, log);
  return {decode(file), log.truncated()};
}

TEST(Groot2Log, TheHeaderIsBtCppsAndTheXmlNumbersEveryNodeDepthFirstFromOne) {
  const BehaviorTreeFactory f = knownFactory();
  const Btlog decoded = knownTreeRun(f, "aonav_groot2_known.btlog").decoded;
  EXPECT_EQ(decoded.trailing_bytes, 0u);
  const ParsedXml xml = parse(decoded.xml);
  EXPECT_EQ(xml.format, "4");
  // The main tree first (path ""), then the SubTree's instance under its name.
  const std::vector<std::pair<std::string, std::string>> trees{{"Main", ""}, {"Sub", "sub"}};
  EXPECT_EQ(xml.trees, trees);
  // BehaviorTree.CPP numbers nodes as it creates them: depth first, a SubTree's nodes right after
  // it (uids 6 and 7, before the Sequence's next child 8), though they are written in their own
  // <BehaviorTree>.
  std::vector<std::tuple<std::string, std::string, int, std::string>> got;
  for (const UidElement& e : xml.nodes) got.emplace_back(e.tag, e.label, e.uid, e.tree);
  const std::vector<std::tuple<std::string, std::string, int, std::string>> expected{
      {"Sequence", "root", 1, "Main"},     {"Fallback", "choose", 2, "Main"}, {"AlwaysFailure", "dup", 3, "Main"},
      {"AlwaysSuccess", "dup", 4, "Main"}, {"SubTree", "Sub", 5, "Main"},     {"Steps", "w", 8, "Main"},
      {"Inverter", "inv", 6, "Sub"},       {"AlwaysFailure", "no", 7, "Sub"}};
  EXPECT_EQ(got, expected);
  // Every uid once, as many as the tree has nodes.
  std::set<int> uids;
  for (const UidElement& e : xml.nodes) EXPECT_TRUE(uids.insert(e.uid).second) << "uid " << e.uid << " twice";
  const Tree tree = f.createTree("Main");
  EXPECT_EQ(uids.size(), tree.nodes().size());
  // Ports are attributes; the built-in nodes' models are included, as BehaviorTree.CPP's logger does.
  EXPECT_NE(decoded.xml.find("steps=\"2\""), std::string::npos) << decoded.xml;
  EXPECT_TRUE(xml.models.count("Sequence") && xml.models.count("AlwaysSuccess") && xml.models.count("Inverter"));
}

TEST(Groot2Log, AKnownTreeTickedAKnownWayGivesItsTransitionsInBtCppsNumbering) {
  const BehaviorTreeFactory f = knownFactory();
  const std::string file = tempFile("aonav_groot2_transitions.btlog");
  const auto before = std::chrono::system_clock::now();
  Groot2Log log(file);
  runKnownTree(f, log);
  const auto after = std::chrono::system_clock::now();
  const Btlog decoded = decode(file);
  // (uid, new status): IDLE 0, RUNNING 1, SUCCESS 2, FAILURE 3. Children go back to IDLE when
  // their parent ends; the second tick changes nothing (Steps stays RUNNING).
  const std::vector<std::pair<int, int>> expected{
      // tick 1: the Fallback's first dup fails, the second succeeds, both are reset
      {3, 3}, {4, 2}, {3, 0}, {4, 0}, {2, 2},
      // the SubTree: the Inverter turns its child's FAILURE into SUCCESS
      {7, 3}, {7, 0}, {6, 2}, {6, 0}, {5, 2},
      // Steps starts, the Sequence waits for it
      {8, 1}, {1, 1},
      // tick 3: Steps ends, the Sequence succeeds and resets its children
      {8, 2}, {2, 0}, {5, 0}, {8, 0}, {1, 2},
      // haltTree
      {1, 0}};
  std::vector<std::pair<int, int>> got;
  for (const Record& r : decoded.records) got.emplace_back(r.uid, r.status);
  EXPECT_EQ(got, expected);
  EXPECT_EQ(log.transitions(), expected.size());
  EXPECT_FALSE(log.truncated());
  // Times only grow; the start is the tree's creation, between the clock readings around it.
  for (size_t i = 1; i < decoded.records.size(); ++i) EXPECT_LE(decoded.records[i - 1].usec, decoded.records[i].usec);
  const auto usec = [](std::chrono::system_clock::time_point t) {
    return std::chrono::duration_cast<std::chrono::microseconds>(t.time_since_epoch()).count();
  };
  EXPECT_GE(decoded.start_usec, usec(before) - 1000);
  EXPECT_LE(decoded.start_usec, usec(after) + 1000);
  for (const Record& r : decoded.records) {
    EXPECT_LE(r.status, 4);
    EXPECT_LE(static_cast<std::int64_t>(r.usec), usec(after) - usec(before) + 1000);
  }
}

TEST(Groot2Log, NestedSubTreesWithoutNamesArePathedByIdAndUidInCreationOrder) {
  BehaviorTreeFactory f;
  f.registerTreesFromText(R"(<root BTCPP_format="4" main_tree_to_execute="Main">
    <BehaviorTree ID="Main"><Sequence><SubTree ID="A"/><SubTree ID="B"/></Sequence></BehaviorTree>
    <BehaviorTree ID="A"><Sequence><SubTree ID="B"/><AlwaysSuccess/></Sequence></BehaviorTree>
    <BehaviorTree ID="B"><AlwaysSuccess name="leaf"/></BehaviorTree>
  </root>)", "nested.xml");
  const Tree tree = f.createTree("Main");
  const ParsedXml xml = parse(groot2TreeXml(tree, f));
  // uids: Sequence 1, SubTree A 2, A's Sequence 3, SubTree B 4, B's leaf 5, A's AlwaysSuccess 6,
  // SubTree B 7, B's leaf 8. The instances in the order they are created, each path "ID::uid".
  const std::vector<std::pair<std::string, std::string>> trees{
      {"Main", ""}, {"A", "A::2"}, {"B", "A::2/B::4"}, {"B", "B::7"}};
  EXPECT_EQ(xml.trees, trees);
  std::vector<std::pair<int, std::string>> got;
  for (const UidElement& e : xml.nodes) got.emplace_back(e.uid, e.tree + ":" + e.label);
  const std::vector<std::pair<int, std::string>> expected{{1, "Main:Sequence"}, {2, "Main:A"}, {7, "Main:B"},
                                                          {3, "A:Sequence"},    {4, "A:B"},    {6, "A:AlwaysSuccess"},
                                                          {5, "B:leaf"},        {8, "B:leaf"}};
  EXPECT_EQ(got, expected);
}

TEST(Groot2Log, TransitionsPastTheLimitAreDroppedAndTheFileStaysWhole) {
  const BehaviorTreeFactory f = knownFactory();
  const KnownRun whole = knownTreeRun(f, "aonav_groot2_whole.btlog");
  const Btlog& all = whole.decoded;
  ASSERT_EQ(all.records.size(), 18u);
  // Room for the header and three records and a bit: three records, then nothing.
  const std::string capped_file = tempFile("aonav_groot2_capped.btlog");
  Groot2Log capped(capped_file, all.header_bytes + 3 * kGroot2TransitionBytes + 5);
  runKnownTree(f, capped);
  EXPECT_TRUE(capped.truncated());
  EXPECT_EQ(capped.transitions(), 3u);
  EXPECT_EQ(std::filesystem::file_size(capped_file), all.header_bytes + 3 * kGroot2TransitionBytes);
  const Btlog cut = decode(capped_file);
  EXPECT_EQ(cut.trailing_bytes, 0u);
  ASSERT_EQ(cut.records.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(cut.records[i].uid, all.records[i].uid);
    EXPECT_EQ(cut.records[i].status, all.records[i].status);
  }
  EXPECT_FALSE(whole.truncated()) << "positive control: the same run without a limit is whole";
}

TEST(Groot2Log, TheNextObserverStillSeesEveryTransitionAndError) {
  const BehaviorTreeFactory f = knownFactory();
  std::vector<std::string> seen;
  TransitionObserver text([&](double, const std::string& node, NodeStatus from, NodeStatus to) {
    seen.push_back(node + " " + toString(from) + " -> " + toString(to));
  });
  Groot2Log log(tempFile("aonav_groot2_chained.btlog"));
  Tree tree = f.createTree("Main", Blackboard::create(), log.observer(text));
  log.start(tree, f);
  tree.tickOnce();
  ASSERT_EQ(seen.size(), log.transitions());
  EXPECT_EQ(seen.front(), "dup IDLE -> FAILURE");
  EXPECT_EQ(seen.back(), "root IDLE -> RUNNING");
}

TEST(Groot2Log, AFileThatCannotBeWrittenIsAnErrorNamingIt) {
  const std::string missing = (std::filesystem::temp_directory_path() / "aonav_no_such_dir" / "e.btlog").string();
  std::filesystem::remove_all(std::filesystem::path(missing).parent_path());
  try {
    Groot2Log log(missing);
    ADD_FAILURE() << "created a file in a folder that does not exist";
  } catch (const TransitionLogError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full to make writes fail";
  const BehaviorTreeFactory f = knownFactory();
  Groot2Log full("/dev/full");
  Tree tree = f.createTree("Main", Blackboard::create(), full.observer());
  try {
    full.start(tree, f);
    ADD_FAILURE() << "wrote the header to a full disk";
  } catch (const TransitionLogError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
  }
}

TEST(Groot2Log, StatusesAreNumberedAsBehaviorTreeCpp) {
  EXPECT_EQ(groot2Status(NodeStatus::kIdle), 0);
  EXPECT_EQ(groot2Status(NodeStatus::kRunning), 1);
  EXPECT_EQ(groot2Status(NodeStatus::kSuccess), 2);
  EXPECT_EQ(groot2Status(NodeStatus::kFailure), 3);
}

}  // namespace
}  // namespace aonav::bt
