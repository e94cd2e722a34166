// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/sim/episode.hpp"

namespace aonav::evaluation {

/// One decision of `outcome` as a line of decisions.jsonl: episode id, arm, decision index, the
/// robot's pose, every candidate (markers, pixels, raw waypoints in W, the validator's verdict, the
/// repair, the path the arm would follow, usable, ground truth when judged) and the choice.
nlohmann::json decisionJson(const std::string& arm, const EpisodeOutcome& outcome,
                            const executive::DecisionRecord& decision);

/// The episode's trajectory in VLN-CE's prediction format: one step per trajectory position, the
/// start pose first, {"position": [x, y, z] (Habitat, y up), "heading": rad in [0, 2 pi) as
/// habitat-lab's heading of the agent's rotation about +y, "stop": true only on the last step when
/// STOP was called, "collided": the move to it collided}.
nlohmann::json predictionSteps(const EpisodeOutcome& outcome);

/// The per-episode records of a run folder, beside results.jsonl (whose rows say which episodes
/// are finished): decisions.jsonl (a line per decision) and predictions.jsonl (a line per episode,
/// {"episode_id", "arm", "steps"}), each episode's lines appended durably in one write before its
/// result row; predictions.json ({episode_id: steps} for one arm, the file `aonav metrics --pred`
/// and VLN-CE read) is rebuilt from predictions.jsonl. Not thread-safe.
class EpisodeRecords {
 public:
  /// Drops the lines of episodes that are not in `finished` ((episode_id, arm) pairs of
  /// results.jsonl), torn or unreadable lines and repeated ones: what a killed run wrote for an
  /// episode that now runs again, so that a resumed run records no decision twice.
  /// @throws InvalidArgument naming the file when it cannot be read or rewritten.
  EpisodeRecords(const std::string& out, const std::set<std::pair<std::string, std::string>>& finished);

  /// Appends the episode's decisions and trajectory (call before its result row is written).
  void append(const std::string& arm, const EpisodeOutcome& outcome) const;

  /// Rewrites predictions.json (atomically) with the arm's recorded episodes that are in `set`.
  void writePredictions(const std::string& arm, const sim::EpisodeSet& set) const;

  const std::string& decisionsFile() const { return decisions_; }
  const std::string& predictionsFile() const { return predictions_json_; }

 private:
  std::string decisions_;
  std::string predictions_lines_;
  std::string predictions_json_;
};

/// `aonav merge`'s records: for each (folder, the (episode_id, arm) pairs whose result rows were
/// taken from it), that folder's decisions.jsonl and predictions.jsonl lines of those pairs, joined
/// into `out` (atomically), and the VLN-CE predictions rebuilt: `out`/predictions.json when the rows
/// are of one arm, else predictions_<arm>.json per arm. A folder without record files (written
/// before aonav recorded them) adds none. Returns the files written and the line counts.
nlohmann::json mergeEpisodeRecords(
    const std::vector<std::pair<std::string, std::set<std::pair<std::string, std::string>>>>& taken,
    const std::string& out);

}  // namespace aonav::evaluation
