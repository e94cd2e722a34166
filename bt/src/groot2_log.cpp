// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/groot2_log.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <vector>

#include "aonav/bt/bt_nodes.hpp"
#include "aonav/common/demand.hpp"

namespace aonav::bt {

std::uint8_t groot2Status(NodeStatus status) {
  switch (status) {
    case NodeStatus::kIdle: return 0;
    case NodeStatus::kRunning: return 1;
    case NodeStatus::kSuccess: return 2;
    case NodeStatus::kFailure: return 3;
  }
  AONAV_DEMAND(false, "a NodeStatus without a BehaviorTree.CPP number");
}

namespace {

// The BehaviorTree a node was built from: its `where` ("FILE, line N, tree "ID"") ends with the
// tree's ID. The longest registered ID that fits wins (IDs are arbitrary text).
std::string treeIdOf(const TreeNode& node, const std::vector<std::string>& ids, const std::string& otherwise) {
  const std::string& where = node.config().where;
  std::string best;
  bool found = false;
  for (const std::string& id : ids) {
    const std::string tail = "tree \"" + id + "\"";
    if (where.size() >= tail.size() && where.compare(where.size() - tail.size(), tail.size(), tail) == 0 &&
        (!found || id.size() > best.size())) {
      best = id;
      found = true;
    }
  }
  return found ? best : otherwise;
}

// One <BehaviorTree> of the file: a tree instance (the main tree or a SubTree's).
struct TreeInstance {
  const TreeNode* root;
  std::string id;
  std::string fullpath;
};

class XmlWriter {
 public:
  XmlWriter(const Tree& tree, const BehaviorTreeFactory& factory) : factory_(factory), ids_(factory.registeredTrees()) {
    const std::vector<const TreeNode*> nodes = tree.nodes();
    if (nodes.size() > kGroot2MaxNodes) {
      throw TreeError("a tree of " + std::to_string(nodes.size()) + " nodes: a .btlog (BehaviorTree.CPP's FileLogger2) "
                      "numbers at most " + std::to_string(kGroot2MaxNodes));
    }
    for (size_t i = 0; i < nodes.size(); ++i) uid_[nodes[i]] = static_cast<int>(i + 1);
    const TreeNode& root = *nodes.front();
    instances_.push_back({&root, treeIdOf(root, ids_, factory.mainTree()), ""});
    collect(root, "");
  }

  std::string write() {
    tinyxml2::XMLElement* root = doc_.NewElement("root");
    root->SetAttribute("BTCPP_format", 4);
    doc_.InsertFirstChild(root);
    for (const TreeInstance& instance : instances_) {
      tinyxml2::XMLElement* tree = doc_.NewElement("BehaviorTree");
      tree->SetAttribute("ID", instance.id.c_str());
      tree->SetAttribute("_fullpath", instance.fullpath.c_str());
      root->InsertEndChild(tree);
      add(*instance.root, tree);
    }
    // The models as writeTreeNodesModel writes them (the one place that knows their XML).
    tinyxml2::XMLDocument models;
    const std::string text = writeTreeNodesModel(factory_.models());
    AONAV_DEMAND(models.Parse(text.c_str(), text.size()) == tinyxml2::XML_SUCCESS, "writeTreeNodesModel writes XML");
    const tinyxml2::XMLElement* section = models.FirstChildElement("root")->FirstChildElement("TreeNodesModel");
    AONAV_DEMAND(section != nullptr, "writeTreeNodesModel writes a <TreeNodesModel>");
    root->InsertEndChild(section->DeepClone(&doc_));
    tinyxml2::XMLPrinter printer;
    doc_.Print(&printer);
    return std::string(printer.CStr(), static_cast<size_t>(printer.CStrSize() - 1));
  }

 private:
  static const SubTree* asSubTree(const TreeNode& node) {
    const auto* subtree = dynamic_cast<const SubTree*>(&node);
    return subtree != nullptr && subtree->children().size() == 1 ? subtree : nullptr;
  }

  // Depth first, as BehaviorTree.CPP creates its subtrees: each SubTree instance in turn, with
  // its path "outer/inner" (a SubTree without a name is "ID::uid").
  void collect(const TreeNode& node, const std::string& path) {
    if (asSubTree(node) != nullptr) {
      const TreeNode& child = *node.children().front();
      const std::string id = treeIdOf(child, ids_, node.name());
      const std::string own = node.name() != id ? node.name() : id + "::" + std::to_string(uid_.at(&node));
      const std::string fullpath = path.empty() ? own : path + "/" + own;
      fullpath_[&node] = fullpath;
      instances_.push_back({&child, id, fullpath});
      collect(child, fullpath);
      return;
    }
    for (const auto& child : node.children()) collect(*child, path);
  }

  void add(const TreeNode& node, tinyxml2::XMLElement* parent) {
    tinyxml2::XMLElement* e = doc_.NewElement(node.id().c_str());
    const SubTree* subtree = asSubTree(node);
    if (subtree != nullptr) {
      e->SetAttribute("ID", treeIdOf(*node.children().front(), ids_, node.name()).c_str());
      e->SetAttribute("_fullpath", fullpath_.at(&node).c_str());
    } else {
      e->SetAttribute("name", node.name().c_str());
    }
    e->SetAttribute("_uid", uid_.at(&node));
    for (const auto& [port, value] : node.config().ports) {
      // "name", "ID" and BehaviorTree.CPP's reserved `_` attributes would clash with the metadata.
      if (port.empty() || port.front() == '_' || port == "name" || port == "ID") continue;
      e->SetAttribute(port.c_str(), value.c_str());
    }
    parent->InsertEndChild(e);
    if (subtree != nullptr) return;  // its nodes are in its own <BehaviorTree>
    for (const auto& child : node.children()) add(*child, e);
  }

