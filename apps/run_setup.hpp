// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/config.hpp"
#include "aonav/sim/episode.hpp"

namespace aonav::apps {

/// The version aonav was built from: `git describe --always --dirty --tags` when it was built,
/// "unknown" outside a git checkout.
const char* aonavVersion();

/// Everything a reader needs to know what a run or comparison was (issue 12): the aonav version;
/// for each arm (name, effective config) its safety mode, the SHA-256 of the effective YAML, each
/// prompt's source (`builtin` or the file) with the SHA-256 of its text, the tree, the proposers
/// (low/high provider, and model for model-backed ones), the fallback and the seeds; the scenes;
/// the episode file with its SHA-256 and episode count. The episode file is `episodes_option` (the
/// --episodes value) or, when empty, the generated set saved as `out`/episodes.json.gz. Hashes are
/// SHA-256 (OpenSSL libcrypto), lower-case hex. @throws InvalidArgument when the file cannot be read.
nlohmann::json runSetup(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                        const sim::EpisodeSet& set, const std::string& episodes_option, const std::string& out);

/// A Markdown section ("## Setup") of a runSetup() document, for summary.md.
std::string setupMarkdown(const nlohmann::json& setup);

}  // namespace aonav::apps
