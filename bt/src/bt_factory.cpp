// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/bt_factory.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <tuple>
#include <algorithm>

#include <tinyxml2.h>

#include "aonav/common/fixed_limit_file.hpp"
#include "aonav/common/text.hpp"
#include "aonav/bt/bt_nodes.hpp"

namespace aonav::bt {

// A parsed XML element, kept so that trees can be instantiated many times.
struct BehaviorTreeFactory::Element {
  std::string tag;
  std::map<std::string, std::string> attributes;
  std::vector<Element> children;
  int line = 0;
};

namespace {

BehaviorTreeFactory::Builder simple(std::function<NodeStatus(TreeNode&)> f, bool condition) {
  return [f, condition](NodeConfig c) -> std::unique_ptr<TreeNode> {
    if (condition) return std::make_unique<SimpleCondition>(std::move(c), f);
    return std::make_unique<SimpleAction>(std::move(c), f);
  };
}

}  // namespace

std::string TreeProblem::where() const {
  std::string out = file;
  if (line > 0) out += (out.empty() ? "" : ", ") + std::string("line ") + std::to_string(line);
  if (!tree.empty()) out += (out.empty() ? "" : ", ") + std::string("tree \"") + tree + "\"";
  return out;
}

std::string TreeProblem::describe() const {
  const std::string at = where();
  return at.empty() ? message : at + ": " + message;
}

TreeLoadError::TreeLoadError(TreeProblem problem) : TreeError(problem.describe()), problem_(std::move(problem)) {}

namespace {

NodeModel makeModel(const std::string& id, NodeKind kind, std::vector<PortInfo> ports, std::string description) {
  NodeModel m;
  m.id = id;
  m.kind = kind;
  m.ports = std::move(ports);
  m.description = std::move(description);
  return m;
}

}  // namespace

BehaviorTreeFactory::BehaviorTreeFactory() {
  const PortInfo retries = inputPort("number_of_retries", "int", "1",
                                     "times the first child is retried after a successful recovery (-1: until the "
                                     "tree's tick budget ends the loop)");
  NodeModel recovery = makeModel("RecoveryNode", NodeKind::kControl, {retries},
                             "Nav2: when the first child fails, ticks the second (the recovery) and, if it succeeds, "
                             "retries the first");
  recovery.min_children = 2;
  recovery.max_children = 2;
  registerNodeType<Sequence>(makeModel("Sequence", NodeKind::kControl, {},
                                   "children in order; a RUNNING child is resumed; FAILURE fails the sequence"));
  registerNodeType<ReactiveSequence>(
      makeModel("ReactiveSequence", NodeKind::kControl, {}, "a Sequence that restarts from the first child every tick"));
  registerNodeType<Fallback>(
      makeModel("Fallback", NodeKind::kControl, {}, "the first child that does not fail wins; a RUNNING child is resumed"));
  registerNodeType<ReactiveFallback>(
      makeModel("ReactiveFallback", NodeKind::kControl, {}, "a Fallback that restarts from the first child every tick"));
  registerNodeType<PipelineSequence>(makeModel("PipelineSequence", NodeKind::kControl, {},
                                           "Nav2: re-ticks the children before the furthest one started; succeeds "
                                           "when the last succeeds"));
  registerNodeType<RecoveryNode>(recovery);
  registerNodeType<RoundRobin>(makeModel("RoundRobin", NodeKind::kControl, {},
                                     "Nav2: one child per tick in turn; a failing child passes to the next"));
  registerNodeType<Inverter>(makeModel("Inverter", NodeKind::kDecorator, {}, "SUCCESS and FAILURE swapped"));
  registerNodeType<ForceSuccess>(makeModel("ForceSuccess", NodeKind::kDecorator, {}, "a finished child is SUCCESS"));
  registerNodeType<ForceFailure>(makeModel("ForceFailure", NodeKind::kDecorator, {}, "a finished child is FAILURE"));
  registerNodeType<KeepRunningUntilFailure>(makeModel("KeepRunningUntilFailure", NodeKind::kDecorator, {},
                                                  "restarts a succeeding child (RUNNING) until it fails"));
  registerNodeType<RetryUntilSuccessful>(
      makeModel("RetryUntilSuccessful", NodeKind::kDecorator,
            {inputPort("num_attempts", "int", "1",
                       "attempts of the failing child (-1: until the tree's tick budget ends the loop)")},
            "retries a failing child"));
  registerNodeType<Repeat>(makeModel(
      "Repeat", NodeKind::kDecorator,
      {inputPort("num_cycles", "int", "1", "runs of the succeeding child (-1: until the tree's tick budget ends it)")},
      "repeats a succeeding child"));
  registerNodeType<Timeout>(makeModel("Timeout", NodeKind::kDecorator,
                                  {requiredInputPort("msec", "int", "the longest the child may run (ms, >= 0)")},
                                  "fails, halting the child, when it runs longer than msec"));
  registerNodeType<RateController>(
      makeModel("RateController", NodeKind::kDecorator,
            {inputPort("hz", "double", "10", "the highest rate the child is ticked at (Hz, > 0)")},
            "Nav2: ticks the child at most hz times a second, RUNNING between"));
  registerSimpleAction("AlwaysSuccess", [](TreeNode&) { return NodeStatus::kSuccess; });
  declareNode(makeModel("AlwaysSuccess", NodeKind::kAction, {}, "SUCCESS"));
  registerSimpleAction("AlwaysFailure", [](TreeNode&) { return NodeStatus::kFailure; });
  declareNode(makeModel("AlwaysFailure", NodeKind::kAction, {}, "FAILURE"));
}

void BehaviorTreeFactory::declareNode(NodeModel model) {
  const std::string id = model.id;
  models_[id] = std::move(model);
}

const NodeModel* BehaviorTreeFactory::model(const std::string& id) const {
  const auto it = models_.find(id);
  return it == models_.end() ? nullptr : &it->second;
}

std::vector<NodeModel> BehaviorTreeFactory::models() const {
  std::vector<NodeModel> out;
  for (const auto& [id, m] : models_) {
    if (builders_.count(id) > 0) out.push_back(m);
  }
  return out;
}

void BehaviorTreeFactory::registerBuilder(const std::string& id, Builder builder) {
  builders_[id] = std::move(builder);
  models_.erase(id);  // a new type under an old ID declares its own model, if any
}

void BehaviorTreeFactory::registerSimpleAction(const std::string& id, std::function<NodeStatus(TreeNode&)> f) {
  registerBuilder(id, simple(std::move(f), false));
}

void BehaviorTreeFactory::registerSimpleCondition(const std::string& id, std::function<NodeStatus(TreeNode&)> f) {
  registerBuilder(id, simple(std::move(f), true));
}

void BehaviorTreeFactory::registerTreesFromFile(const std::string& filename) {
  std::string text;
  try {
    text = readFixedLimitFile(filename, kMaxTreeFileBytes, "behaviour tree file");
  } catch (const InvalidArgument& e) {
    throw TreeError(e.what());  // the same message, as the tree errors' type
  }
  registerTreesFromText(text, filename);
}

void BehaviorTreeFactory::setLimits(TreeLimits limits) {
  if (limits.max_nodes == 0) throw TreeError(limits.max_nodes_name + " = 0: a tree needs at least one node");
  if (limits.ticks.max_ticks == 0) throw TreeError(limits.ticks.limit_name + " = 0: a tick needs at least one node tick");
  limits.ticks.used = 0;
  limits_ = std::move(limits);
}

namespace {

bool isTrue(const std::string& value) { return value == "true" || value == "1"; }

// The <root> of a parsed document. @throws TreeError for malformed XML or a missing <root>.
const tinyxml2::XMLElement* documentRoot(tinyxml2::XMLDocument& doc, const std::string& xml, const std::string& source) {
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw TreeError(source + ": malformed XML at line " + std::to_string(doc.ErrorLineNum()) + ": " + doc.ErrorStr());
  }
  const tinyxml2::XMLElement* root = doc.FirstChildElement("root");
  if (root == nullptr) throw TreeError(source + ": expected a <root> element");
  return root;
}

// Whether the document is read as BehaviorTree.CPP v3 (only with accept_v3: BTCPP_format "3" or
// none). @throws TreeError for a format that is neither that nor "4".
bool readsAsV3(const tinyxml2::XMLElement& root, const std::string& source, const TreeReadOptions& options) {
  const char* format = root.Attribute("BTCPP_format");
  const bool v3 = options.accept_v3 && (format == nullptr || std::string(format) == "3");
  if (!v3 && (format == nullptr || std::string(format) != "4")) {
    throw TreeError(source + ": <root BTCPP_format=\"4\"> required (got " + (format ? std::string("\"") + shortPrefix(format) + "\"" : "none") + ")");
  }
  return v3;
}

// What reading one document says as it goes: its warnings, each with the file, line and the
// BehaviorTree being read; the bounds on names; BehaviorTree.CPP's v3 to v4 rules
// (convert_v3_to_v4.py), one warning for each rule applied.
class TreeDocumentReader {
 public:
  TreeDocumentReader(std::string source, bool v3) : source_(std::move(source)), v3_(v3) {}