  const BehaviorTreeFactory& factory_;
  const std::vector<std::string> ids_;
  std::map<const TreeNode*, int> uid_;
  std::map<const TreeNode*, std::string> fullpath_;
  std::vector<TreeInstance> instances_;
  tinyxml2::XMLDocument doc_;
};

void putLittleEndian(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}

}  // namespace

std::string groot2TreeXml(const Tree& tree, const BehaviorTreeFactory& factory) {
  return XmlWriter(tree, factory).write();
}

namespace internal {

struct Groot2LogFile {
  std::FILE* file = nullptr;
  std::string name;
  std::uint64_t max_bytes = 0;
  std::uint64_t written = 0;
  std::uint64_t transitions = 0;
  bool started = false;
  bool truncated = false;
  bool failed = false;
  // A node is known by its name's address: the observer is given TreeNode::name() itself, and
  // names need not be unique.
  std::map<const std::string*, std::uint16_t> uid_by_name_address;
  std::map<std::string, std::vector<std::uint16_t>> uids_by_name;

  Groot2LogFile() = default;
  Groot2LogFile(const Groot2LogFile&) = delete;
  Groot2LogFile& operator=(const Groot2LogFile&) = delete;
  ~Groot2LogFile() {
    if (file != nullptr) std::fclose(file);
  }

  void write(const std::string& bytes) {
    errno = 0;
    if (std::fwrite(bytes.data(), 1, bytes.size(), file) != bytes.size() || std::fflush(file) != 0) {
      const int error = errno;
      failed = true;  // nothing more is attempted; the error ends the run
      throw TransitionLogError(name + ": cannot write the .btlog: " +
                               (error != 0 ? std::strerror(error) : "write failed"));
    }
    written += bytes.size();
  }

  std::uint16_t uidOf(const std::string& node) const {
    if (const auto it = uid_by_name_address.find(&node); it != uid_by_name_address.end()) return it->second;
    const auto named = uids_by_name.find(node);
    AONAV_DEMAND(named != uids_by_name.end() && named->second.size() == 1,
                 "a transition of a node of the tree the .btlog was started with");
    return named->second.front();
  }

  void record(double seconds, const std::string& node, NodeStatus to) {
    if (!started || truncated || failed) return;
    if (written + kGroot2TransitionBytes > max_bytes) {
      truncated = true;
      return;
    }
    // The tree's clock is steady: offsets only grow. 48 bits of microseconds are 8.9 years.
    constexpr double kMaxOffset = static_cast<double>((std::uint64_t{1} << 48) - 1);
    const double usec = std::clamp(std::round(seconds * 1e6), 0.0, kMaxOffset);
    std::string bytes;
    putLittleEndian(bytes, static_cast<std::uint64_t>(usec), 6);
    putLittleEndian(bytes, uidOf(node), 2);
    putLittleEndian(bytes, groot2Status(to), 1);
    write(bytes);
    ++transitions;
  }
};

}  // namespace internal

Groot2Log::Groot2Log(const std::string& filename, std::uint64_t max_bytes)
    : file_(std::make_shared<internal::Groot2LogFile>()) {
  file_->name = filename;
  file_->max_bytes = max_bytes;
  file_->file = std::fopen(filename.c_str(), "wb");
  if (file_->file == nullptr) throw TransitionLogError(filename + ": cannot write the .btlog: " + std::strerror(errno));
}

TransitionObserver Groot2Log::observer(TransitionObserver next) const {
  std::shared_ptr<internal::Groot2LogFile> file = file_;
  return TransitionObserver(
      [file, next](double seconds, const std::string& node, NodeStatus from, NodeStatus to) {
        next(seconds, node, from, to);
        file->record(seconds, node, to);
      },
      [next](double seconds, const std::string& node, const std::string& message) {
        next.error(seconds, node, message);
      });
}

void Groot2Log::start(const Tree& tree, const BehaviorTreeFactory& factory) {
  if (file_->started) throw TreeError(file_->name + ": the .btlog was started already");
  const std::string xml = groot2TreeXml(tree, factory);
  if (xml.size() > static_cast<size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw TreeError(file_->name + ": the tree's XML is over 2 GiB, more than a .btlog holds");
  }
  const std::vector<const TreeNode*> nodes = tree.nodes();
  for (size_t i = 0; i < nodes.size(); ++i) {
    const auto uid = static_cast<std::uint16_t>(i + 1);
    file_->uid_by_name_address[&nodes[i]->name()] = uid;
    file_->uids_by_name[nodes[i]->name()].push_back(uid);
  }
  // Time 0 of the transitions is the tree's creation (TreeNode's t0): its wall-clock time.
  const auto steady_now = std::chrono::steady_clock::now();
  const auto wall_now = std::chrono::system_clock::now();
  const auto since_creation = steady_now - nodes.front()->config().t0;
  const auto start = wall_now - std::chrono::duration_cast<std::chrono::system_clock::duration>(since_creation);
  const auto start_usec = std::chrono::duration_cast<std::chrono::microseconds>(start.time_since_epoch()).count();
  std::string header = kGroot2LogMagic;
  putLittleEndian(header, kGroot2LogProtocol, 1);
  putLittleEndian(header, static_cast<std::uint32_t>(xml.size()), 4);
  header += xml;
  putLittleEndian(header, static_cast<std::uint64_t>(start_usec), 8);
  file_->write(header);
  file_->started = true;
}

const std::string& Groot2Log::filename() const { return file_->name; }
std::uint64_t Groot2Log::transitions() const { return file_->transitions; }
bool Groot2Log::truncated() const { return file_->truncated; }

}  // namespace aonav::bt
