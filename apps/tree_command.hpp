// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace aonav::apps {

struct TreeOptions {
  bool models = false;          ///< --models: write the <TreeNodesModel> of every registered node
  bool validate = false;        ///< --validate FILE: check a tree file against the registered nodes
  std::string file;             ///< the tree file of --validate (positional)
  std::string dialect = "aonav";  ///< --dialect: aonav | nav2 (accept Nav2's control and decorator nodes)
};

/// The BehaviorTree.CPP v4 document declaring every node `aonav run` registers (the built-in
/// and the navigation nodes), their ports with type, default and description: what Groot2 needs
/// to open config/trees/navigate.xml with every node known.
std::string treeNodesModelXml();

/// Checks the tree file against the registered nodes (and, in the nav2 dialect, Nav2's control and
/// decorator nodes): {"file", "dialect", "valid", "problems": [{"line", "tree", "node", "id",
/// "port", "message"}], "unimplemented": [{"id", "kind", "lines", "reason"}]}. A malformed
/// document is one problem. @throws InvalidArgument when the file cannot be read or the dialect is
/// unknown.
nlohmann::json validateTreeFile(const std::string& file, const std::string& dialect);

/// `aonav tree`: --models writes treeNodesModelXml() on stdout (exit 0); --validate prints
/// validateTreeFile's answer on stdout and exits 2 when the tree has a problem (0 otherwise: in
/// the nav2 dialect, nodes aonav does not implement are listed, not problems).
int runTreeCommand(const TreeOptions& options);

}  // namespace aonav::apps