  bool v3() const { return v3_; }
  void setTree(const std::string& tree_id) { tree_id_ = tree_id; }
  std::vector<TreeProblem> takeWarnings() { return std::move(warnings_); }

  void warn(int line, const std::string& id, const std::string& message) {
    TreeProblem w;
    w.file = source_;
    w.line = line;
    w.tree = tree_id_;
    w.id = id;
    w.message = message;
    warnings_.push_back(std::move(w));
  }

  // Names (element tags, attribute names, IDs and instance names) are bounded, so that no error
  // message or log line quotes a hostile megabyte; port values are quoted by a short prefix.
  std::string bounded(const std::string& text, const char* what, int line) const {
    if (text.size() > BehaviorTreeFactory::kMaxNameBytes) {
      throw TreeError(source_ + ", line " + std::to_string(line) + ": " + what + " \"" + shortPrefix(text) +
                      "\" is longer than " + std::to_string(BehaviorTreeFactory::kMaxNameBytes) + " bytes");
    }
    return text;
  }

  // The v3 rules applied to one element (its tag and attributes, at `line`).
  void upgradeV3(std::string& tag, std::map<std::string, std::string>& attributes, int line) {
    renamed(tag, attributes, line, "Control", "SequenceStar", "SequenceWithMemory");
    renamed(tag, attributes, line, "Decorator", "RetryUntilSuccesful", "RetryUntilSuccessful");
    if (tag == "SubTreePlus") {
      tag = "SubTree";
      const auto autoremap = attributes.find("__autoremap");
      std::string also;
      if (autoremap != attributes.end()) {
        attributes["_autoremap"] = autoremap->second;
        attributes.erase(autoremap);
        also = ", its __autoremap as _autoremap";
      }
      warn(line, "SubTree", "SubTreePlus (BehaviorTree.CPP v3) is read as SubTree" + also);
      return;
    }
    if (tag == "SubTree") attributes = v4SubTreeAttributes(attributes, line);
  }

