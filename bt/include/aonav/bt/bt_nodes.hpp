// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>

#include "aonav/bt/behavior_tree.hpp"

namespace aonav::bt {

// ---- Control nodes (BehaviorTree.CPP v4 and Nav2 semantics) ----

/// Ticks the children in order and resumes a RUNNING child on the next tick. A child answering
/// `kDecisive` ends the node with that status (the children are halted); running past every child
/// gives the other one. Sequence and Fallback are this node with SUCCESS and FAILURE swapped.
template <NodeStatus kDecisive>
class ChildrenWithMemory : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
  void halt() override { current_ = 0; }
 private:
  size_t current_ = 0;
};

/// ChildrenWithMemory that restarts from the first child every tick; a child going RUNNING halts
/// the running children after it.
template <NodeStatus kDecisive>
class ReactiveChildren : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
};

/// Children in order; a RUNNING child is resumed on the next tick; FAILURE fails the sequence.
using Sequence = ChildrenWithMemory<NodeStatus::kFailure>;
/// Every tick restarts from the first child (conditions are re-checked); a child going RUNNING
/// halts the running children after it.
using ReactiveSequence = ReactiveChildren<NodeStatus::kFailure>;
/// The first child that does not fail wins; a RUNNING child is resumed on the next tick.
using Fallback = ChildrenWithMemory<NodeStatus::kSuccess>;
/// Fallback that restarts from the first child every tick.
using ReactiveFallback = ReactiveChildren<NodeStatus::kSuccess>;

/// Nav2: children before the furthest one started are re-ticked every tick (they stay RUNNING, e.g.
/// replanning); the sequence succeeds when the last child succeeds; any FAILURE fails it.
class PipelineSequence : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
  void halt() override { last_ = 0; }
 private:
  size_t last_ = 0;
};

/// Nav2: two children; when the first fails, the second (the recovery) runs and, if it succeeds, the
/// first is retried, up to `number_of_retries` times (port, default 1; -1 = until the tree's tick
/// budget ends the loop with FAILURE; below -1 is an error when the tree is built).
class RecoveryNode : public TreeNode {
 public:
  explicit RecoveryNode(NodeConfig config);
 protected:
  NodeStatus tick() override;
  void halt() override { retries_ = 0; }
 private:
  int retries_ = 0;
};

/// Nav2: one child per tick, in turn; a failing child passes to the next; all failing fails.
class RoundRobin : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
 private:
  size_t current_ = 0;
  size_t failures_ = 0;
};

// ---- Decorators (one child) ----

class Decorator : public TreeNode {
 public:
  using TreeNode::TreeNode;
  void addChild(std::unique_ptr<TreeNode> child) override;
 protected:
  TreeNode& child();
};

/// A finished child's SUCCESS becomes `kOnSuccess`, its FAILURE `kOnFailure`; RUNNING stays.
template <NodeStatus kOnSuccess, NodeStatus kOnFailure>
class FinishedChildAs : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

using Inverter = FinishedChildAs<NodeStatus::kFailure, NodeStatus::kSuccess>;
using ForceSuccess = FinishedChildAs<NodeStatus::kSuccess, NodeStatus::kSuccess>;
using ForceFailure = FinishedChildAs<NodeStatus::kFailure, NodeStatus::kFailure>;

/// Keeps the child going: SUCCESS becomes RUNNING (the child is restarted), FAILURE ends it.
class KeepRunningUntilFailure : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

/// Ticks the child again while it finishes with the status other than `decisive`, up to the count
/// in the port `count_port` (default 1; -1 and below: see RetryUntilSuccessful). The child
/// answering `decisive` ends the loop with it; the count spent gives the other status.
/// RetryUntilSuccessful and Repeat are this loop with SUCCESS and FAILURE swapped.
class CountedLoop : public Decorator {
 protected:
  CountedLoop(NodeConfig config, const char* count_port, NodeStatus decisive);
  NodeStatus tick() override;
  void halt() override { done_ = 0; }
 private:
  const char* count_port_;
  NodeStatus decisive_;
  int done_ = 0;
};

/// Retries a failing child up to `num_attempts` (port, default 1). -1 is BehaviorTree.CPP's
/// "forever": here it lasts until the tree's tick budget (TickBudget) ends the loop with FAILURE
/// and a named error; below -1 is an error when the tree is built.
class RetryUntilSuccessful : public CountedLoop {
 public:
  explicit RetryUntilSuccessful(NodeConfig config)
      : CountedLoop(std::move(config), "num_attempts", NodeStatus::kSuccess) {}
};

/// Repeats a succeeding child `num_cycles` times (port, default 1; -1 = until the tick budget, as
/// for RetryUntilSuccessful).
class Repeat : public CountedLoop {
 public:
  explicit Repeat(NodeConfig config) : CountedLoop(std::move(config), "num_cycles", NodeStatus::kFailure) {}
};

/// Fails (halting the child) when the child runs longer than `msec` (port, >= 0).
class Timeout : public Decorator {
 public:
  explicit Timeout(NodeConfig config);
 protected:
  NodeStatus tick() override;
 private:
  std::chrono::steady_clock::time_point started_;
};

/// Nav2: ticks the child at most `hz` (port, > 0, default 10) times a second; between, it reports
/// RUNNING.
class RateController : public Decorator {
 public:
  explicit RateController(NodeConfig config);
 protected:
  NodeStatus tick() override;
 private:
  std::chrono::steady_clock::time_point last_;
  bool first_ = true;
};

/// A referenced BehaviorTree with its own blackboard, remapped through its ports.
class SubTree : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

/// Leaves from lambdas (registerSimpleAction / registerSimpleCondition): `Leaf` is SyncActionNode
/// or ConditionNode.
template <typename Leaf>
class LambdaLeaf : public Leaf {
 public:
  LambdaLeaf(NodeConfig config, std::function<NodeStatus(TreeNode&)> f) : Leaf(std::move(config)), f_(std::move(f)) {}
 protected:
  NodeStatus tick() override { return f_(*this); }
 private:
  std::function<NodeStatus(TreeNode&)> f_;
};

using SimpleAction = LambdaLeaf<SyncActionNode>;
using SimpleCondition = LambdaLeaf<ConditionNode>;

}  // namespace aonav::bt
