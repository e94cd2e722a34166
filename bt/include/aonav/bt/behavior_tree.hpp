// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// A small behaviour-tree engine that speaks BehaviorTree.CPP's v4 XML dialect (BehaviorTree.CPP
/// is not packaged in Debian). Statuses with halt propagation, the control nodes and decorators Nav2
/// users expect, sync and stateful async actions, conditions, a typed blackboard with `{key}` port
/// remapping, SubTree, and a transition log in the `[t]: Node PREV -> NEW` style.

#include <any>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <typeinfo>
#include <utility>
#include <vector>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::bt {

enum class NodeStatus { kIdle, kRunning, kSuccess, kFailure };
const char* toString(NodeStatus status);

/// Thrown for a bad tree: unknown node type, missing port, wrong blackboard type. Names the node.
class TreeError : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

/// An error that ends the tree's run instead of failing one node: it passes through the catch
/// boundary of TreeNode::executeTick. Only the engine's own guarantees throw it (the tick budget is
/// spent, the transition log cannot be written).
class FatalTreeError : public TreeError {
 public:
  using TreeError::TreeError;
};

/// Thrown inside a tick when the tree has spent its tick budget (see TickBudget); Tree::tickOnce
/// catches it, halts the tree and answers FAILURE with the message in Tree::error().
class TickLimitExceeded : public FatalTreeError {
 public:
  using FatalTreeError::FatalTreeError;
};

/// The transition log could not be written (a full disk): the run ends with the file named.
class TransitionLogError : public FatalTreeError {
 public:
  using FatalTreeError::FatalTreeError;
};

/// The root blackboard key holding the message of the last exception a node's tick threw (a
/// std::string: `node "name" (ID) of FILE, line N, tree "T": what`). See TreeNode::executeTick.
inline constexpr const char* kLastErrorKey = "last_error";

/// Bounds the node ticks (calls of TreeNode::executeTick) a tree may spend. A loop inside one tick
/// (Repeat or RetryUntilSuccessful with -1, a huge RecoveryNode number_of_retries) or a RUNNING
/// root that never does anything ends at `max_ticks` with FAILURE and an error naming `limit_name`.
struct TickBudget {
  std::uint64_t max_ticks = 1000000;  ///< node ticks allowed between resets (>= 1)
  std::string limit_name = "the tree's tick budget";  ///< the setting that sets max_ticks, for errors
  /// true: every Tree::tickOnce starts a fresh budget; false: only Tree::resetTickBudget does
  /// (the caller renews it when the tree makes progress, e.g. each step of the robot).
  bool reset_each_tick = true;
  std::uint64_t used = 0;
};

/// Typed key-value store shared by the nodes of a tree (and remapped into SubTrees).
class Blackboard {
 public:
  using Ptr = std::shared_ptr<Blackboard>;
  static Ptr create(Ptr parent = nullptr) { return std::make_shared<Blackboard>(std::move(parent)); }
  explicit Blackboard(Ptr parent = nullptr) : parent_(std::move(parent)) {}

  template <typename T>
  void set(const std::string& key, T value) {
    std::string resolved;
    Blackboard* owner = resolve(key, resolved);
    owner->values_[resolved] = std::any(std::move(value));
  }
  /// The value, or nullopt when the key is unset. @throws TreeError on a type mismatch.
  template <typename T>
  std::optional<T> get(const std::string& key) const {
    const std::any* v = find(key);
    if (v == nullptr) return std::nullopt;
    if (const T* typed = std::any_cast<T>(v)) return *typed;
    throw TreeError("blackboard key \"" + key + "\" holds " + v->type().name() + ", not " + typeid(T).name());
  }
  bool has(const std::string& key) const { return find(key) != nullptr; }
  /// The raw entry, or nullptr.
  const std::any* entry(const std::string& key) const { return find(key); }
  /// Reads and writes of `key` go to `parent_key` of the parent (a SubTree port).
  void remap(const std::string& key, const std::string& parent_key) { remapping_[key] = parent_key; }
  /// Keys that are neither local nor remapped fall through to the parent (`_autoremap`).
  void setAutoRemap(bool on) { autoremap_ = on; }
  void clear(const std::string& key) { values_.erase(key); }
  /// The outermost blackboard (the tree's, above every SubTree's).
  Blackboard& root() { return parent_ ? parent_->root() : *this; }

 private:
  const std::any* find(const std::string& key) const;
  Blackboard* resolve(const std::string& key, std::string& resolved);
  std::string local(const std::string& key) const { return key; }

  Ptr parent_;
  std::map<std::string, std::any> values_;
  std::map<std::string, std::string> remapping_;
  bool autoremap_ = false;
};

