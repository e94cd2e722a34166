// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/behavior_tree.hpp"

#include <new>
#include <thread>

namespace aonav::bt {

const char* toString(NodeStatus status) {
  switch (status) {
    case NodeStatus::kIdle: return "IDLE";
    case NodeStatus::kRunning: return "RUNNING";
    case NodeStatus::kSuccess: return "SUCCESS";
    case NodeStatus::kFailure: return "FAILURE";
  }
  return "INVALID";
}

const std::any* Blackboard::find(const std::string& key) const {
  const auto it = values_.find(key);
  if (it != values_.end()) return &it->second;
  const auto r = remapping_.find(key);
  if (r != remapping_.end() && parent_) return parent_->find(r->second);
  if (autoremap_ && parent_) return parent_->find(key);
  return nullptr;
}

Blackboard* Blackboard::resolve(const std::string& key, std::string& resolved) {
  if (values_.count(key)) {
    resolved = key;
    return this;
  }
  const auto r = remapping_.find(key);
  if (r != remapping_.end() && parent_) return parent_->resolve(r->second, resolved);
  if (autoremap_ && parent_) return parent_->resolve(key, resolved);
  resolved = key;
  return this;
}

TreeNode::TreeNode(NodeConfig config) : config_(std::move(config)) {
  if (!config_.blackboard) config_.blackboard = Blackboard::create();
}

NodeStatus TreeNode::executeTick() {
  if (TickBudget* budget = config_.budget; budget != nullptr && ++budget->used > budget->max_ticks) {
    budget->used = budget->max_ticks + 1;  // stays spent, without wrapping around
    throw TickLimitExceeded("more than " + std::to_string(budget->max_ticks) + " node ticks (" + budget->limit_name +
                            ") reached at node \"" + name() + "\" (" + id() + ")" +
                            (config_.where.empty() ? "" : " of " + config_.where) +
                            ": a loop that never ends, such as num_attempts or num_cycles -1, a huge "
                            "number_of_retries, or a RUNNING tree that never acts");
  }
  NodeStatus result = NodeStatus::kFailure;
  try {
    result = tick();
  } catch (const FatalTreeError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    result = failWith(e.what());
  } catch (...) {
    result = failWith("an exception that is not a std::exception");
  }
  setStatus(result);
  return result;
}

NodeStatus TreeNode::failWith(const std::string& what) {
  const std::string message = "node \"" + name() + "\" (" + id() + ")" +
                              (config_.where.empty() ? "" : " of " + config_.where) + ": " + what;
  // Children left RUNNING by the throw are stopped, as when the node fails by itself. A halt
  // that throws too is part of the same failure.
  try {
    resetChildren();
  } catch (const FatalTreeError&) {
    throw;
  } catch (const std::exception&) {
  }
  config_.blackboard->root().set<std::string>(kLastErrorKey, message);
  if (config_.observer != nullptr && *config_.observer) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - config_.t0).count();
    config_.observer->error(t, config_.name, message);
  }
  return NodeStatus::kFailure;
}

void TreeNode::setStatus(NodeStatus status) {
  if (status == status_) return;
  const NodeStatus before = status_;
  status_ = status;
  if (config_.observer != nullptr && *config_.observer) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - config_.t0).count();
    (*config_.observer)(t, config_.name, before, status);
  }
}

void TreeNode::haltNode() {
  if (status_ == NodeStatus::kRunning) halt();
  for (auto& child : children_) child->haltNode();
  setStatus(NodeStatus::kIdle);
}

void TreeNode::resetChildren() {
  for (auto& child : children_) child->haltNode();
}

void TreeNode::addChild(std::unique_ptr<TreeNode> child) { children_.push_back(std::move(child)); }

std::string TreeNode::portText(const std::string& port) const {
  const auto it = config_.ports.find(port);
  return it == config_.ports.end() ? std::string() : it->second;
}

void ConditionNode::addChild(std::unique_ptr<TreeNode>) {
  throw TreeError("condition \"" + name() + "\" (" + id() + ") cannot have children");
}
void SyncActionNode::addChild(std::unique_ptr<TreeNode>) {
  throw TreeError("action \"" + name() + "\" (" + id() + ") cannot have children");
}
void StatefulActionNode::addChild(std::unique_ptr<TreeNode>) {
  throw TreeError("action \"" + name() + "\" (" + id() + ") cannot have children");
}

NodeStatus StatefulActionNode::tick() {
  if (status() == NodeStatus::kIdle || status() == NodeStatus::kSuccess || status() == NodeStatus::kFailure) {
    return onStart();
  }
  return onRunning();
}

void StatefulActionNode::halt() { onHalted(); }

Tree::Tree(std::unique_ptr<TreeNode> root, Blackboard::Ptr blackboard, std::unique_ptr<TransitionObserver> observer,
           std::unique_ptr<TickBudget> budget)
    : observer_(std::move(observer)), budget_(std::move(budget)), root_(std::move(root)), blackboard_(std::move(blackboard)) {}

NodeStatus Tree::tickOnce() {
  if (budget_ && budget_->reset_each_tick) resetTickBudget();
  try {
    return root_->executeTick();
  } catch (const TickLimitExceeded& e) {
    if (!error_) error_ = e.what();
    root_->haltNode();
    return NodeStatus::kFailure;
  }
}

void Tree::resetTickBudget() {
  if (budget_) budget_->used = 0;
  error_.reset();
}

NodeStatus Tree::tickWhileRunning(std::chrono::milliseconds period) {
  NodeStatus status = tickOnce();
  while (status == NodeStatus::kRunning) {
    if (period.count() > 0) std::this_thread::sleep_for(period);
    status = tickOnce();
  }
  return status;
}

void Tree::haltTree() { root_->haltNode(); }

std::vector<const TreeNode*> Tree::nodes() const {
  std::vector<const TreeNode*> out;
  std::vector<const TreeNode*> stack{root_.get()};
  while (!stack.empty()) {
    const TreeNode* n = stack.back();
    stack.pop_back();
    out.push_back(n);
    for (auto it = n->children().rbegin(); it != n->children().rend(); ++it) stack.push_back(it->get());
  }
  return out;
}

}  // namespace aonav::bt
