// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <string>

namespace octomap {
class OcTree;
}

namespace aonav::perception {

/// Reads an OctoMap file: `.bt` (binary, as octovis and octomap_server write) or `.ot` (full
/// probabilities). Inner occupancy is recomputed after reading so that collision checks see
/// every occupied leaf. @throws InvalidArgument naming the file when it cannot be read.
std::shared_ptr<octomap::OcTree> readOcTree(const std::string& filename);

/// Writes `.bt` (maximum-likelihood binary) or `.ot` (full probabilities), by extension.
/// @throws InvalidArgument naming the file when it cannot be written.
void writeOcTree(const octomap::OcTree& tree, const std::string& filename);

}  // namespace aonav::perception
