// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <string>

#include "propose_command.hpp"

namespace aonav::apps {

/// `aonav pseudolabels` (issue 16): the low-level proposer's waypoints as training labels for
/// ETPNav's waypoint predictor, checked by the safety layer, exported as ETPNav trains on them, and
/// evaluated against the navmesh's reference waypoints.
struct PseudolabelsOptions {
  ConfigOptions config;
  std::string scene;          ///< --scene FILE|builtin:K (sets sim.scene; sim.scale, sim.up apply)
  std::string scenes_dir;     ///< --scenes-dir DIR: every scene mesh under DIR, --locations each
  bool scenes_dir_given = false;  ///< --scenes-dir was given (an empty DIR is an error, not "no dataset")
  int locations = 1000;       ///< per scene
  std::uint64_t seed = 0;
  double min_spacing = 0.5;
  int headings = 2;
  std::string instruction = "Explore: go to the open places you can see.";
  std::string out = "aonav-labels";
  std::string shard;          ///< "i/N": locations i, i + N, ...
  bool dry_run = false;
  bool export_only = false;   ///< re-export `out`'s records without labelling
  int views = 0;              ///< 0 or 12: also export the 12 RGB-D views at 30 degree steps
  std::string evaluate;       ///< LABELS: a labels.jsonl (or its folder) to evaluate
  std::string reference;      ///< REF: reference.jsonl (or a labels.jsonl: its navmesh reference)
  bool resume_other_build = false;  ///< --resume-other-build: accept records another aonav build made
};

/// Labels (or resumes) the locations of `out`, then exports them; or, with `evaluate`, compares two
/// label sets. Prints its JSON answer on stdout, progress on stderr. @throws InvalidArgument.
int runPseudolabels(const PseudolabelsOptions& options);

}  // namespace aonav::apps
