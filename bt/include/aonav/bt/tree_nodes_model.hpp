// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// What a node type declares about itself, as BehaviorTree.CPP's `providedPorts()` and the
/// `<TreeNodesModel>` section of its v4 XML (what Groot2 reads to know a tree's nodes): its kind,
/// its ports (direction, type, default, description) and how many children it takes.

#include <cstddef>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace aonav::bt {

/// The kinds of node of BehaviorTree.CPP v4 (the element names of `<TreeNodesModel>`).
enum class NodeKind { kAction, kCondition, kControl, kDecorator, kSubTree };
/// "Action", "Condition", "Control", "Decorator", "SubTree".
const char* toString(NodeKind kind);
/// The kind named by `text` (as toString), or nullopt.
std::optional<NodeKind> nodeKindFromString(const std::string& text);

enum class PortDirection { kInput, kOutput, kInOut };
/// "input_port", "output_port", "inout_port" (the element names of `<TreeNodesModel>`).
const char* toString(PortDirection direction);

/// One declared port. `type` is BehaviorTree.CPP's type name; literals of "bool" (true, false, 1,
/// 0), "int", "unsigned" and "double" are checked when a tree is loaded, "std::string" takes any
/// text, other types (a Nav2 message) are only checked for being "{key}" when they are outputs.
struct PortInfo {
  std::string name;
  PortDirection direction = PortDirection::kInput;
  std::string type = "std::string";
  /// Used when the tree does not give the port: an input's literal or "{key}", an output's
  /// "{key}" (BehaviorTree.CPP v4: `OutputPort<T>("path", "{path}", ...)`). See applyPortDefaults.
  std::optional<std::string> default_value;
  std::string description;
  bool required = false;  ///< a tree that does not give it fails to load
};

/// An input port with a default.
PortInfo inputPort(std::string name, std::string type, std::string default_value, std::string description);
/// An input port that every node of the type must give (no default).
PortInfo requiredInputPort(std::string name, std::string type, std::string description);
/// An input port without a default that may be left out.
PortInfo optionalInputPort(std::string name, std::string type, std::string description);
/// An output port: its value must be a blackboard key "{key}".
PortInfo outputPort(std::string name, std::string type, std::string description);
/// An output port written to `default_key` ("{key}") when the tree does not remap it.
/// @throws TreeError when `default_key` is not "{key}".
PortInfo outputPort(std::string name, std::string type, std::string default_key, std::string description);

/// What a node type declares (BehaviorTree.CPP's manifest).
struct NodeModel {
  std::string id;
  NodeKind kind = NodeKind::kAction;
  std::vector<PortInfo> ports;
  std::string description;
  /// Children it takes: by default none for Action and Condition, exactly one for Decorator and
  /// SubTree, at least one for Control.
  std::optional<std::size_t> min_children;
  std::optional<std::size_t> max_children;

  std::size_t minChildren() const;
  std::size_t maxChildren() const;
  /// The port named `name`, or nullptr.
  const PortInfo* port(const std::string& name) const;
  /// The port names, comma-separated ("none" when there are none).
  std::string portNames() const;
};

/// Gives every port of `model` that `ports` (a node's port values by name) lacks and that has a
/// default its default, inputs and outputs alike (BehaviorTree.CPP v4), so that a node whose tree
/// leaves out an output port with a default "{key}" writes that key.
void applyPortDefaults(const NodeModel& model, std::map<std::string, std::string>& ports);

/// Whether `value` (a literal, not "{key}") parses as the port's type: "" when it does, else why
/// not ("expected an integer", ...).
std::string checkPortLiteral(const PortInfo& port, const std::string& value);

/// A whole BehaviorTree.CPP v4 document `<root BTCPP_format="4"><TreeNodesModel>...` declaring
/// `models` in the order given, each port with its type, default and description (the element's
/// text), as Groot2 reads it.
std::string writeTreeNodesModel(const std::vector<NodeModel>& models);

/// The `<TreeNodesModel>` of a v4 document (a file of models, or a tree file that Groot2 saved
/// with its models). `source` names the document in errors.
/// @throws TreeError for malformed XML, no `<TreeNodesModel>`, an unknown kind or port element, or
/// a node or port without a name.
std::vector<NodeModel> readTreeNodesModel(const std::string& xml, const std::string& source);

}  // namespace aonav::bt