 private:
  void renamed(std::string& tag, std::map<std::string, std::string>& attributes, int line, const char* generic,
               const std::string& v3_name, const std::string& v4_name) {
    auto given = attributes.find("ID");
    std::string* name = tag == v3_name ? &tag
                        : tag == generic && given != attributes.end() && given->second == v3_name ? &given->second
                                                                                                   : nullptr;
    if (name == nullptr) return;
    *name = v4_name;
    warn(line, v4_name, v3_name + " (BehaviorTree.CPP v3) is read as " + v4_name + ", its v4 name");
  }

  // A v3 SubTree's attributes as v4 reads them: a port "key" is "{key}", __shared_blackboard is
  // _autoremap (or dropped).
  std::map<std::string, std::string> v4SubTreeAttributes(const std::map<std::string, std::string>& given, int line) {
    std::map<std::string, std::string> attributes;
    for (const auto& [key, value] : given) {
      if (key == "ID" || key == "name" || internal::isBlackboardRef(value) ||
          (key.rfind('_', 0) == 0 && key != "__shared_blackboard")) {
        attributes[key] = value;
      } else if (key == "__shared_blackboard") {
        if (isTrue(value)) attributes["_autoremap"] = "true";
        warn(line, "SubTree",
             "__shared_blackboard=\"" + shortPrefix(value) + "\" (BehaviorTree.CPP v3) is read as " +
                 (isTrue(value) ? "_autoremap=\"true\": v4 remaps the ports of the same name instead of sharing the "
                                  "whole blackboard, so behaviour may differ"
                                : std::string("a SubTree of its own blackboard (v4's default)")));
      } else {
        attributes[key] = "{" + value + "}";
        warn(line, "SubTree",
             "SubTree port " + key + "=\"" + shortPrefix(value) + "\": a v3 SubTree remaps a port to the blackboard key "
             "it names, read as " + key + "=\"{" + shortPrefix(value) + "}\"");
      }
    }
    return attributes;
  }

