// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <set>
#include <string>
#include <vector>

#include "aonav/common/expected.hpp"

namespace aonav::llm {

/// Longest answer text the parsers read (bytes); a longer one is the error "answer_too_long".
/// Answers within the default max_tokens are a few kB; the JSON search is quadratic in the worst
/// case (16 KiB: under half a second for the worst answer).
inline constexpr size_t kMaxAnswerChars = 16 * 1024;

/// A low-level (per view) answer: up to `max_paths` waypoints, each with a marker path.
struct LowLevelAnswer {
  std::vector<int> waypoints;
  std::vector<std::vector<int>> paths;  ///< paths[i] ends at waypoints[i]
  std::vector<std::string> repairs;     ///< what the parser had to fix, for logs
};

/// Parses `{"Waypoints": [ids], "Paths": [[ids], ...]}` from real model output: fenced or bare
/// JSON, prose around it, keys in any case, ids as numbers or strings ("12", "#12", "marker 12"),
/// counts that disagree (each path's last id is its waypoint, as AO-Planner does), unknown ids
/// (dropped), more paths than allowed (the first kept). Errors: "empty_answer", "answer_too_long",
/// "no_json", "no_paths" (nothing valid left).
Expected<LowLevelAnswer> parseLowLevelAnswer(const std::string& text, const std::set<int>& valid_ids,
                                             int max_paths = 3);

/// A high-level (PathAgent) answer.
struct HighLevelAnswer {
  int candidate = -1;                ///< chosen candidate id, -1 for STOP
  std::string thought;
  std::string new_planning;
  std::vector<std::string> repairs;
};

/// Parses `{"Thought": ..., "New Planning": ..., "Action": <id or "Stop">}`. An id that is not a
/// candidate is an error "unknown_candidate" (the caller decides: AO-Planner takes the first);
/// unparsable text is "no_json" / "no_action".
Expected<HighLevelAnswer> parseHighLevelAnswer(const std::string& text, const std::set<int>& candidate_ids);

}  // namespace aonav::llm
