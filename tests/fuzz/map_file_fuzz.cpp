// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for OctoMap map files (what `aonav check/repair --map` read, through the same
// parseOcTree that readOcTree calls): the first byte picks .bt or .ot, the rest is the file. Any
// bytes must give a sane tree or an InvalidArgument, never a crash, hang, runaway allocation or
// sanitizer report. An accepted tree has a resolution in the documented range, finite leaves, and
// at most as many nodes as its data bytes can describe.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/perception/map_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto format = (data[0] & 1) != 0 ? aonav::perception::MapFormat::kFull : aonav::perception::MapFormat::kBinary;
  const std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::shared_ptr<octomap::OcTree> tree;
  try {
    tree = aonav::perception::parseOcTree(bytes, format, "fuzz.map");
  } catch (const aonav::InvalidArgument&) {
    return 0;
  }
  const double res = tree->getResolution();
  if (!(res >= aonav::perception::kMinMapResolution && res <= aonav::perception::kMaxMapResolution)) __builtin_trap();
  // A .bt node takes 2 bytes and names up to 8 children; an .ot node takes 5 bytes.
  if (tree->size() > 4 * bytes.size() + 1) __builtin_trap();
  for (auto leaf = tree->begin_leafs(), end = tree->end_leafs(); leaf != end; ++leaf) {
    if (!std::isfinite(leaf->getLogOdds())) __builtin_trap();
    if (leaf.getDepth() > 16) __builtin_trap();
  }
  return 0;
}
