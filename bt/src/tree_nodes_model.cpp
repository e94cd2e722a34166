// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/tree_nodes_model.hpp"

#include <tinyxml2.h>

#include <optional>
#include <string>
#include <utility>

#include "aonav/bt/behavior_tree.hpp"
#include "aonav/common/text.hpp"

namespace aonav::bt {

const char* toString(NodeKind kind) {
  switch (kind) {
    case NodeKind::kAction: return "Action";
    case NodeKind::kCondition: return "Condition";
    case NodeKind::kControl: return "Control";
    case NodeKind::kDecorator: return "Decorator";
    case NodeKind::kSubTree: return "SubTree";
  }
  return "Action";
}

std::optional<NodeKind> nodeKindFromString(const std::string& text) {
  for (NodeKind kind : {NodeKind::kAction, NodeKind::kCondition, NodeKind::kControl, NodeKind::kDecorator,
                        NodeKind::kSubTree}) {
    if (text == toString(kind)) return kind;
  }
  return std::nullopt;
}

namespace {
// The element names of <TreeNodesModel>'s ports, both ways (writeTreeNodesModel, readTreeNodesModel).
constexpr std::pair<PortDirection, const char*> kPortElements[] = {
    {PortDirection::kInput, "input_port"}, {PortDirection::kOutput, "output_port"}, {PortDirection::kInOut, "inout_port"}};

std::optional<PortDirection> portDirectionFromElement(const std::string& element) {
  for (const auto& [direction, name] : kPortElements) {
    if (element == name) return direction;
  }
  return std::nullopt;
}
}  // namespace

const char* toString(PortDirection direction) {
  for (const auto& [d, name] : kPortElements) {
    if (d == direction) return name;
  }
  return "input_port";
}

PortInfo inputPort(std::string name, std::string type, std::string default_value, std::string description) {
  PortInfo port = optionalInputPort(std::move(name), std::move(type), std::move(description));
  port.default_value = std::move(default_value);
  return port;
}

PortInfo requiredInputPort(std::string name, std::string type, std::string description) {
  PortInfo port = optionalInputPort(std::move(name), std::move(type), std::move(description));
  port.required = true;
  return port;
}

PortInfo optionalInputPort(std::string name, std::string type, std::string description) {
  PortInfo port;
  port.name = std::move(name);
  port.type = std::move(type);
  port.description = std::move(description);
  return port;
}

PortInfo outputPort(std::string name, std::string type, std::string description) {
  PortInfo port = optionalInputPort(std::move(name), std::move(type), std::move(description));
  port.direction = PortDirection::kOutput;
  return port;
}

PortInfo outputPort(std::string name, std::string type, std::string default_key, std::string description) {
  if (!internal::isBlackboardRef(default_key)) {
    throw TreeError("output port " + name + ": default \"" + shortPrefix(default_key) + "\" is not a {key}");
  }
  PortInfo port = outputPort(std::move(name), std::move(type), std::move(description));
  port.default_value = std::move(default_key);
  return port;
}

void applyPortDefaults(const NodeModel& model, std::map<std::string, std::string>& ports) {
  for (const PortInfo& port : model.ports) {
    if (port.default_value && ports.count(port.name) == 0) ports[port.name] = *port.default_value;
  }
}

namespace {
// The children a node of `kind` takes unless its model says otherwise: {min, max}.
std::pair<std::size_t, std::size_t> defaultChildren(NodeKind kind) {
  switch (kind) {
    case NodeKind::kAction:
    case NodeKind::kCondition: return {0, 0};
    case NodeKind::kDecorator:
    case NodeKind::kSubTree: return {1, 1};
    case NodeKind::kControl: return {1, std::numeric_limits<std::size_t>::max()};
  }
  return {0, 0};
}
}  // namespace

std::size_t NodeModel::minChildren() const { return min_children.value_or(defaultChildren(kind).first); }

std::size_t NodeModel::maxChildren() const { return max_children.value_or(defaultChildren(kind).second); }

const PortInfo* NodeModel::port(const std::string& name) const {
  for (const PortInfo& p : ports) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

std::string NodeModel::portNames() const {
  std::string names;
  for (const PortInfo& p : ports) names += (names.empty() ? "" : ", ") + p.name;
  return names.empty() ? "none" : names;
}

std::string checkPortLiteral(const PortInfo& port, const std::string& value) {
  try {
    if (port.type == "bool") {
      internal::convert<bool>(value, port.name);
    } else if (port.type == "int") {
      internal::convert<int>(value, port.name);
    } else if (port.type == "unsigned") {
      // istream reads "-1" into an unsigned as a huge number: the sign is refused here.
      if (value.find('-') != std::string::npos) return "expected a whole number >= 0";
      internal::convert<unsigned>(value, port.name);
    } else if (port.type == "double") {
      internal::convert<double>(value, port.name);
    }
  } catch (const TreeError&) {
    if (port.type == "bool") return "expected true or false";
    if (port.type == "double") return "expected a number";
    if (port.type == "unsigned") return "expected a whole number >= 0";
    return "expected an integer (in the range of " + port.type + ")";
  }
  return "";
}

std::string writeTreeNodesModel(const std::vector<NodeModel>& models) {
  tinyxml2::XMLDocument doc;
  doc.InsertEndChild(doc.NewDeclaration());
  tinyxml2::XMLElement* root = doc.NewElement("root");
  root->SetAttribute("BTCPP_format", "4");
  doc.InsertEndChild(root);
  tinyxml2::XMLElement* section = doc.NewElement("TreeNodesModel");
  root->InsertEndChild(section);
  for (const NodeModel& model : models) {
    tinyxml2::XMLElement* node = doc.NewElement(toString(model.kind));
    node->SetAttribute("ID", model.id.c_str());
    if (!model.description.empty()) {
      // BehaviorTree.CPP v4 keeps a node's free-form metadata (here its description) in
      // <MetadataFields><Metadata key="value"/></MetadataFields>.
      tinyxml2::XMLElement* fields = doc.NewElement("MetadataFields");
      tinyxml2::XMLElement* field = doc.NewElement("Metadata");
      field->SetAttribute("description", model.description.c_str());
      fields->InsertEndChild(field);
      node->InsertEndChild(fields);
    }
    for (const PortInfo& port : model.ports) {
      tinyxml2::XMLElement* p = doc.NewElement(toString(port.direction));
      p->SetAttribute("name", port.name.c_str());
      p->SetAttribute("type", port.type.c_str());
      if (port.default_value) p->SetAttribute("default", port.default_value->c_str());
      if (!port.description.empty()) p->SetText(port.description.c_str());
      node->InsertEndChild(p);
    }
    section->InsertEndChild(node);
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  return printer.CStr();
}

std::vector<NodeModel> readTreeNodesModel(const std::string& xml, const std::string& source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw TreeError(source + ": malformed XML at line " + std::to_string(doc.ErrorLineNum()) + ": " + doc.ErrorStr());
  }
  const tinyxml2::XMLElement* root = doc.FirstChildElement("root");
  const tinyxml2::XMLElement* section = root != nullptr ? root->FirstChildElement("TreeNodesModel") : nullptr;
  if (section == nullptr) throw TreeError(source + ": expected <root><TreeNodesModel>");
  auto at = [&](const tinyxml2::XMLElement* e) { return source + ", line " + std::to_string(e->GetLineNum()); };
  std::vector<NodeModel> models;
  for (const tinyxml2::XMLElement* e = section->FirstChildElement(); e != nullptr; e = e->NextSiblingElement()) {
    const std::optional<NodeKind> kind = nodeKindFromString(e->Name());
    if (!kind) throw TreeError(at(e) + ": <" + shortPrefix(e->Name()) + "> is not a node kind of <TreeNodesModel>");
    const char* id = e->Attribute("ID");
    if (id == nullptr || *id == '\0') throw TreeError(at(e) + ": <" + std::string(e->Name()) + "> without ID");
    NodeModel model;
    model.id = id;
    model.kind = *kind;
    for (const tinyxml2::XMLElement* p = e->FirstChildElement(); p != nullptr; p = p->NextSiblingElement()) {
      const std::string tag = p->Name();
      if (tag == "MetadataFields") {
        for (const tinyxml2::XMLElement* m = p->FirstChildElement("Metadata"); m != nullptr;
             m = m->NextSiblingElement("Metadata")) {
          if (const char* description = m->Attribute("description")) model.description = description;
        }
        continue;
      }
      const std::optional<PortDirection> direction = portDirectionFromElement(tag);
      if (!direction) {
        throw TreeError(at(p) + ": <" + shortPrefix(tag) + "> in node model \"" + model.id + "\" is not a port");
      }
      PortInfo port;
      port.direction = *direction;
      const char* name = p->Attribute("name");
      if (name == nullptr || *name == '\0') throw TreeError(at(p) + ": a port of \"" + model.id + "\" without name");
      port.name = name;
      if (const char* type = p->Attribute("type")) port.type = type;
      if (const char* value = p->Attribute("default")) port.default_value = value;
      if (const char* text = p->GetText()) port.description = text;
      model.ports.push_back(std::move(port));
    }
    models.push_back(std::move(model));
  }
  return models;
}

}  // namespace aonav::bt
