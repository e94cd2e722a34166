// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/bt_factory.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

#include <tinyxml2.h>

#include "aonav/executive/bt_nodes.hpp"

namespace aonav::executive::bt {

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

BehaviorTreeFactory::BehaviorTreeFactory() {
  registerNodeType<Sequence>("Sequence");
  registerNodeType<ReactiveSequence>("ReactiveSequence");
  registerNodeType<Fallback>("Fallback");
  registerNodeType<ReactiveFallback>("ReactiveFallback");
  registerNodeType<PipelineSequence>("PipelineSequence");
  registerNodeType<RecoveryNode>("RecoveryNode");
  registerNodeType<RoundRobin>("RoundRobin");
  registerNodeType<Inverter>("Inverter");
  registerNodeType<ForceSuccess>("ForceSuccess");
  registerNodeType<ForceFailure>("ForceFailure");
  registerNodeType<KeepRunningUntilFailure>("KeepRunningUntilFailure");
  registerNodeType<RetryUntilSuccessful>("RetryUntilSuccessful");
  registerNodeType<Repeat>("Repeat");
  registerNodeType<Timeout>("Timeout");
  registerNodeType<RateController>("RateController");
  registerSimpleAction("AlwaysSuccess", [](TreeNode&) { return NodeStatus::kSuccess; });
  registerSimpleAction("AlwaysFailure", [](TreeNode&) { return NodeStatus::kFailure; });
}

void BehaviorTreeFactory::registerBuilder(const std::string& id, Builder builder) { builders_[id] = std::move(builder); }

void BehaviorTreeFactory::registerSimpleAction(const std::string& id, std::function<NodeStatus(TreeNode&)> f) {
  registerBuilder(id, simple(std::move(f), false));
}

void BehaviorTreeFactory::registerSimpleCondition(const std::string& id, std::function<NodeStatus(TreeNode&)> f) {
  registerBuilder(id, simple(std::move(f), true));
}

void BehaviorTreeFactory::registerTreesFromFile(const std::string& filename) {
  std::ifstream in(filename);
  if (!in) throw TreeError(filename + ": cannot open behaviour tree file");
  std::stringstream text;
  text << in.rdbuf();
  registerTreesFromText(text.str(), filename);
}

void BehaviorTreeFactory::registerTreesFromText(const std::string& xml, const std::string& source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw TreeError(source + ": malformed XML at line " + std::to_string(doc.ErrorLineNum()) + ": " + doc.ErrorStr());
  }
  const tinyxml2::XMLElement* root = doc.FirstChildElement("root");
  if (root == nullptr) throw TreeError(source + ": expected a <root> element");
  const char* format = root->Attribute("BTCPP_format");
  if (format == nullptr || std::string(format) != "4") {
    throw TreeError(source + ": <root BTCPP_format=\"4\"> required (got " + (format ? std::string("\"") + format + "\"" : "none") + ")");
  }
  std::function<Element(const tinyxml2::XMLElement*)> convert = [&](const tinyxml2::XMLElement* e) {
    Element out;
    out.tag = e->Name();
    out.line = e->GetLineNum();
    for (const tinyxml2::XMLAttribute* a = e->FirstAttribute(); a != nullptr; a = a->Next()) {
      out.attributes[a->Name()] = a->Value();
    }
    for (const tinyxml2::XMLElement* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      out.children.push_back(convert(c));
    }
    return out;
  };
  std::string first;
  for (const tinyxml2::XMLElement* t = root->FirstChildElement("BehaviorTree"); t != nullptr;
       t = t->NextSiblingElement("BehaviorTree")) {
    const char* id = t->Attribute("ID");
    if (id == nullptr) throw TreeError(source + ":" + std::to_string(t->GetLineNum()) + ": <BehaviorTree> without ID");
    const tinyxml2::XMLElement* body = t->FirstChildElement();
    if (body == nullptr || body->NextSiblingElement() != nullptr) {
      throw TreeError(source + ":" + std::to_string(t->GetLineNum()) + ": BehaviorTree \"" + id + "\" must have exactly one root node");
    }
    trees_[id] = std::make_shared<Element>(convert(body));
    if (first.empty()) first = id;
  }
  if (first.empty()) throw TreeError(source + ": no <BehaviorTree> in the document");
  const char* main = root->Attribute("main_tree_to_execute");
  main_tree_ = main != nullptr ? main : first;
}

