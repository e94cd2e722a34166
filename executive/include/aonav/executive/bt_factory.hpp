// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "aonav/executive/behavior_tree.hpp"

namespace aonav::executive::bt {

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

  /// Registers every BehaviorTree of a document; `source` names it in errors (a file name).
  /// @throws TreeError for malformed XML or a format other than 4.
  void registerTreesFromText(const std::string& xml, const std::string& source);
  void registerTreesFromFile(const std::string& filename);
  std::vector<std::string> registeredTrees() const;
  /// The main_tree_to_execute of the last document registered (or its first tree).
  const std::string& mainTree() const { return main_tree_; }

  /// Instantiates a tree. Every status change goes to `observer` (may be empty).
  /// @throws TreeError naming the tree and node for unknown node IDs or bad structure, or when the
  /// tree would hold more than kMaxTreeNodes nodes (SubTrees fanning out exponentially).
  Tree createTree(const std::string& tree_id, Blackboard::Ptr blackboard = Blackboard::create(),
                  TransitionObserver observer = {}) const;

  /// The most nodes one instantiated tree may hold.
  static constexpr size_t kMaxTreeNodes = 100000;

 private:
  struct Element;
  std::unique_ptr<TreeNode> build(const Element& element, const Blackboard::Ptr& blackboard, TransitionObserver* observer,
                                  std::chrono::steady_clock::time_point t0, const std::string& tree_id, int depth,
                                  size_t& built) const;

  std::map<std::string, Builder> builders_;
  std::map<std::string, std::shared_ptr<Element>> trees_;
  std::string main_tree_;
};

/// A transition observer writing `[t]: Node PREV -> NEW` lines (t in seconds) to a file, flushed.
TransitionObserver fileTransitionLog(const std::string& filename);

}  // namespace aonav::executive::bt
