// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>

#include "aonav/bt/behavior_tree.hpp"

namespace aonav::bt {

// ---- Control nodes (BehaviorTree.CPP v4 and Nav2 semantics) ----

/// Children in order; a RUNNING child is resumed on the next tick; FAILURE fails the sequence.
class Sequence : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
  void halt() override { current_ = 0; }
 private:
  size_t current_ = 0;
};

/// Every tick restarts from the first child (conditions are re-checked); a child going RUNNING
/// halts the running children after it.
class ReactiveSequence : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
};

/// The first child that does not fail wins; a RUNNING child is resumed on the next tick.
class Fallback : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
  void halt() override { current_ = 0; }
 private:
  size_t current_ = 0;
};

/// Fallback that restarts from the first child every tick.
class ReactiveFallback : public TreeNode {
 public:
  using TreeNode::TreeNode;
 protected:
  NodeStatus tick() override;
};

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

class Inverter : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

class ForceSuccess : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

class ForceFailure : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

/// Keeps the child going: SUCCESS becomes RUNNING (the child is restarted), FAILURE ends it.
class KeepRunningUntilFailure : public Decorator {
 public:
  using Decorator::Decorator;
 protected:
  NodeStatus tick() override;
};

/// Retries a failing child up to `num_attempts` (port, default 1). -1 is BehaviorTree.CPP's
/// "forever": here it lasts until the tree's tick budget (TickBudget) ends the loop with FAILURE
/// and a named error; below -1 is an error when the tree is built.
class RetryUntilSuccessful : public Decorator {
 public:
  explicit RetryUntilSuccessful(NodeConfig config);
 protected:
  NodeStatus tick() override;
  void halt() override { tries_ = 0; }
 private:
  int tries_ = 0;
};

/// Repeats a succeeding child `num_cycles` times (port, default 1; -1 = until the tick budget, as
/// for RetryUntilSuccessful).
class Repeat : public Decorator {
 public:
  explicit Repeat(NodeConfig config);
 protected:
  NodeStatus tick() override;
  void halt() override { done_ = 0; }
 private:
  int done_ = 0;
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

/// Leaves from lambdas (registerSimpleAction / registerSimpleCondition).
class SimpleAction : public SyncActionNode {
 public:
  SimpleAction(NodeConfig config, std::function<NodeStatus(TreeNode&)> f) : SyncActionNode(std::move(config)), f_(std::move(f)) {}
 protected:
  NodeStatus tick() override { return f_(*this); }
 private:
  std::function<NodeStatus(TreeNode&)> f_;
};

class SimpleCondition : public ConditionNode {
 public:
  SimpleCondition(NodeConfig config, std::function<NodeStatus(TreeNode&)> f) : ConditionNode(std::move(config)), f_(std::move(f)) {}
 protected:
  NodeStatus tick() override { return f_(*this); }
 private:
  std::function<NodeStatus(TreeNode&)> f_;
};

}  // namespace aonav::bt
