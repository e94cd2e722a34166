// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/map_io.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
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

// What an OctoMap header says, as OctoMap's own readers parse it (AbstractOcTree::readHeader),
// but strict: one "keyword value" per line, only the keywords OctoMap writes.
struct MapHeader {
  std::string id;
  std::uint64_t size = 0;
  double resolution = 0.0;
  size_t data_offset = 0;  // the first byte after the "data" line
};

[[noreturn]] void refuse(const std::string& source, const std::string& why) {
  throw InvalidArgument(source + ": " + why);
}

MapHeader parseHeader(const std::string& bytes, const std::string& first_line, const std::string& source) {
  MapHeader header;
  bool have_id = false, have_size = false, have_res = false;
  size_t at = 0;
  bool first = true;
  while (true) {
    const size_t end = bytes.find('\n', at);
    if (end == std::string::npos || end - at > 4096) {
      refuse(source, "truncated or oversized OctoMap header (no \"data\" line)");
    }
    const std::string line = bytes.substr(at, end - at);
    at = end + 1;
    if (first) {
      if (line.rfind(first_line, 0) != 0) {
        refuse(source, "not an OctoMap " + std::string(first_line.find("binary") != std::string::npos ? ".bt" : ".ot") +
                           " file (the first line must start with \"" + first_line + "\")");
      }
      first = false;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    if (line == "data") break;
    std::istringstream fields(line);
    std::string keyword, value, more;
    fields >> keyword >> value;
    if (value.empty() || (fields >> more)) {
      refuse(source, "header line \"" + shortPrefix(line) + "\": expected \"id|size|res VALUE\" or \"data\"");
    }
    if ((keyword == "id" && have_id) || (keyword == "size" && have_size) || (keyword == "res" && have_res)) {
      refuse(source, "header keyword \"" + keyword + "\" appears twice (which one OctoMap uses is not for aonav to guess)");
    }
    if (keyword == "id") {
      header.id = value;
      have_id = true;
    } else if (keyword == "size") {
      if (value.find_first_not_of("0123456789") != std::string::npos || value.size() > 18) {
        refuse(source, "header size = " + shortPrefix(value) + ": not a node count");
      }
      header.size = std::stoull(value);
      have_size = true;
    } else if (keyword == "res") {
      char* stop = nullptr;
      errno = 0;
      header.resolution = std::strtod(value.c_str(), &stop);
      if (stop == value.c_str() || *stop != '\0' || errno == ERANGE) {
        refuse(source, "header res = " + shortPrefix(value) + ": not a number");
      }
      have_res = true;
    } else {
      refuse(source, "unknown header keyword \"" + shortPrefix(keyword) + "\" (expected id, size, res, data)");
    }
  }
  if (!have_id || !have_size || !have_res) refuse(source, "the header lacks one of id, size, res");
  if (header.id != "OcTree") {
    refuse(source, "header id = " + shortPrefix(header.id) + ": aonav reads OcTree maps only");
  }
  if (!(header.resolution >= kMinMapResolution && header.resolution <= kMaxMapResolution)) {
    std::ostringstream why;
    why << "header res = " << header.resolution << ": outside [" << kMinMapResolution << ", " << kMaxMapResolution
        << "] m, the range of a voxel size for an indoor robot map";
    refuse(source, why.str());
  }
  header.data_offset = at;
  return header;
}

// Walks the node stream of a .bt (2 bits per child: 00 none, 10 free leaf, 01 occupied leaf, 11
// inner node whose own 2 bytes follow, depth first) and of an .ot (a float log-odds, then one bit
// per existing child) the way OctoMap's readers do, but bounded by the bytes present and by the
// tree depth, and counts the nodes. OctoMap's recursive readers trust the stream: past its end
// they read garbage children forever, and a node below the finest level breaks every key.
class NodeStreamWalker {
 public:
  NodeStreamWalker(const std::string& bytes, size_t offset, const std::string& source)
      : bytes_(bytes), at_(offset), source_(source) {}

  std::uint64_t walkBinary() {
    nodes_ = 1;
    binaryNode(0);
    requireEnd();
    return nodes_;
  }

  std::uint64_t walkFull() {
    nodes_ = 1;
    fullNode(0);
    requireEnd();
    return nodes_;
  }

 private:
  unsigned char next(unsigned depth) {
    if (at_ >= bytes_.size()) {
      refuse(source_, "truncated: the tree data ends at byte " + std::to_string(bytes_.size()) +
                          " inside a node at depth " + std::to_string(depth));
    }
    return static_cast<unsigned char>(bytes_[at_++]);
  }

  void binaryNode(unsigned depth) {
    const unsigned bits = next(depth) | (static_cast<unsigned>(next(depth)) << 8);
    bool any = false;
    for (unsigned child = 0; child < 8; ++child) {
      const unsigned code = (bits >> (2 * child)) & 3u;
      if (code == 0) continue;
      any = true;
      ++nodes_;
      if (code == 3) {
        if (depth + 1 >= kTreeDepth) {
          refuse(source_, "corrupt tree data at byte " + std::to_string(at_) + ": a node below the finest level (depth " +
                              std::to_string(kTreeDepth) + ")");
        }
        binaryNode(depth + 1);
      }
    }
    if (!any) {
      refuse(source_, "corrupt tree data at byte " + std::to_string(at_) + ": an inner node without children");
    }
  }

  void fullNode(unsigned depth) {
    char value_bytes[sizeof(float)];
    for (char& b : value_bytes) b = static_cast<char>(next(depth));
    float log_odds = 0.0f;
    std::memcpy(&log_odds, value_bytes, sizeof(float));
    if (!std::isfinite(log_odds)) {
      refuse(source_, "corrupt tree data at byte " + std::to_string(at_ - sizeof(float)) +
                          ": a node's log-odds is not finite");
    }
    const unsigned children = next(depth);
    if (children != 0 && depth >= kTreeDepth) {
      refuse(source_, "corrupt tree data at byte " + std::to_string(at_) + ": a node below the finest level (depth " +
                          std::to_string(kTreeDepth) + ")");
    }
    for (unsigned child = 0; child < 8; ++child) {
      if ((children >> child) & 1u) {
        ++nodes_;
        fullNode(depth + 1);
      }
    }
  }

  void requireEnd() const {
    if (at_ != bytes_.size()) {
      refuse(source_, std::to_string(bytes_.size() - at_) + " bytes after the end of the tree data (at byte " +
                          std::to_string(at_) + ")");
    }
  }

  static constexpr unsigned kTreeDepth = 16;  // OcTree's fixed depth: leaves at 16 are voxels
  const std::string& bytes_;
  size_t at_;
  const std::string& source_;
  std::uint64_t nodes_ = 0;
};

// After OctoMap has read the stream: it holds what the walk counted, every leaf is finite and so is
// the metric extent.
void checkReadTree(const octomap::OcTree& tree, const MapHeader& header, std::uint64_t walked,
                   const std::string& source) {
  if (tree.size() != walked) {
    refuse(source, "OctoMap read " + std::to_string(tree.size()) + " nodes where the data holds " +
                       std::to_string(walked));
  }
  if (tree.getResolution() != header.resolution) refuse(source, "the resolution read differs from the header");
  for (auto leaf = tree.begin_leafs(), end = tree.end_leafs(); leaf != end; ++leaf) {
    if (!std::isfinite(leaf->getLogOdds())) refuse(source, "a leaf's occupancy is not finite");
  }
  if (tree.size() > 0) {
    double x0 = 0, y0 = 0, z0 = 0, x1 = 0, y1 = 0, z1 = 0;
    tree.getMetricMin(x0, y0, z0);
    tree.getMetricMax(x1, y1, z1);
    for (double v : {x0, y0, z0, x1, y1, z1}) {
      if (!std::isfinite(v)) refuse(source, "the map's metric extent is not finite");
    }
  }
}

// liboctomap announces reads on std::cerr and std::cout; keep the console for aonav's messages.
class QuietConsole {
 public:
  QuietConsole() : err_(std::cerr.rdbuf(nullptr)), out_(std::cout.rdbuf(nullptr)) {}
  ~QuietConsole() {
    std::cout.rdbuf(out_);
    std::cerr.rdbuf(err_);
  }
  QuietConsole(const QuietConsole&) = delete;
  QuietConsole& operator=(const QuietConsole&) = delete;

 private:
  std::streambuf* err_;
  std::streambuf* out_;
};

// The nodes of the data walked before OctoMap reads it; refused unless they are the header's count.
std::uint64_t walkedNodes(const std::string& bytes, const MapHeader& header, const std::string& source,
                          std::uint64_t (NodeStreamWalker::*walk)()) {
  const std::uint64_t walked =
      header.data_offset == bytes.size() ? 0 : (NodeStreamWalker(bytes, header.data_offset, source).*walk)();
  if (walked != header.size) {
    refuse(source, "header size = " + std::to_string(header.size) + " nodes, but the data holds " +
                       std::to_string(walked));
  }
  return walked;
}

}  // namespace