/// Observer of a tree's status changes and of the errors its nodes threw (the transition log).
/// Built from a callable `(double seconds, const std::string& node, NodeStatus from, NodeStatus to)`;
/// `on_error` is optional. Either may throw FatalTreeError to end the run (a log that cannot be
/// written); anything else they throw is caught at the node like a tick's exception.
struct TransitionObserver {
  using Transition = std::function<void(double seconds, const std::string& node, NodeStatus from, NodeStatus to)>;
  using Error = std::function<void(double seconds, const std::string& node, const std::string& message)>;

  TransitionObserver() = default;
  template <typename F, typename = std::enable_if_t<!std::is_same_v<std::decay_t<F>, TransitionObserver> &&
                                                    std::is_invocable_v<F&, double, const std::string&, NodeStatus,
                                                                        NodeStatus>>>
  TransitionObserver(F on_transition_f) : on_transition(std::move(on_transition_f)) {}  // NOLINT: implicit by design
  TransitionObserver(Transition on_transition_f, Error on_error_f)
      : on_transition(std::move(on_transition_f)), on_error(std::move(on_error_f)) {}

  explicit operator bool() const { return static_cast<bool>(on_transition) || static_cast<bool>(on_error); }
  void operator()(double seconds, const std::string& node, NodeStatus from, NodeStatus to) const {
    if (on_transition) on_transition(seconds, node, from, to);
  }
  void error(double seconds, const std::string& node, const std::string& message) const {
    if (on_error) on_error(seconds, node, message);
  }

  Transition on_transition;
  Error on_error;
};

/// What a node is built with: its instance name, port values (literal text or "{key}") and the
/// blackboard.
struct NodeConfig {
  std::string name;
  std::string id;
  std::map<std::string, std::string> ports;
  Blackboard::Ptr blackboard;
  TransitionObserver* observer = nullptr;
  std::chrono::steady_clock::time_point t0{};
  TickBudget* budget = nullptr;  ///< the tree's tick budget (none: unbounded)
  std::string where;             ///< the source file and line it was built from, for errors
};

class TreeNode {
 public:
  TreeNode(NodeConfig config);
  virtual ~TreeNode() = default;
  TreeNode(const TreeNode&) = delete;
  TreeNode& operator=(const TreeNode&) = delete;

  /// Ticks the node, recording the transition. The catch boundary: an exception thrown by tick()
  /// (or by the children it ticks and halts) makes this node FAILURE, with the message on the root
  /// blackboard under kLastErrorKey and given to the observer's `error` (the transition log), and
  /// the tree goes on. A FatalTreeError and std::bad_alloc pass through.
  /// @throws TickLimitExceeded when the tree's tick budget is spent.
  NodeStatus executeTick();
  /// Stops a running node (and its running children) and returns it to IDLE.
  void haltNode();
  NodeStatus status() const { return status_; }
  const std::string& name() const { return config_.name; }
  const std::string& id() const { return config_.id; }
  const NodeConfig& config() const { return config_; }

  /// Input port value: a literal converted to T, or the blackboard entry for "{key}".
  /// @throws TreeError naming the node and port when it is missing or not convertible, and the key
  /// when no node has written it.
  template <typename T>
  T getInput(const std::string& port) const;
  template <typename T>
  std::optional<T> getOptionalInput(const std::string& port) const;
  /// Writes an output port: the port's value must be "{key}" (given by the tree, or the port's
  /// declared default, see applyPortDefaults).
  template <typename T>
  void setOutput(const std::string& port, T value);

  virtual void addChild(std::unique_ptr<TreeNode> child);
  const std::vector<std::unique_ptr<TreeNode>>& children() const { return children_; }

 protected:
  virtual NodeStatus tick() = 0;
  virtual void halt() {}
  void setStatus(NodeStatus status);
  void resetChildren();
  std::vector<std::unique_ptr<TreeNode>> children_;

 private:
  std::string portText(const std::string& port) const;
  NodeStatus failWith(const std::string& what);
  NodeConfig config_;
  NodeStatus status_ = NodeStatus::kIdle;
};

namespace internal {
template <typename T>
std::string kindOf() {
  if constexpr (std::is_integral_v<T>) return "an integer in range";
  if constexpr (std::is_floating_point_v<T>) return "a number";
  return std::string("a ") + typeid(T).name();
}
// Whether `std::istream >> T&` exists: the types a literal port can be written in.
template <typename T, typename = void>
struct ReadsFromText : std::false_type {};
template <typename T>
struct ReadsFromText<T, std::void_t<decltype(std::declval<std::istream&>() >> std::declval<T&>())>> : std::true_type {};

template <typename T>
T convert(const std::string& text, const std::string& where) {
  if constexpr (std::is_same_v<T, std::string>) {
    return text;
  } else if constexpr (!ReadsFromText<T>::value) {
    // A port of data (a pointer, a struct) only travels on the blackboard.
    throw TreeError(where + " = \"" + shortPrefix(text) + "\": not " + kindOf<T>() + " (give a {key} written by another node)");
  } else if constexpr (std::is_same_v<T, bool>) {
    if (text == "true" || text == "1") return true;
    if (text == "false" || text == "0") return false;
    throw TreeError(where + " = \"" + shortPrefix(text) + "\": expected true or false");
  } else {
    std::istringstream in(text);
    T value{};
    std::string rest;
    if (!(in >> value) || (in >> rest)) throw TreeError(where + " = \"" + shortPrefix(text) + "\": not " + kindOf<T>());
    return value;
  }
}
inline bool isBlackboardRef(const std::string& text) {
  return text.size() > 2 && text.front() == '{' && text.back() == '}';
}
}  // namespace internal

