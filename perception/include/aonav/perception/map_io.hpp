// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace octomap {
class OcTree;
}

namespace aonav::perception {

/// The voxel sizes a map file may state (m): an indoor robot map between 1 mm and 10 m. A header
/// outside it (e.g. `res 1e-9`, which shrinks every wall to nanometres) is refused.
inline constexpr double kMinMapResolution = 0.001;
inline constexpr double kMaxMapResolution = 10.0;
/// The largest map file read (bytes); the node count is further bounded by the bytes present.
inline constexpr std::uint64_t kMaxMapFileBytes = 1ull << 30;

/// The two OctoMap file formats.
enum class MapFormat {
  kBinary,  ///< `.bt`: free/occupied per voxel, 2 bits per child
  kFull,    ///< `.ot`: full log-odds probabilities per node
};

/// Parses the bytes of an OctoMap OcTree file. Before OctoMap sees them: the header (first line,
/// `id OcTree`, `size`, `res` in [kMinMapResolution, kMaxMapResolution]) and a walk of the node
/// stream bounded by the bytes present and the tree depth (16), which must end exactly at the last
/// byte and count `size` nodes; .ot log-odds must be finite. After reading: the node count, finite
/// leaves and a finite metric extent. Inner occupancy is recomputed so that collision checks see
/// every occupied leaf. @throws InvalidArgument naming `source` and what is wrong.
std::shared_ptr<octomap::OcTree> parseOcTree(const std::string& bytes, MapFormat format, const std::string& source);

/// Reads an OctoMap file: `.bt` (binary, as octovis and octomap_server write) or `.ot` (full
/// probabilities), at most kMaxMapFileBytes, checked as parseOcTree does.
/// @throws InvalidArgument naming the file when it cannot be read or is not a sane map.
std::shared_ptr<octomap::OcTree> readOcTree(const std::string& filename);

/// Writes `.bt` (maximum-likelihood binary) or `.ot` (full probabilities), by extension.
/// @throws InvalidArgument naming the file when it cannot be written.
void writeOcTree(const octomap::OcTree& tree, const std::string& filename);

}  // namespace aonav::perception
