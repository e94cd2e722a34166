// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "aonav/executive/config.hpp"

namespace aonav::distill {

/// One label set's side of the evaluation, summed over the locations compared.
struct LabelSetScores {
  std::size_t waypoints = 0, reachable_free = 0, truly_colliding = 0, unreachable = 0, compared = 0;
  std::size_t colliding_unobserved =
      0;  ///< of truly_colliding: failing in space the policy lets through unobserved
  double chamfer = 0.0, hausdorff = 0.0;  ///< sums over the `compared` locations (m)
  nlohmann::json colliding =
      nlohmann::json::array();  ///< the first 20 truly colliding labels (location, candidate)
  /// The answer's object: means per location (null when none was compared), fractions of waypoints.
  nlohmann::json toJson() const;
};

/// `aonav pseudolabels --evaluate LABELS --reference REF`: joins the label records of `labels` (a
/// labels.jsonl or its folder, labelsFilesOf) with the records of `reference` (an export's
/// reference.jsonl, or another labels.jsonl: its navmesh reference) by scene and location id (one
/// scene on each side under two names is joined by location id alone, said on `log`), loads each
/// scene as `config` loads it, and scores the raw, the safety-checked and the reference sets:
/// per location Chamfer and Hausdorff against the reference (horizontal, m, sim::setDistance),
/// averaged over locations where both sets have waypoints; reachable = on the navmesh and connected
/// to the agent; collision-free = the label's path touches no mesh triangle and keeps floor under
/// the robot (evaluation::trulyUnsafe, as `aonav run` judges proposals; an exception counts as a
/// collision). Returns the answer. @throws InvalidArgument (naming --evaluate / --reference) for a
/// missing file, no records, locations that stand elsewhere in the two files, or no location
/// joined.
nlohmann::json evaluateLabels(const std::string& labels, const std::string& reference,
                              const executive::AonavConfig& config, std::ostream& log);

}  // namespace aonav::distill
