// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for R2R-CE episode and ground-truth files (what `aonav run --episodes`,
// `episodes --info` and `metrics --episodes/--gt` read): the first byte picks how the rest is
// written to a file: as plain .json, gzip-compressed as .json.gz (inflation with valid streams), or
// as raw bytes named .json.gz (corrupt gzip). The file is read with readEpisodes and
// readGroundTruth under a 1 MiB limit. Any bytes must give episodes or an
// InvalidArgument, never a crash, hang or sanitizer report; accepted positions are finite.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/sim/episode.hpp"

namespace {
const std::string& scratchFile(bool gzip) {
  static const std::string base =
      (std::filesystem::temp_directory_path() / ("aonav_episode_fuzz_" + std::to_string(::getpid()))).string();
  static const std::string plain = base + ".json", compressed = base + ".json.gz";
  return gzip ? compressed : plain;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int mode = data[0] % 3;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::string& file = scratchFile(mode != 0);
  if (mode == 2) {
    std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
  } else {
    aonav::sim::writeMaybeGzip(text, file);
  }
  constexpr std::uint64_t kLimit = 1 << 20;
  try {
    const aonav::sim::EpisodeSet set = aonav::sim::readEpisodes(file, kLimit);
    for (const auto& e : set.episodes) {
      if (!e.start.p_WB.allFinite()) __builtin_trap();
      for (const auto& p : e.reference_path) {
        if (!p.allFinite()) __builtin_trap();
      }
    }
  } catch (const aonav::InvalidArgument&) {
  }
  try {
    const auto gt = aonav::sim::readGroundTruth(file, kLimit);
    for (const auto& [id, entry] : gt) {
      for (const auto& p : entry.locations) {
        if (!p.allFinite()) __builtin_trap();
      }
    }
  } catch (const aonav::InvalidArgument&) {
  }
  return 0;
}
