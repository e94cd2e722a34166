// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/map_io.hpp"

#include <filesystem>
#include <fstream>

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"

namespace aonav::perception {

namespace {
std::string extensionOf(const std::string& filename) {
  return std::filesystem::path(filename).extension().string();
}
}  // namespace

std::shared_ptr<octomap::OcTree> readOcTree(const std::string& filename) {
  if (!std::filesystem::is_regular_file(filename)) {
    throw InvalidArgument(filename + ": no such map file");
  }
  const std::string ext = extensionOf(filename);
  std::shared_ptr<octomap::OcTree> tree;
  if (ext == ".bt") {
    std::ifstream in(filename, std::ios::binary);
    std::string first_line;
    std::getline(in, first_line);
    if (first_line.rfind("# Octomap OcTree binary file", 0) != 0) {
      throw InvalidArgument(filename + ": not an OctoMap binary (.bt) file (bad header)");
    }
    tree = std::make_shared<octomap::OcTree>(0.1);
    if (!tree->readBinary(filename)) {
      throw InvalidArgument(filename + ": corrupt or truncated OctoMap binary file");
    }
  } else if (ext == ".ot") {
    std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(filename));
    auto* octree = dynamic_cast<octomap::OcTree*>(read.get());
    if (octree == nullptr) {
      throw InvalidArgument(filename + ": not an OcTree .ot file (unreadable or another tree type)");
    }
    read.release();
    tree.reset(octree);
  } else {
    throw InvalidArgument(filename + ": unknown map extension \"" + ext + "\" (expected .bt or .ot)");
  }
  tree->updateInnerOccupancy();
  return tree;
}

void writeOcTree(const octomap::OcTree& tree, const std::string& filename) {
  const std::string ext = extensionOf(filename);
  bool ok = false;
  if (ext == ".bt") {
    ok = tree.writeBinaryConst(filename);
  } else if (ext == ".ot") {
    ok = tree.write(filename);
  } else {
    throw InvalidArgument(filename + ": unknown map extension \"" + ext + "\" (expected .bt or .ot)");
  }
  if (!ok) throw InvalidArgument(filename + ": cannot write map file");
}

}  // namespace aonav::perception
