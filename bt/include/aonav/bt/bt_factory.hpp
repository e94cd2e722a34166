// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "aonav/bt/behavior_tree.hpp"

namespace aonav::bt {

/// Creates trees from BehaviorTree.CPP v4 XML:
/// `<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">...</BehaviorTree></root>`.
/// Nodes are elements named after their registered ID (`<Sequence>`, `<MyAction port="{key}"/>`) or
/// the generic `<Action ID="...">` / `<Condition ID="...">` / `<Control ID="...">` /
/// `<Decorator ID="...">`; `name` is the instance name; other attributes are ports.
/// `<SubTree ID="Other" port="{key}" _autoremap="true"/>` instantiates another BehaviorTree with its
/// own blackboard. The built-in nodes: Sequence, ReactiveSequence, Fallback, ReactiveFallback,
/// PipelineSequence, RecoveryNode, RoundRobin, Inverter, ForceSuccess, ForceFailure,
/// KeepRunningUntilFailure, RetryUntilSuccessful, Repeat, Timeout, RateController, AlwaysSuccess,
/// AlwaysFailure.
/// The bounds of the trees a factory builds (config keys executive.max_tree_nodes and
/// executive.max_ticks_per_step in aonav).
struct TreeLimits {
  size_t max_nodes = 100000;  ///< nodes of one instantiated tree, SubTrees expanded (>= 1)
  std::string max_nodes_name = "BehaviorTreeFactory's node limit";  ///< the setting, for errors
  TickBudget ticks;  ///< node ticks per tickOnce (or between resets), see TickBudget
};

class BehaviorTreeFactory {
 public:
  using Builder = std::function<std::unique_ptr<TreeNode>(NodeConfig)>;

  BehaviorTreeFactory();

  template <typename T>
  void registerNodeType(const std::string& id) {
    registerBuilder(id, [](NodeConfig c) { return std::make_unique<T>(std::move(c)); });
  }
  void registerBuilder(const std::string& id, Builder builder);
  void registerSimpleAction(const std::string& id, std::function<NodeStatus(TreeNode&)> f);
  void registerSimpleCondition(const std::string& id, std::function<NodeStatus(TreeNode&)> f);
  bool hasNodeType(const std::string& id) const { return builders_.count(id) > 0; }
  /// Declares the ports of a node type: an attribute of such a node that is not one of them (nor
  /// ID or name) is an error when the tree is built, naming it and the valid ports, so that a
  /// misspelt port is never silently ignored. Types without a declaration accept any attribute.
  /// The built-in nodes declare theirs.
  void declarePorts(const std::string& id, std::set<std::string> ports);

  /// Registers every BehaviorTree of a document; `source` names it in errors (a file name).
  /// @throws TreeError for malformed XML or a format other than 4.
  void registerTreesFromText(const std::string& xml, const std::string& source);
  /// Reads a document of at most kMaxTreeFileBytes. @throws TreeError naming the file.
  void registerTreesFromFile(const std::string& filename);
  /// The largest tree document read from a file: a fixed limit, since a limit cannot come from the
  /// file it limits (1 MiB; the shipped tree is 3 KB).
  static constexpr std::uint64_t kMaxTreeFileBytes = 1u << 20;
  /// The longest element name, attribute name, tree ID or node name accepted (bytes).
  static constexpr size_t kMaxNameBytes = 256;
  std::vector<std::string> registeredTrees() const;
  /// The main_tree_to_execute of the last document registered (or its first tree).
  const std::string& mainTree() const { return main_tree_; }

  /// Instantiates a tree. Every status change goes to `observer` (may be empty).
  /// @throws TreeError naming the file, line, tree and node for unknown node IDs, bad structure or
  /// bad literal ports, or when the tree would hold more than limits().max_nodes nodes (SubTrees
  /// fanning out exponentially) or nest deeper than kMaxTreeDepth.
  Tree createTree(const std::string& tree_id, Blackboard::Ptr blackboard = Blackboard::create(),
                  TransitionObserver observer = {}) const;

  /// The default of TreeLimits::max_nodes.
  static constexpr size_t kMaxTreeNodes = 100000;
  /// The deepest nesting of nodes, SubTrees expanded (building, ticking and halting recurse).
  static constexpr int kMaxTreeDepth = 1000;
  /// @throws TreeError when a bound is zero.
  void setLimits(TreeLimits limits);
  const TreeLimits& limits() const { return limits_; }

 private:
  struct Element;
  std::unique_ptr<TreeNode> build(const Element& element, const Blackboard::Ptr& blackboard, TransitionObserver* observer,
                                  std::chrono::steady_clock::time_point t0, TickBudget* budget,
                                  const std::string& tree_id, int depth, int nesting, size_t& built) const;

  std::map<std::string, Builder> builders_;
  std::map<std::string, std::set<std::string>> ports_;
  std::map<std::string, std::shared_ptr<Element>> trees_;
  std::map<std::string, std::string> sources_;  ///< the document each tree came from
  std::string main_tree_;
  TreeLimits limits_;
};

/// A transition observer appending `[t]: Node PREV -> NEW` lines (t in seconds) to a file, each
/// flushed. At most `max_bytes` are written by one observer (one tree): the line that would pass
/// the limit is replaced by one saying the log was truncated at `limit_name`, and nothing is
/// logged after it. @throws TreeError naming the file when it cannot be opened or a write fails
/// (a full disk), from the observer itself, i.e. out of the tick that changed a status.
TransitionObserver fileTransitionLog(const std::string& filename, std::uint64_t max_bytes = UINT64_MAX,
                                     const std::string& limit_name = "the transition log limit");

}  // namespace aonav::bt
