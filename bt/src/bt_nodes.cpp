// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/bt_nodes.hpp"

#include <cmath>

namespace aonav::bt {

namespace {
void haltFrom(std::vector<std::unique_ptr<TreeNode>>& children, size_t first) {
  for (size_t i = first; i < children.size(); ++i) children[i]->haltNode();
}

std::string portName(const TreeNode& node, const std::string& port) {
  return "node \"" + node.name() + "\" (" + node.id() + ") port " + port;
}

// A count port: a whole number >= 0, or -1 for "until the tree's tick budget ends the loop"
// (BehaviorTree.CPP's "forever", which a safety layer cannot allow inside one tick).
int countPort(const TreeNode& node, const std::string& port, int fallback) {
  const std::optional<int> value = node.getOptionalInput<int>(port);
  if (!value) return fallback;
  if (*value < -1) {
    throw TreeError(portName(node, port) + " = " + std::to_string(*value) +
                    ": expected a count >= 0, or -1 for until the tree's tick budget ends the loop");
  }
  return *value;
}

int nonNegativePort(const TreeNode& node, const std::string& port) {
  const int value = node.getInput<int>(port);
  if (value < 0) throw TreeError(portName(node, port) + " = " + std::to_string(value) + ": expected >= 0");
  return value;
}

double ratePort(const TreeNode& node, const std::string& port, double fallback) {
  const double value = node.getOptionalInput<double>(port).value_or(fallback);
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw TreeError(portName(node, port) + " = " + std::to_string(value) + ": expected a finite rate > 0 (Hz)");
  }
  return value;
}

// SUCCESS for FAILURE and back: the status a node with a `decisive` status ends with otherwise.
NodeStatus opposite(NodeStatus decisive) {
  return decisive == NodeStatus::kSuccess ? NodeStatus::kFailure : NodeStatus::kSuccess;
}

// Literal ports are checked when the tree is built; "{key}" ports when they are read.
bool literal(const NodeConfig& config, const std::string& port) {
  const auto it = config.ports.find(port);
  return it != config.ports.end() && !internal::isBlackboardRef(it->second);
}
}  // namespace

RecoveryNode::RecoveryNode(NodeConfig config) : TreeNode(std::move(config)) {
  if (literal(this->config(), "number_of_retries")) countPort(*this, "number_of_retries", 1);
}

CountedLoop::CountedLoop(NodeConfig config, const char* count_port, NodeStatus decisive)
    : Decorator(std::move(config)), count_port_(count_port), decisive_(decisive) {
  if (literal(this->config(), count_port_)) countPort(*this, count_port_, 1);
}

Timeout::Timeout(NodeConfig config) : Decorator(std::move(config)) {
  if (literal(this->config(), "msec")) nonNegativePort(*this, "msec");
}

RateController::RateController(NodeConfig config) : Decorator(std::move(config)) {
  if (literal(this->config(), "hz")) ratePort(*this, "hz", 10.0);
}

// A Sequence is a Fallback with SUCCESS and FAILURE swapped: `decisive` ends the node early with
// that status, running past every child gives `completed`.
static NodeStatus tickWithMemory(std::vector<std::unique_ptr<TreeNode>>& children, size_t& current, NodeStatus decisive,
                          NodeStatus completed) {
  while (current < children.size()) {
    const NodeStatus s = children[current]->executeTick();
    if (s == NodeStatus::kRunning) return s;
    if (s == decisive) {
      for (auto& c : children) c->haltNode();
      current = 0;
      return s;
    }
    ++current;
  }
  for (auto& c : children) c->haltNode();
  current = 0;
  return completed;
}

static NodeStatus tickReactively(std::vector<std::unique_ptr<TreeNode>>& children, NodeStatus decisive, NodeStatus completed) {
  for (size_t i = 0; i < children.size(); ++i) {
    const NodeStatus s = children[i]->executeTick();
    if (s == NodeStatus::kRunning) {
      haltFrom(children, i + 1);
      return s;
    }
    if (s == decisive) {
      for (auto& c : children) c->haltNode();
      return s;
    }
  }
  for (auto& c : children) c->haltNode();
  return completed;
}

template <NodeStatus kDecisive>
NodeStatus ChildrenWithMemory<kDecisive>::tick() {
  return tickWithMemory(children_, current_, kDecisive, opposite(kDecisive));
}

template <NodeStatus kDecisive>
NodeStatus ReactiveChildren<kDecisive>::tick() {
  return tickReactively(children_, kDecisive, opposite(kDecisive));
}

template class ChildrenWithMemory<NodeStatus::kFailure>;  // Sequence
template class ChildrenWithMemory<NodeStatus::kSuccess>;  // Fallback
template class ReactiveChildren<NodeStatus::kFailure>;    // ReactiveSequence
template class ReactiveChildren<NodeStatus::kSuccess>;    // ReactiveFallback