  const std::string source_;
  const bool v3_;
  std::string tree_id_;  // the BehaviorTree being read, for the warnings
  std::vector<TreeProblem> warnings_;
};

// Two trees of one ID: the second would silently replace the first (BehaviorTree.CPP refuses it).
// @throws TreeLoadError at the second; TreeError for an ID longer than kMaxNameBytes.
void refuseRepeatedTreeIds(const tinyxml2::XMLElement& root, const std::string& source,
                           const TreeDocumentReader& reader) {
  std::map<std::string, int> defined_at;
  for (const tinyxml2::XMLElement* t = root.FirstChildElement("BehaviorTree"); t != nullptr;
       t = t->NextSiblingElement("BehaviorTree")) {
    const char* id = t->Attribute("ID");
    if (id == nullptr) continue;  // refused when the trees are read
    const auto [first, inserted] = defined_at.emplace(reader.bounded(id, "BehaviorTree ID", t->GetLineNum()), t->GetLineNum());
    if (!inserted) {
      TreeProblem p;
      p.file = source;
      p.line = t->GetLineNum();
      p.tree = id;
      p.message = "a second BehaviorTree ID=\"" + std::string(id) + "\" (the first is at line " +
                  std::to_string(first->second) + "); every BehaviorTree of a document needs its own ID";
      throw TreeLoadError(std::move(p));
    }
  }
}

}  // namespace

std::vector<TreeProblem> BehaviorTreeFactory::registerTreesFromText(const std::string& xml, const std::string& source,
                                                                    const TreeReadOptions& options) {
  tinyxml2::XMLDocument doc;
  const tinyxml2::XMLElement* root = documentRoot(doc, xml, source);
  TreeDocumentReader reader(source, readsAsV3(*root, source, options));
  if (reader.v3()) {
    const char* format = root->Attribute("BTCPP_format");
    reader.warn(root->GetLineNum(), "",
                std::string(format == nullptr ? "<root> without BTCPP_format" : "<root BTCPP_format=\"3\">") +
                    ": a BehaviorTree.CPP v3 document (as Nav2 Humble and Iron ship their trees), read as v4 with "
                    "BehaviorTree.CPP's v3 to v4 rules");
  }
  std::function<Element(const tinyxml2::XMLElement*)> convert = [&](const tinyxml2::XMLElement* e) {
    Element out;
    out.line = e->GetLineNum();
    out.tag = reader.bounded(e->Name(), "element name", out.line);
    for (const tinyxml2::XMLAttribute* a = e->FirstAttribute(); a != nullptr; a = a->Next()) {
      const std::string name = reader.bounded(a->Name(), "attribute name", out.line);
      out.attributes[name] =
          name == "ID" || name == "name" ? reader.bounded(a->Value(), "node ID or name", out.line) : a->Value();
    }
    if (reader.v3()) reader.upgradeV3(out.tag, out.attributes, out.line);
    for (const tinyxml2::XMLElement* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      out.children.push_back(convert(c));
    }
    return out;
  };
  refuseRepeatedTreeIds(*root, source, reader);
  std::string first;
  for (const tinyxml2::XMLElement* t = root->FirstChildElement("BehaviorTree"); t != nullptr;
       t = t->NextSiblingElement("BehaviorTree")) {
    const char* id = t->Attribute("ID");
    if (id == nullptr) throw TreeError(source + ":" + std::to_string(t->GetLineNum()) + ": <BehaviorTree> without ID");
    reader.bounded(id, "BehaviorTree ID", t->GetLineNum());
    const tinyxml2::XMLElement* body = t->FirstChildElement();
    if (body == nullptr || body->NextSiblingElement() != nullptr) {
      throw TreeError(source + ":" + std::to_string(t->GetLineNum()) + ": BehaviorTree \"" + id + "\" must have exactly one root node");
    }
    reader.setTree(id);
    trees_[id] = std::make_shared<Element>(convert(body));
    sources_[id] = source;
    if (first.empty()) first = id;
  }
  if (first.empty()) throw TreeError(source + ": no <BehaviorTree> in the document");
  const char* main = root->Attribute("main_tree_to_execute");
  main_tree_ = main != nullptr ? main : first;
  return reader.takeWarnings();
}

