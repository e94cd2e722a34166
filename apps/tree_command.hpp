// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "propose_command.hpp"

namespace aonav::apps {

struct TreeOptions {
  bool models = false;          ///< --models: write the <TreeNodesModel> of every registered node
  bool validate = false;        ///< --validate FILE: check a tree file against the registered nodes
  std::string file;             ///< the tree file of --validate (positional)
  std::string dialect = "aonav";  ///< --dialect: aonav | nav2 (accept Nav2's control and decorator nodes)
  ConfigOptions config;           ///< --config, --set: executive.max_tree_nodes bounds the tree as `run` does
};

/// The BehaviorTree.CPP v4 document declaring every node `aonav run` registers (the built-in
/// and the navigation nodes), their ports with type, default and description: what Groot2 needs
/// to open config/trees/navigate.xml with every node known.
std::string treeNodesModelXml();

/// Checks the tree file against the registered nodes (and, in the nav2 dialect, Nav2's control and
/// decorator nodes) and against `max_tree_nodes` (nodes once SubTrees are expanded, the bound
/// `run` takes from executive.max_tree_nodes): {"file", "dialect", "valid", "warnings",
/// "problems": [{"line", "tree", "node", "id", "port", "message"}], "unimplemented": [{"id",
/// "kind", "lines", "reason"}]}. In the nav2 dialect a BehaviorTree.CPP v3 document (Nav2 Humble's
/// and Iron's trees) is read with BT.CPP's v3 to v4 rules, each rule applied and the v3 root one
/// entry of "warnings" (same fields as a problem); otherwise "warnings" is empty. A malformed
/// document, or two BehaviorTrees of one ID, is one problem. @throws InvalidArgument when the file
/// cannot be read or the dialect is unknown.
nlohmann::json validateTreeFile(const std::string& file, const std::string& dialect, size_t max_tree_nodes);

/// `aonav tree`: --models writes treeNodesModelXml() on stdout (exit 0); --validate prints
/// validateTreeFile's answer on stdout and exits 2 when the tree has a problem (0 otherwise: in
/// the nav2 dialect, nodes aonav does not implement are listed, not problems).
int runTreeCommand(const TreeOptions& options);

}  // namespace aonav::apps