NodeStatus PipelineSequence::tick() {
  for (size_t i = 0; i < children_.size(); ++i) {
    const NodeStatus s = children_[i]->executeTick();
    if (s == NodeStatus::kFailure) {
      resetChildren();
      last_ = 0;
      return s;
    }
    if (s == NodeStatus::kRunning && i >= last_) {
      last_ = i;
      return s;
    }
  }
  resetChildren();
  last_ = 0;
  return NodeStatus::kSuccess;
}

NodeStatus RecoveryNode::tick() {
  if (children_.size() != 2) throw TreeError("RecoveryNode \"" + name() + "\" needs exactly 2 children");
  const int max_retries = countPort(*this, "number_of_retries", 1);
  const auto finish = [this](NodeStatus s) {
    resetChildren();
    retries_ = 0;
    return s;
  };
  for (;;) {
    const bool recovering = children_[1]->status() == NodeStatus::kRunning;
    if (!recovering) {
      const NodeStatus s = children_[0]->executeTick();
      if (s == NodeStatus::kRunning) return s;
      if (s == NodeStatus::kSuccess) return finish(s);
      if (max_retries >= 0 && retries_ >= max_retries) return finish(NodeStatus::kFailure);
      children_[0]->haltNode();
    }
    const NodeStatus r = children_[1]->executeTick();
    if (r == NodeStatus::kRunning) return r;
    if (r == NodeStatus::kFailure) return finish(r);
    children_[1]->haltNode();
    ++retries_;
  }
}

NodeStatus RoundRobin::tick() {
  if (children_.empty()) return NodeStatus::kFailure;
  while (failures_ < children_.size()) {
    const NodeStatus s = children_[current_]->executeTick();
    if (s == NodeStatus::kRunning) return s;
    children_[current_]->haltNode();
    current_ = (current_ + 1) % children_.size();
    if (s == NodeStatus::kSuccess) {
      failures_ = 0;
      return s;
    }
    ++failures_;
  }
  failures_ = 0;
  return NodeStatus::kFailure;
}

void Decorator::addChild(std::unique_ptr<TreeNode> child) {
  if (!children_.empty()) throw TreeError("decorator \"" + name() + "\" (" + id() + ") takes exactly one child");
  children_.push_back(std::move(child));
}

TreeNode& Decorator::child() {
  if (children_.empty()) throw TreeError("decorator \"" + name() + "\" (" + id() + ") has no child");
  return *children_.front();
}

template <NodeStatus kOnSuccess, NodeStatus kOnFailure>
NodeStatus FinishedChildAs<kOnSuccess, kOnFailure>::tick() {
  const NodeStatus s = child().executeTick();
  if (s == NodeStatus::kRunning) return s;
  child().haltNode();
  return s == NodeStatus::kSuccess ? kOnSuccess : kOnFailure;
}

template class FinishedChildAs<NodeStatus::kFailure, NodeStatus::kSuccess>;  // Inverter
template class FinishedChildAs<NodeStatus::kSuccess, NodeStatus::kSuccess>;  // ForceSuccess
template class FinishedChildAs<NodeStatus::kFailure, NodeStatus::kFailure>;  // ForceFailure

NodeStatus KeepRunningUntilFailure::tick() {
  const NodeStatus s = child().executeTick();
  if (s == NodeStatus::kFailure) {
    child().haltNode();
    return s;
  }
  if (s == NodeStatus::kSuccess) child().haltNode();
  return NodeStatus::kRunning;
}

NodeStatus CountedLoop::tick() {
  const int count = countPort(*this, count_port_, 1);
  while (count < 0 || done_ < count) {
    const NodeStatus s = child().executeTick();
    if (s == NodeStatus::kRunning) return s;
    child().haltNode();
    if (s == decisive_) {
      done_ = 0;
      return s;
    }
    ++done_;
  }
  done_ = 0;
  return opposite(decisive_);
}

NodeStatus Timeout::tick() {
  const int msec = nonNegativePort(*this, "msec");
  if (status() != NodeStatus::kRunning) started_ = std::chrono::steady_clock::now();
  if (std::chrono::steady_clock::now() - started_ > std::chrono::milliseconds(msec)) {
    child().haltNode();
    return NodeStatus::kFailure;
  }
  const NodeStatus s = child().executeTick();
  if (s != NodeStatus::kRunning) child().haltNode();
  return s;
}

NodeStatus RateController::tick() {
  const double hz = ratePort(*this, "hz", 10.0);
  const auto now = std::chrono::steady_clock::now();
  if (status() == NodeStatus::kIdle) first_ = true;
  const bool due = first_ || child().status() == NodeStatus::kRunning ||
                   now - last_ >= std::chrono::duration<double>(1.0 / hz);
  if (!due) return NodeStatus::kRunning;
  first_ = false;
  const NodeStatus s = child().executeTick();
  if (s == NodeStatus::kSuccess) {
    last_ = now;
    child().haltNode();
  }
  return s;
}

NodeStatus SubTree::tick() {
  const NodeStatus s = child().executeTick();
  if (s != NodeStatus::kRunning) child().haltNode();
  return s;
}

}  // namespace aonav::bt