std::vector<std::string> BehaviorTreeFactory::registeredTrees() const {
  std::vector<std::string> out;
  for (const auto& [id, tree] : trees_) out.push_back(id);
  return out;
}

namespace {

bool isGenericTag(const std::string& tag) {
  return tag == "Action" || tag == "Condition" || tag == "Control" || tag == "Decorator" || tag == "SubTree";
}

}  // namespace

TreeProblem BehaviorTreeFactory::problemAt(const Element& e, const std::string& tree_id) const {
  TreeProblem p;
  const auto source = sources_.find(tree_id);
  if (source != sources_.end()) p.file = source->second;
  p.line = e.line;
  p.tree = tree_id;
  std::string id = e.tag;
  const auto given = e.attributes.find("ID");
  if (isGenericTag(e.tag) && given != e.attributes.end()) id = given->second;
  p.id = id;
  const auto named = e.attributes.find("name");
  p.node = named != e.attributes.end() ? named->second : id;
  return p;
}

NodeConfig BehaviorTreeFactory::configOf(const Element& e, const std::string& id) const {
  NodeConfig config;
  config.id = id;
  const auto named = e.attributes.find("name");
  config.name = named != e.attributes.end() ? named->second : id;
  for (const auto& [key, value] : e.attributes) {
    if (key == "ID" || key == "name") continue;
    config.ports[key] = value;
  }
  // A port the tree leaves out gets its declared default: an input its value, an output its "{key}"
  // (BehaviorTree.CPP v4's OutputPort<T>("path", "{path}", ...)).
  if (const NodeModel* m = model(id)) applyPortDefaults(*m, config.ports);
  return config;
}

