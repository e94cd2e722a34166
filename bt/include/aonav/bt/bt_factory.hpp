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
#include "aonav/bt/tree_nodes_model.hpp"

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

/// One problem of a tree document, and where it is.
struct TreeProblem {
  std::string file;  ///< the document (a file name)
  int line = 0;      ///< 0 when unknown (malformed XML reports its own line in `message`)
  std::string tree;  ///< the BehaviorTree ID
  std::string node;  ///< the node's instance name
  std::string id;    ///< the node's type ID
  std::string port;  ///< the port (or attribute) concerned, if any
  std::string message;  ///< what is wrong, naming the node and the port
  /// "FILE, line N, tree "T"" (the parts known).
  std::string where() const;
  /// where() + ": " + message.
  std::string describe() const;
};

/// A tree that failed to load: the first problem found. Its what() is TreeProblem::describe().
class TreeLoadError : public TreeError {
 public:
  explicit TreeLoadError(TreeProblem problem);
  const TreeProblem& problem() const { return problem_; }

 private:
  TreeProblem problem_;
};

/// A leaf of a foreign tree (the Nav2 dialect) that aonav does not implement.
struct UnimplementedNode {
  std::string id;
  std::string kind;          ///< "Action", "Condition" or "Action or Condition" (a bare element)
  std::vector<int> lines;    ///< every line it is used on
  std::string reason;        ///< "not registered", or why aonav's node of that ID does not fit
};

/// What BehaviorTreeFactory::checkTrees found.
struct TreeCheck {
  std::vector<TreeProblem> problems;  ///< by file and line
  std::vector<UnimplementedNode> unimplemented;  ///< by ID (only with TreeCheckOptions::dialect_leaves)
  bool valid() const { return problems.empty(); }
};

/// How checkTrees reads a document written for another runtime (Nav2).
struct TreeCheckOptions {
  /// Models of node types that are not registered but accepted and checked (Nav2's control and
  /// decorator nodes). Registered types win over these.
  std::vector<NodeModel> foreign;
  /// true: a leaf (no children, or an <Action>/<Condition> element) that is not registered, or
  /// whose ports do not fit the registered node of its ID, is listed in TreeCheck::unimplemented
  /// instead of being a problem.
  bool dialect_leaves = false;
};

/// How registerTreesFromText reads a document.
struct TreeReadOptions {
  /// true: a BehaviorTree.CPP v3 document (a `<root>` without BTCPP_format, or BTCPP_format="3",
  /// as Nav2 Humble and Iron ship their trees) is read with BehaviorTree.CPP's v3 to v4 rules
  /// (its convert_v3_to_v4.py): SequenceStar is SequenceWithMemory, RetryUntilSuccesful is
  /// RetryUntilSuccessful, SubTreePlus is SubTree (`__autoremap` is `_autoremap`), a v3 SubTree's
  /// `port="key"` is `port="{key}"` and its `__shared_blackboard="true"` is `_autoremap="true"`.
  /// The root and each rule applied give one warning. false: such a document is refused.
  bool accept_v3 = false;
};

class BehaviorTreeFactory {
 public:
  using Builder = std::function<std::unique_ptr<TreeNode>(NodeConfig)>;

  BehaviorTreeFactory();

