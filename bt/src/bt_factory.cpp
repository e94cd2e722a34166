// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/bt_factory.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include <tinyxml2.h>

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
  for (const char* id : {"Sequence", "ReactiveSequence", "Fallback", "ReactiveFallback", "PipelineSequence", "RoundRobin",
                         "Inverter", "ForceSuccess", "ForceFailure", "KeepRunningUntilFailure", "AlwaysSuccess",
                         "AlwaysFailure"}) {
    declarePorts(id, {});
  }
  declarePorts("RecoveryNode", {"number_of_retries"});
  declarePorts("RetryUntilSuccessful", {"num_attempts"});
  declarePorts("Repeat", {"num_cycles"});
  declarePorts("Timeout", {"msec"});
  declarePorts("RateController", {"hz"});
}

void BehaviorTreeFactory::declarePorts(const std::string& id, std::set<std::string> ports) {
  ports_[id] = std::move(ports);
}

void BehaviorTreeFactory::registerBuilder(const std::string& id, Builder builder) {
  builders_[id] = std::move(builder);
  ports_.erase(id);  // a new type under an old ID declares its own ports, if any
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
    text = readTextFile(filename, kMaxTreeFileBytes,
                        "the behaviour tree file size limit (fixed: a limit cannot come from the file it limits)");
  } catch (const InvalidArgument& e) {
    throw TreeError(std::string("behaviour tree file: ") + e.what());
  }
  registerTreesFromText(text, filename);
}

void BehaviorTreeFactory::setLimits(TreeLimits limits) {
  if (limits.max_nodes == 0) throw TreeError(limits.max_nodes_name + " = 0: a tree needs at least one node");
  if (limits.ticks.max_ticks == 0) throw TreeError(limits.ticks.limit_name + " = 0: a tick needs at least one node tick");
  limits.ticks.used = 0;
  limits_ = std::move(limits);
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
  // Names (element tags, attribute names, IDs and instance names) are bounded, so that no error
  // message or log line quotes a hostile megabyte; port values are quoted by a short prefix.
  auto bounded = [&](const std::string& text, const char* what, int line) {
    if (text.size() > kMaxNameBytes) {
      throw TreeError(source + ", line " + std::to_string(line) + ": " + what + " \"" + shortPrefix(text) +
                      "\" is longer than " + std::to_string(kMaxNameBytes) + " bytes");
    }
    return text;
  };
  std::function<Element(const tinyxml2::XMLElement*)> convert = [&](const tinyxml2::XMLElement* e) {
    Element out;
    out.line = e->GetLineNum();
    out.tag = bounded(e->Name(), "element name", out.line);
    for (const tinyxml2::XMLAttribute* a = e->FirstAttribute(); a != nullptr; a = a->Next()) {
      const std::string name = bounded(a->Name(), "attribute name", out.line);
      out.attributes[name] = name == "ID" || name == "name" ? bounded(a->Value(), "node ID or name", out.line) : a->Value();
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
    bounded(id, "BehaviorTree ID", t->GetLineNum());
    const tinyxml2::XMLElement* body = t->FirstChildElement();
    if (body == nullptr || body->NextSiblingElement() != nullptr) {
      throw TreeError(source + ":" + std::to_string(t->GetLineNum()) + ": BehaviorTree \"" + id + "\" must have exactly one root node");
    }
    trees_[id] = std::make_shared<Element>(convert(body));
    sources_[id] = source;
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
                                                     TickBudget* budget, const std::string& tree_id, int depth,
                                                     int nesting, size_t& built) const {
  const auto source = sources_.find(tree_id);
  const std::string where = (source != sources_.end() ? source->second + ", " : std::string()) + "line " +
                            std::to_string(e.line) + ", tree \"" + tree_id + "\"";
  if (depth > 64) throw TreeError(where + ": SubTree nesting deeper than 64 (a cycle?)");
  if (nesting > kMaxTreeDepth) {
    throw TreeError(where + ": nodes nest deeper than " + std::to_string(kMaxTreeDepth) + " once SubTrees are expanded");
  }
  if (++built > limits_.max_nodes) {
    throw TreeError(where + ": more than " + std::to_string(limits_.max_nodes) + " nodes once SubTrees are expanded (" +
                    limits_.max_nodes_name + "; SubTrees that use each other repeatedly?)");
  }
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
  config.budget = budget;
  config.where = where;
  const auto named = e.attributes.find("name");
  config.name = named != e.attributes.end() ? named->second : (e.tag == "SubTree" ? e.attributes.at("ID") : id);
  if (e.tag == "SubTree") {
    const std::string sub = e.attributes.at("ID");
    const auto tree = trees_.find(sub);
    if (tree == trees_.end()) {
      throw TreeError(where + ": SubTree ID \"" + shortPrefix(sub) + "\" is not a registered BehaviorTree");
    }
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
    node->addChild(build(*tree->second, child, observer, t0, budget, sub, depth + 1, nesting + 1, built));
    return node;
  }
  const auto builder = builders_.find(id);
  if (builder == builders_.end()) {
    throw TreeError(where + ": unknown node type \"" + shortPrefix(id) + "\" (not registered)");
  }
  const auto declared = ports_.find(id);
  for (const auto& [key, value] : e.attributes) {
    if (key == "ID" || key == "name") continue;
    if (declared != ports_.end() && declared->second.count(key) == 0) {
      std::string valid;
      for (const std::string& port : declared->second) valid += (valid.empty() ? "" : ", ") + port;
      throw TreeError(where + ": node \"" + shortPrefix(config.name) + "\" (" + id + ") has no port \"" +
                      shortPrefix(key) + "\"; its ports: " + (valid.empty() ? "none" : valid) + " (and name)");
    }
    config.ports[key] = value;
  }
  config.blackboard = blackboard;
  std::unique_ptr<TreeNode> node;
  try {
    // Nodes check their literal ports when they are built (a typo is a load-time error).
    node = builder->second(std::move(config));
  } catch (const InvalidArgument& ex) {
    throw TreeError(where + ": " + ex.what());
  }
  for (const Element& c : e.children) {
    std::unique_ptr<TreeNode> child = build(c, blackboard, observer, t0, budget, tree_id, depth, nesting + 1, built);
    try {
      node->addChild(std::move(child));
    } catch (const InvalidArgument& ex) {
      throw TreeError(where + ": " + ex.what());
    }
  }
  return node;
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
  return [log, max_bytes, limit_name](double t, const std::string& node, NodeStatus from, NodeStatus to) {
    if (log->truncated) return;
    char stamp[32];
    std::snprintf(stamp, sizeof(stamp), "[%.3f]: ", t);
    std::string line = std::string(stamp) + node + " " + toString(from) + " -> " + toString(to) + "\n";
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
      throw TreeError(log->name + ": cannot write the transition log: " +
                      (error != 0 ? std::strerror(error) : "write failed"));
    }
    log->written += line.size();
  };
}

}  // namespace aonav::bt