template <typename T>
std::optional<T> TreeNode::getOptionalInput(const std::string& port) const {
  const auto it = config_.ports.find(port);
  if (it == config_.ports.end()) return std::nullopt;
  const std::string where = "node \"" + name() + "\" (" + id() + ") port " + port;
  if (internal::isBlackboardRef(it->second)) {
    const std::string key = it->second.substr(1, it->second.size() - 2);
    const std::any* value = config_.blackboard->entry(key);
    if (value == nullptr) return std::nullopt;
    if (const T* typed = std::any_cast<T>(value)) return *typed;
    // Literal SubTree ports are stored as text: convert them like literals.
    if (const std::string* text = std::any_cast<std::string>(value)) return internal::convert<T>(*text, where);
    throw TreeError(where + ": blackboard key \"" + key + "\" holds " + value->type().name() + ", not " +
                    typeid(T).name());
  }
  return internal::convert<T>(it->second, where);
}

template <typename T>
T TreeNode::getInput(const std::string& port) const {
  auto value = getOptionalInput<T>(port);
  if (value) return *value;
  const std::string given = portText(port);
  if (!internal::isBlackboardRef(given)) {
    throw TreeError("node \"" + name() + "\" (" + id() + "): input port " + port + " is missing or unset");
  }
  throw TreeError("node \"" + name() + "\" (" + id() + "): input port " + port + " = \"" + given +
                  "\": blackboard key \"" + given.substr(1, given.size() - 2) + "\" is unset (no node wrote it)");
}

template <typename T>
void TreeNode::setOutput(const std::string& port, T value) {
  const auto it = config_.ports.find(port);
  if (it == config_.ports.end() || !internal::isBlackboardRef(it->second)) {
    throw TreeError("node \"" + name() + "\" (" + id() + "): output port " + port + " must be remapped to {key}");
  }
  config_.blackboard->set<T>(it->second.substr(1, it->second.size() - 2), std::move(value));
}

/// A leaf answering SUCCESS or FAILURE at once.
class ConditionNode : public TreeNode {
 public:
  using TreeNode::TreeNode;
  void addChild(std::unique_ptr<TreeNode>) override;
};

/// An action finishing within one tick (never RUNNING).
class SyncActionNode : public TreeNode {
 public:
  using TreeNode::TreeNode;
  void addChild(std::unique_ptr<TreeNode>) override;
};

/// An action that runs over several ticks: onStart, then onRunning each tick, onHalted on halt.
class StatefulActionNode : public TreeNode {
 public:
  using TreeNode::TreeNode;
  void addChild(std::unique_ptr<TreeNode>) override;
  virtual NodeStatus onStart() = 0;
  virtual NodeStatus onRunning() = 0;
  virtual void onHalted() {}

 protected:
  NodeStatus tick() final;
  void halt() final;
};

/// A built tree: owns the nodes, the root blackboard and the tick budget.
class Tree {
 public:
  Tree(std::unique_ptr<TreeNode> root, Blackboard::Ptr blackboard, std::unique_ptr<TransitionObserver> observer,
       std::unique_ptr<TickBudget> budget = nullptr);
  /// Ticks the root once. When the tick budget is spent the tree is halted, error() says where
  /// and which limit, and the answer is FAILURE (again on every later tick until the budget is
  /// reset).
  NodeStatus tickOnce();
  /// Ticks until the root is not RUNNING, sleeping `period` between ticks.
  NodeStatus tickWhileRunning(std::chrono::milliseconds period = std::chrono::milliseconds(0));
  void haltTree();
  /// Renews the tick budget (and clears error()).
  void resetTickBudget();
  /// Why the last tick failed when the tick budget ran out; nullopt otherwise.
  const std::optional<std::string>& error() const { return error_; }
  TreeNode& root() { return *root_; }
  Blackboard& blackboard() { return *blackboard_; }
  /// Every node, depth first (for tests and tools).
  std::vector<const TreeNode*> nodes() const;

 private:
  std::unique_ptr<TransitionObserver> observer_;
  std::unique_ptr<TickBudget> budget_;
  std::unique_ptr<TreeNode> root_;
  Blackboard::Ptr blackboard_;
  std::optional<std::string> error_;
};

}  // namespace aonav::bt
