// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/components.hpp"

namespace aonav::distill {

/// `aonav pseudolabels` (issue 16): the low-level proposer's waypoints as training labels for
/// ETPNav's waypoint predictor, checked by the safety layer, exported as ETPNav trains on them, and
/// evaluated against the navmesh's reference waypoints.
struct PseudolabelsOptions {
  std::string config_file;        ///< --config ("" = the built-in configuration)
  std::vector<std::string> sets;  ///< --set key=value ...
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

/// What a pseudolabels invocation answers: its JSON answer and, when scenes of a dataset could not
/// be labelled (the others were), the message naming them ("" when none failed).
struct PseudolabelsReport {
  nlohmann::json answer;
  std::string failure;
};

/// Labels (or resumes) the locations of `out` under its FolderLock, then exports them; or, with
/// `evaluate`, compares two label sets; or, with `dry_run`, estimates the cost. Progress on stderr.
/// `secrets` gives the model clients their keys and the credentials redacted from config.yaml.
/// @throws InvalidArgument for bad input or a folder made with another setup.
PseudolabelsReport runPseudolabels(const PseudolabelsOptions& options, const executive::SecretLookup& secrets);

}  // namespace aonav::distill