  /// Registers a node type without a declaration: it accepts any attribute as a port and is not
  /// listed by models(). Prefer the overload with a NodeModel.
  template <typename T>
  void registerNodeType(const std::string& id) {
    registerBuilder(id, [](NodeConfig c) { return std::make_unique<T>(std::move(c)); });
  }
  /// Registers a node type with its declaration (kind, ports, children; see declareNode).
  template <typename T>
  void registerNodeType(NodeModel model) {
    const std::string id = model.id;
    registerNodeType<T>(id);
    declareNode(std::move(model));
  }
  void registerBuilder(const std::string& id, Builder builder);
  void registerSimpleAction(const std::string& id, std::function<NodeStatus(TreeNode&)> f);
  void registerSimpleCondition(const std::string& id, std::function<NodeStatus(TreeNode&)> f);
  bool hasNodeType(const std::string& id) const { return builders_.count(id) > 0; }
  /// Declares a node type (BehaviorTree.CPP's providedPorts() and manifest). Loading a node of a
  /// declared type fails, naming the file, line, node and port, for an attribute that is not one of
  /// its ports (nor ID or name), a required port left out, a literal that does not parse as the
  /// port's type, an output port that is not "{key}", or a wrong number of children; an input port
  /// left out gets its default. Types without a declaration accept any attribute. The built-in
  /// nodes declare theirs. Registering a new builder under an ID drops its declaration.
  void declareNode(NodeModel model);
  /// The declaration of `id`, or nullptr.
  const NodeModel* model(const std::string& id) const;
  /// The declarations of every registered type, by ID (what `aonav tree --models` writes).
  std::vector<NodeModel> models() const;

  /// Registers every BehaviorTree of a document; `source` names it in errors (a file name).
  /// Returns the warnings of reading it (a v3 document read as v4, see TreeReadOptions), each with
  /// its file and line; empty for a v4 document.
  /// @throws TreeError for malformed XML or a format other than 4 (or 3 with accept_v3);
  /// TreeLoadError, with the line, for two BehaviorTrees of one ID in the document.
  std::vector<TreeProblem> registerTreesFromText(const std::string& xml, const std::string& source,
                                                 const TreeReadOptions& options = {});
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

  /// Checks every registered BehaviorTree against the registered (and `options.foreign`) node
  /// declarations and reports every problem with its line, rather than stopping at the first as
  /// createTree does: unknown nodes and SubTrees, ports (unknown, missing, unparsable), children,
  /// and the checks node types make when they are built (a count below -1, an unknown provider).
  /// When there is none, the main tree is also instantiated (the node and depth bounds); when the
  /// only findings are unimplemented foreign leaves, which keep it from being built, its nodes are
  /// still counted and nested against the same bounds, as createTree counts them.
  TreeCheck checkTrees(const TreeCheckOptions& options = {}) const;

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

  // The problems of one element (not its children); `where` names it.
  void checkElement(const Element& element, const std::string& tree_id, const TreeCheckOptions* options,
                    std::vector<TreeProblem>& problems, std::map<std::string, UnimplementedNode>* unimplemented) const;
  TreeProblem problemAt(const Element& element, const std::string& tree_id) const;
  // The node, nesting and SubTree depth bounds of one more element (what build() checks first).
  // @throws TreeLoadError.
  void checkBounds(const Element& element, const std::string& tree_id, int depth, int nesting, size_t& built) const;
  // Walks a tree as build() would, SubTrees expanded, checking only checkBounds.
  void countLikeBuild(const Element& element, const std::string& tree_id, int depth, int nesting,
                      size_t& built) const;
  NodeConfig configOf(const Element& element, const std::string& id) const;

  std::map<std::string, Builder> builders_;
  std::map<std::string, NodeModel> models_;
  std::map<std::string, std::shared_ptr<Element>> trees_;
  std::map<std::string, std::string> sources_;  ///< the document each tree came from
  std::string main_tree_;
  TreeLimits limits_;
};

/// The longest error message written into a transition log line (bytes, then "...").
inline constexpr size_t kMaxLoggedErrorBytes = 1000;

/// A transition observer appending `[t]: Node PREV -> NEW` lines (t in seconds) to a file, and
/// `[t]: Node ERROR: message` for an exception caught at a node (TreeNode::executeTick), each
/// flushed. At most `max_bytes` are written by one observer (one tree): the line that would pass
/// the limit is replaced by one saying the log was truncated at `limit_name`, and nothing is
/// logged after it. @throws TreeError naming the file when it cannot be opened; a write that fails
/// (a full disk) throws TransitionLogError from the observer itself, i.e. out of the tick that
/// changed a status, and ends the run.
TransitionObserver fileTransitionLog(const std::string& filename, std::uint64_t max_bytes = UINT64_MAX,
                                     const std::string& limit_name = "the transition log limit");

}  // namespace aonav::bt