std::shared_ptr<octomap::OcTree> parseOcTree(const std::string& bytes, MapFormat format, const std::string& source) {
  std::shared_ptr<octomap::OcTree> tree;
  if (format == MapFormat::kBinary) {
    const MapHeader header = parseHeader(bytes, "# Octomap OcTree binary file", source);
    const std::uint64_t walked = walkedNodes(bytes, header, source, &NodeStreamWalker::walkBinary);
    tree = std::make_shared<octomap::OcTree>(header.resolution);
    std::istringstream in(bytes);
    bool read_ok = false;
    {
      const QuietConsole quiet;
      read_ok = tree->readBinary(in);
    }
    if (!read_ok) refuse(source, "corrupt OctoMap binary file (OctoMap refused it)");
    checkReadTree(*tree, header, walked, source);
  } else {
    const MapHeader header = parseHeader(bytes, "# Octomap OcTree file", source);
    const std::uint64_t walked = walkedNodes(bytes, header, source, &NodeStreamWalker::walkFull);
    std::istringstream in(bytes);
    std::unique_ptr<octomap::AbstractOcTree> read;
    {
      const QuietConsole quiet;
      read.reset(octomap::AbstractOcTree::read(in));
    }
    auto* octree = dynamic_cast<octomap::OcTree*>(read.get());
    if (octree == nullptr) refuse(source, "not an OcTree .ot file (OctoMap refused it)");
    read.release();
    tree.reset(octree);
    checkReadTree(*tree, header, walked, source);
  }
  tree->updateInnerOccupancy();
  return tree;
}

std::shared_ptr<octomap::OcTree> readOcTree(const std::string& filename) {
  if (!std::filesystem::is_regular_file(filename)) {
    throw InvalidArgument(filename + ": no such map file");
  }
  const std::string ext = extensionOf(filename);
  MapFormat format = MapFormat::kBinary;
  if (ext == ".bt") {
    format = MapFormat::kBinary;
  } else if (ext == ".ot") {
    format = MapFormat::kFull;
  } else {
    throw InvalidArgument(filename + ": unknown map extension \"" + ext + "\" (expected .bt or .ot)");
  }
  return parseOcTree(readTextFile(filename, kMaxMapFileBytes, "the map file size limit (1 GiB)"), format, filename);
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