std::vector<std::string> BehaviorTreeFactory::registeredTrees() const {
  std::vector<std::string> out;
  for (const auto& [id, tree] : trees_) out.push_back(id);
  return out;
}

std::unique_ptr<TreeNode> BehaviorTreeFactory::build(const Element& e, const Blackboard::Ptr& blackboard,
                                                     TransitionObserver* observer, std::chrono::steady_clock::time_point t0,
                                                     const std::string& tree_id, int depth, size_t& built) const {
  if (depth > 64) throw TreeError("tree \"" + tree_id + "\": SubTree nesting deeper than 64 (a cycle?)");
  if (++built > kMaxTreeNodes) {
    throw TreeError("tree \"" + tree_id + "\": more than " + std::to_string(kMaxTreeNodes) +
                    " nodes once SubTrees are expanded (SubTrees that use each other repeatedly?)");
  }
  const std::string where = "tree \"" + tree_id + "\", line " + std::to_string(e.line);
  std::string id = e.tag;
  if (id == "Action" || id == "Condition" || id == "Control" || id == "Decorator" || id == "SubTree") {
    const auto it = e.attributes.find("ID");
    if (it == e.attributes.end()) throw TreeError(where + ": <" + e.tag + "> without ID");
    if (id != "SubTree") id = it->second;
  }
  NodeConfig config;
  config.id = id;
  config.observer = observer;
  config.t0 = t0;
  const auto named = e.attributes.find("name");
  config.name = named != e.attributes.end() ? named->second : (e.tag == "SubTree" ? e.attributes.at("ID") : id);
  if (e.tag == "SubTree") {
    const std::string sub = e.attributes.at("ID");
    const auto tree = trees_.find(sub);
    if (tree == trees_.end()) throw TreeError(where + ": SubTree ID \"" + sub + "\" is not a registered BehaviorTree");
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
    config.blackboard = child;
    auto node = std::make_unique<SubTree>(std::move(config));
    node->addChild(build(*tree->second, child, observer, t0, sub, depth + 1, built));
    return node;
  }
  const auto builder = builders_.find(id);
  if (builder == builders_.end()) throw TreeError(where + ": unknown node type \"" + id + "\" (not registered)");
  for (const auto& [key, value] : e.attributes) {
    if (key != "ID" && key != "name") config.ports[key] = value;
  }
  config.blackboard = blackboard;
  std::unique_ptr<TreeNode> node = builder->second(std::move(config));
  for (const Element& c : e.children) {
    try {
      node->addChild(build(c, blackboard, observer, t0, tree_id, depth, built));
    } catch (const TreeError&) {
      throw;
    } catch (const InvalidArgument& ex) {
      throw TreeError(where + ": " + ex.what());
    }
  }
  return node;
}

Tree BehaviorTreeFactory::createTree(const std::string& tree_id, Blackboard::Ptr blackboard, TransitionObserver observer) const {
  const auto tree = trees_.find(tree_id);
  if (tree == trees_.end()) throw TreeError("no BehaviorTree \"" + tree_id + "\" registered");
  auto holder = std::make_unique<TransitionObserver>(std::move(observer));
  size_t built = 0;
  auto root = build(*tree->second, blackboard, holder.get(), std::chrono::steady_clock::now(), tree_id, 0, built);
  return Tree(std::move(root), std::move(blackboard), std::move(holder));
}

TransitionObserver fileTransitionLog(const std::string& filename) {
  auto out = std::make_shared<std::ofstream>(filename, std::ios::app);
  if (!*out) throw TreeError(filename + ": cannot write the transition log");
  return [out](double t, const std::string& node, NodeStatus from, NodeStatus to) {
    char stamp[32];
    std::snprintf(stamp, sizeof(stamp), "[%.3f]: ", t);
    *out << stamp << node << " " << toString(from) << " -> " << toString(to) << "\n";
    out->flush();
  };
}

}  // namespace aonav::executive::bt
