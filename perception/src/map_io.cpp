// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/map_io.hpp"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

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
    // liboctomap announces every binary read on std::cerr; keep the console for aonav's messages.
    std::streambuf* console = std::cerr.rdbuf(nullptr);
    std::streambuf* out = std::cout.rdbuf(nullptr);
    const bool read_ok = tree->readBinary(filename);
    std::cout.rdbuf(out);
    std::cerr.rdbuf(console);
    if (!read_ok) {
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
  // Serialised in memory, then written atomically: a full disk is a named error, and a map already
  // at `filename` stays whole until the new one is complete.
  std::ostringstream bytes(std::ios::binary);
  bool ok = false;
  if (ext == ".bt") {
    // A .bt file keeps only free/occupied per voxel, so the maximum-likelihood tree, pruned,
    // holds the same map in far fewer nodes (a copy: the caller's probabilities stay intact).
    octomap::OcTree binary(tree);
    binary.toMaxLikelihood();
    binary.prune();
    // OctoMap's writeBinaryConst() writes this header too, and then prints to stderr; write the
    // header here and the data with the library.
    bytes << "# Octomap OcTree binary file\n# written by aonav\nid " << binary.getTreeType() << "\nsize "
          << binary.size() << "\nres " << binary.getResolution() << "\ndata\n";
    binary.writeBinaryData(bytes);
    ok = static_cast<bool>(bytes);
  } else if (ext == ".ot") {
    ok = tree.write(bytes) && static_cast<bool>(bytes);
  } else {
    throw InvalidArgument(filename + ": unknown map extension \"" + ext + "\" (expected .bt or .ot)");
  }
  if (!ok) throw InvalidArgument(filename + ": cannot serialise the map");
  writeFileAtomic(filename, bytes.str());
}

}  // namespace aonav::perception