void BehaviorTreeFactory::checkElement(const Element& e, const std::string& tree_id, const TreeCheckOptions* options,
                                       std::vector<TreeProblem>& problems,
                                       std::map<std::string, UnimplementedNode>* unimplemented) const {
  const TreeProblem at = problemAt(e, tree_id);
  auto problem = [&](const std::string& port, const std::string& message) {
    TreeProblem p = at;
    p.port = port;
    p.message = message;
    problems.push_back(std::move(p));
  };
  const std::string node = "node \"" + shortPrefix(at.node) + "\" (" + shortPrefix(at.id) + ")";
  if (isGenericTag(e.tag) && e.attributes.count("ID") == 0) {
    problem("", "<" + e.tag + "> without ID");
    return;
  }
  if (e.tag == "SubTree") {
    if (trees_.count(at.id) == 0) {
      problem("", "SubTree ID \"" + shortPrefix(at.id) + "\" is not a registered BehaviorTree");
    }
    return;
  }
  const bool leaf = e.tag == "Action" || e.tag == "Condition" || (!isGenericTag(e.tag) && e.children.empty());
  const bool dialect = options != nullptr && options->dialect_leaves;
  auto unimplement = [&](const std::string& reason) {
    UnimplementedNode& u = (*unimplemented)[at.id];
    u.id = at.id;
    u.kind = e.tag == "Action" || e.tag == "Condition" ? e.tag : "Action or Condition";
    u.lines.push_back(e.line);
    if (u.reason.empty()) u.reason = reason;
  };
  const NodeModel* m = model(at.id);
  const bool registered = builders_.count(at.id) > 0;
  if (!registered) {
    m = nullptr;
    if (options != nullptr) {
      for (const NodeModel& foreign : options->foreign) {
        if (foreign.id == at.id) m = &foreign;
      }
    }
    if (m == nullptr) {
      if (dialect && leaf && unimplemented != nullptr) {
        unimplement("not implemented by aonav");
      } else {
        problem("", "unknown node type \"" + shortPrefix(at.id) + "\" (not registered)");
      }
      return;
    }
  }
  if (m == nullptr) return;  // registered without a declaration: any attribute is a port
  std::vector<TreeProblem> found;
  std::swap(found, problems);
  for (const auto& [key, value] : e.attributes) {
    if (key == "ID" || key == "name") continue;
    const PortInfo* port = m->port(key);
    if (port == nullptr) {
      problem(key, node + " has no port \"" + shortPrefix(key) + "\"; its ports: " + m->portNames() + " (and name)" +
                       (key.rfind('_', 0) == 0 ? "; BehaviorTree.CPP's _ attributes (scripts) are not supported" : ""));
      continue;
    }
    const bool reference = internal::isBlackboardRef(value);
    if (port->direction != PortDirection::kInput && !reference) {
      problem(key, node + " port " + key + " = \"" + shortPrefix(value) + "\": an output port takes a blackboard key {key}");
    } else if (!reference) {
      const std::string why = checkPortLiteral(*port, value);
      if (!why.empty()) problem(key, node + " port " + key + " = \"" + shortPrefix(value) + "\": " + why + " (" + port->type + ")");
    }
  }
  for (const PortInfo& port : m->ports) {
    if (port.required && e.attributes.count(port.name) == 0) {
      problem(port.name, node + " needs its port " + port.name + " (" + port.type + ": " + port.description + ")");
    }
  }
  const size_t children = e.children.size();
  if (children < m->minChildren() || children > m->maxChildren()) {
    auto count = [](size_t n) { return n == 1 ? std::string("one child") : std::to_string(n) + " children"; };
    const std::string wanted = m->maxChildren() == 0                  ? "no children"
                               : m->minChildren() == m->maxChildren() ? "exactly " + count(m->minChildren())
                                                                      : "at least " + count(m->minChildren());
    problem("", node + " has " + std::to_string(children) + (children == 1 ? " child" : " children") + "; a " +
                    toString(m->kind) + " takes " + wanted);
  }
  // In a foreign dialect, a leaf that aonav has under the same ID with other ports is a node of
  // that runtime aonav does not implement, not a typo.
  if (dialect && leaf && registered && unimplemented != nullptr && !problems.empty()) {
    unimplement("aonav's " + at.id + " is another node: " + problems.front().message);
    problems.clear();
  }
  found.insert(found.end(), problems.begin(), problems.end());
  std::swap(found, problems);
}

