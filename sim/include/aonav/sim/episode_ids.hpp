// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "aonav/sim/episode.hpp"

namespace aonav::sim {

/// A list of episode ids (`--episode-ids FILE`), e.g. the 100-episode subsets LLM papers score.
struct EpisodeIdList {
  std::string source;               ///< the file it was read from, for messages
  std::vector<std::string> ids;     ///< in file order, no duplicates
  std::vector<std::string> where;   ///< "line 3" or "[2]" (JSON item), one per id
};

/// Largest episode id file readEpisodeIds reads (bytes): 16 MiB, far above any split's ids.
inline constexpr std::uint64_t kMaxEpisodeIdFileBytes = 16ull << 20;

/// Parses episode ids: a JSON list of strings and integers (`[1, "2"]`) when the text starts with
/// '[', else one id per line, with '#' starting a comment and blank lines skipped. Integers become
/// their decimal text, as episode ids are read from episode files.
/// @throws InvalidArgument naming `source`, the line (or item) and the id: no id at all, two ids on
/// one line, an item that is neither string nor integer, an empty id, or an id given twice.
EpisodeIdList parseEpisodeIds(const std::string& text, const std::string& source);

/// Reads an episode id file (at most kMaxEpisodeIdFileBytes). @throws InvalidArgument naming it.
EpisodeIdList readEpisodeIds(const std::string& filename);

/// The episodes of `set` whose ids are in `ids`, in the order of `set` (so grouping by scene and
/// shards stay those of the whole file); top-level extra fields kept.
/// @throws InvalidArgument naming the id file, the line and the id when an id is not in `set`
/// (`episodes_file` names the episode file).
EpisodeSet selectEpisodes(const EpisodeSet& set, const EpisodeIdList& ids, const std::string& episodes_file);

}  // namespace aonav::sim
