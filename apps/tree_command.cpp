// SPDX-License-Identifier: Apache-2.0
#include "tree_command.hpp"

#include <iostream>

#include "aonav/bt/bt_factory.hpp"
#include "aonav/bt/nav2_dialect.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/navigation.hpp"
#include "json_output.hpp"

namespace aonav::apps {

namespace {

bt::BehaviorTreeFactory registeredNodes() {
  bt::BehaviorTreeFactory factory;
  executive::registerNavigationNodes(factory);
  return factory;
}

nlohmann::json toJson(const bt::TreeProblem& p);

nlohmann::json toJson(const std::vector<bt::TreeProblem>& problems) {
  nlohmann::json out = nlohmann::json::array();
  for (const bt::TreeProblem& p : problems) out.push_back(toJson(p));
  return out;
}

nlohmann::json orNull(const std::string& text) { return text.empty() ? nlohmann::json() : nlohmann::json(text); }

nlohmann::json toJson(const bt::TreeProblem& p) {
  return {{"line", p.line > 0 ? nlohmann::json(p.line) : nlohmann::json()},
          {"tree", orNull(p.tree)},
          {"node", orNull(p.node)},
          {"id", orNull(p.id)},
          {"port", orNull(p.port)},
          {"message", p.describe()}};
}

}  // namespace

std::string treeNodesModelXml() { return bt::writeTreeNodesModel(registeredNodes().models()); }

nlohmann::json validateTreeFile(const std::string& file, const std::string& dialect, size_t max_tree_nodes) {
  if (dialect != "aonav" && dialect != "nav2") {
    throw InvalidArgument("--dialect = \"" + shortPrefix(dialect) + "\": expected aonav or nav2");
  }
  const std::string xml = readTextFile(file, bt::BehaviorTreeFactory::kMaxTreeFileBytes,
                                       "the behaviour tree file size limit (fixed)");
  nlohmann::json answer{{"file", file}, {"dialect", dialect}};
  bt::BehaviorTreeFactory factory = registeredNodes();
  bt::TreeLimits limits;  // the node bound of `run` (executive's navigationFactory); ticks do not apply here
  limits.max_nodes = max_tree_nodes;
  limits.max_nodes_name = "executive.max_tree_nodes";
  factory.setLimits(limits);
  bt::TreeCheck check;
  std::vector<bt::TreeProblem> warnings;
  try {
    bt::TreeReadOptions read;
    read.accept_v3 = dialect == "nav2";  // Nav2 Humble and Iron ship BehaviorTree.CPP v3 trees
    warnings = factory.registerTreesFromText(xml, file, read);
    bt::TreeCheckOptions options;
    if (dialect == "nav2") {
      options.foreign = bt::nav2ControlAndDecoratorModels();
      options.dialect_leaves = true;
    }
    check = factory.checkTrees(options);
  } catch (const bt::TreeLoadError& e) {  // the document, at a line: two BehaviorTrees of one ID
    check.problems.push_back(e.problem());
  } catch (const bt::TreeError& e) {  // the document itself: malformed XML, no <root BTCPP_format="4">
    bt::TreeProblem p;
    p.message = e.what();
    check.problems.push_back(std::move(p));
  }
  answer["valid"] = check.valid();
  answer["trees"] = factory.registeredTrees();
  answer["warnings"] = toJson(warnings);
  answer["problems"] = toJson(check.problems);
  answer["unimplemented"] = nlohmann::json::array();
  for (const bt::UnimplementedNode& u : check.unimplemented) {
    answer["unimplemented"].push_back({{"id", u.id}, {"kind", u.kind}, {"lines", u.lines}, {"reason", u.reason}});
  }
  return answer;
}

int runTreeCommand(const TreeOptions& options) {
  if (options.models == options.validate) throw InvalidArgument("give either --models or --validate FILE");
  if (options.models) {
    if (options.dialect != "aonav") throw InvalidArgument("--dialect applies to --validate only");
    if (!options.config.file.empty() || !options.config.sets.empty()) {
      throw InvalidArgument("--config and --set apply to --validate only");
    }
    if (!options.file.empty()) throw InvalidArgument("--models takes no FILE (got \"" + shortPrefix(options.file) + "\")");
    std::cout << treeNodesModelXml();
    return 0;
  }
  if (options.file.empty()) throw InvalidArgument("--validate needs the tree FILE");
  const executive::AonavConfig config = executive::loadConfig(options.config.file, options.config.sets);
  const nlohmann::json answer = validateTreeFile(options.file, options.dialect, config.max_tree_nodes);
  std::cout << dumpAnswer(answer) << "\n";
  for (const auto& w : answer["warnings"]) std::cerr << "aonav tree: warning: " << w["message"].get<std::string>() << "\n";
  if (answer["valid"].get<bool>()) {
    std::cerr << "aonav tree: " << options.file << ": valid (" << answer["unimplemented"].size()
              << " node types not implemented by aonav, " << answer["warnings"].size() << " warning(s))\n";
    return 0;
  }
  std::cerr << "aonav tree: error: " << options.file << ": " << answer["problems"].size()
            << " problem(s); the first: " << answer["problems"][0]["message"].get<std::string>() << "\n";
  return 2;
}

}  // namespace aonav::apps