std::unique_ptr<TreeNode> BehaviorTreeFactory::build(const Element& e, const Blackboard::Ptr& blackboard,
                                                     TransitionObserver* observer, std::chrono::steady_clock::time_point t0,
                                                     TickBudget* budget, const std::string& tree_id, int depth,
                                                     int nesting, size_t& built) const {
  const TreeProblem at = problemAt(e, tree_id);
  auto fail = [&](const std::string& message) {
    TreeProblem p = at;
    p.message = message;
    return TreeLoadError(std::move(p));
  };
  checkBounds(e, tree_id, depth, nesting, built);
  std::vector<TreeProblem> problems;
  checkElement(e, tree_id, nullptr, problems, nullptr);
  if (!problems.empty()) throw TreeLoadError(problems.front());
  const std::string where = at.where();
  if (e.tag == "SubTree") {
    const std::string& sub = at.id;
    const auto tree = trees_.find(sub);
    Blackboard::Ptr child = Blackboard::create(blackboard);
    for (const auto& [key, value] : e.attributes) {
      if (key == "ID" || key == "name") continue;
      if (key == "_autoremap") {
        child->setAutoRemap(value == "true" || value == "1");
      } else if (internal::isBlackboardRef(value)) {
        child->remap(key, value.substr(1, value.size() - 2));
      } else {
        child->set<std::string>(key, value);
      }
    }
    NodeConfig config;
    config.id = "SubTree";
    config.name = at.node;
    config.observer = observer;
    config.t0 = t0;
    config.budget = budget;
    config.where = where;
    config.blackboard = child;
    auto node = std::make_unique<SubTree>(std::move(config));
    node->addChild(build(*tree->second, child, observer, t0, budget, sub, depth + 1, nesting + 1, built));
    return node;
  }
  const auto builder = builders_.find(at.id);
  NodeConfig config = configOf(e, at.id);
  config.observer = observer;
  config.t0 = t0;
  config.budget = budget;
  config.where = where;
  config.blackboard = blackboard;
  std::unique_ptr<TreeNode> node;
  try {
    // Nodes check their literal ports when they are built (a typo is a load-time error).
    node = builder->second(std::move(config));
  } catch (const InvalidArgument& ex) {
    throw fail(ex.what());
  }
  for (const Element& c : e.children) {
    std::unique_ptr<TreeNode> child = build(c, blackboard, observer, t0, budget, tree_id, depth, nesting + 1, built);
    try {
      node->addChild(std::move(child));
    } catch (const InvalidArgument& ex) {
      throw fail(ex.what());
    }
  }
  return node;
}

void BehaviorTreeFactory::checkBounds(const Element& e, const std::string& tree_id, int depth, int nesting,
                                      size_t& built) const {
  auto fail = [&](const std::string& message) {
    TreeProblem p = problemAt(e, tree_id);
    p.message = message;
    return TreeLoadError(std::move(p));
  };
  if (depth > 64) throw fail("SubTree nesting deeper than 64 (a cycle?)");
  if (nesting > kMaxTreeDepth) {
    throw fail("nodes nest deeper than " + std::to_string(kMaxTreeDepth) + " once SubTrees are expanded");
  }
  if (++built > limits_.max_nodes) {
    throw fail("more than " + std::to_string(limits_.max_nodes) + " nodes once SubTrees are expanded (" +
               limits_.max_nodes_name + "; SubTrees that use each other repeatedly?)");
  }
}

void BehaviorTreeFactory::countLikeBuild(const Element& e, const std::string& tree_id, int depth, int nesting,
                                         size_t& built) const {
  checkBounds(e, tree_id, depth, nesting, built);
  if (e.tag == "SubTree") {
    const std::string sub = problemAt(e, tree_id).id;
    const auto tree = trees_.find(sub);
    if (tree != trees_.end()) countLikeBuild(*tree->second, sub, depth + 1, nesting + 1, built);
    return;
  }
  for (const Element& c : e.children) countLikeBuild(c, tree_id, depth, nesting + 1, built);
}

TreeCheck BehaviorTreeFactory::checkTrees(const TreeCheckOptions& options) const {
  TreeCheck check;
  std::map<std::string, UnimplementedNode> unimplemented;
  for (const auto& [tree_id, root] : trees_) {
    std::vector<const Element*> stack{root.get()};
    while (!stack.empty()) {
      const Element& e = *stack.back();
      stack.pop_back();
      for (auto it = e.children.rbegin(); it != e.children.rend(); ++it) stack.push_back(&*it);
      const size_t before = check.problems.size();
      const size_t unimplemented_before = unimplemented.size();
      checkElement(e, tree_id, &options, check.problems, &unimplemented);
      if (check.problems.size() != before || unimplemented.size() != unimplemented_before || e.tag == "SubTree") continue;
      const TreeProblem at = problemAt(e, tree_id);
      const auto builder = builders_.find(at.id);
      if (builder == builders_.end()) continue;
      // What the node type checks itself when it is built (ranges, enumerations).
      try {
        NodeConfig config = configOf(e, at.id);
        config.where = at.where();
        builder->second(std::move(config));
      } catch (const InvalidArgument& ex) {
        TreeProblem p = at;
        p.message = ex.what();
        check.problems.push_back(std::move(p));
      }
    }
  }
  if (check.problems.empty() && !main_tree_.empty()) {
    try {
      const auto main = trees_.find(main_tree_);
      if (unimplemented.empty() || main == trees_.end()) {
        createTree(main_tree_);  // a missing main tree is a TreeError naming it
      } else {
        // Foreign leaves keep the tree from being built; its size still has the bounds of a run.
        size_t counted = 0;
        countLikeBuild(*main->second, main_tree_, 0, 0, counted);
      }
    } catch (const TreeLoadError& ex) {
      check.problems.push_back(ex.problem());
    } catch (const InvalidArgument& ex) {
      TreeProblem p;
      p.message = ex.what();
      check.problems.push_back(std::move(p));
    }
  }
  std::stable_sort(check.problems.begin(), check.problems.end(), [](const TreeProblem& a, const TreeProblem& b) {
    return std::tie(a.file, a.line) < std::tie(b.file, b.line);
  });
  for (auto& [id, u] : unimplemented) check.unimplemented.push_back(std::move(u));
  return check;
}

Tree BehaviorTreeFactory::createTree(const std::string& tree_id, Blackboard::Ptr blackboard, TransitionObserver observer) const {
  const auto tree = trees_.find(tree_id);
  if (tree == trees_.end()) throw TreeError("no BehaviorTree \"" + shortPrefix(tree_id) + "\" registered");
  auto holder = std::make_unique<TransitionObserver>(std::move(observer));
  auto budget = std::make_unique<TickBudget>(limits_.ticks);
  size_t built = 0;
  auto root = build(*tree->second, blackboard, holder.get(), std::chrono::steady_clock::now(), budget.get(), tree_id, 0,
                    0, built);
  return Tree(std::move(root), std::move(blackboard), std::move(holder), std::move(budget));
}

namespace {

// One observer's log file: what it wrote, and whether it stopped at the limit.
struct TransitionLogFile {
  std::FILE* file = nullptr;
  std::string name;
  std::uint64_t written = 0;
  bool truncated = false;
  TransitionLogFile() = default;
  TransitionLogFile(const TransitionLogFile&) = delete;
  TransitionLogFile& operator=(const TransitionLogFile&) = delete;
  ~TransitionLogFile() {
    if (file != nullptr) std::fclose(file);
  }
};

}  // namespace

TransitionObserver fileTransitionLog(const std::string& filename, std::uint64_t max_bytes, const std::string& limit_name) {
  auto log = std::make_shared<TransitionLogFile>();
  log->name = filename;
  log->file = std::fopen(filename.c_str(), "a");
  if (log->file == nullptr) throw TreeError(filename + ": cannot write the transition log: " + std::strerror(errno));
  auto write = [log, max_bytes, limit_name](double t, const std::string& text) {
    if (log->truncated) return;
    char stamp[32];
    std::snprintf(stamp, sizeof(stamp), "[%.3f]: ", t);
    std::string line = std::string(stamp) + text + "\n";
    if (log->written + line.size() > max_bytes) {
      line = std::string(stamp) + "transition log truncated: " + std::to_string(max_bytes) + " bytes reached (" +
             limit_name + "); later transitions of this tree are not logged\n";
      log->truncated = true;
    }
    errno = 0;
    const bool ok = std::fwrite(line.data(), 1, line.size(), log->file) == line.size() && std::fflush(log->file) == 0;
    if (!ok) {
      const int error = errno;
      log->truncated = true;  // nothing more is attempted; the error below ends the run
      throw TransitionLogError(log->name + ": cannot write the transition log: " +
                               (error != 0 ? std::strerror(error) : "write failed"));
    }
    log->written += line.size();
  };
  return TransitionObserver(
      [write](double t, const std::string& node, NodeStatus from, NodeStatus to) {
        write(t, node + " " + toString(from) + " -> " + toString(to));
      },
      // One line per error, its message bounded (a node may quote a hostile answer).
      [write](double t, const std::string& node, const std::string& message) {
        write(t, node + " ERROR: " + shortPrefix(message, kMaxLoggedErrorBytes));
      });
}

}  // namespace aonav::bt
