// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/evaluation/regression.hpp"

namespace aonav::evaluation {

struct CorpusParams {
  int view_size = 192;  ///< views rendered to build each case's map (px), in [32, 1024]
};

struct CorpusReport {
  std::vector<std::string> cases;     ///< folders written
  std::vector<std::string> problems;  ///< scenarios that do not show what they were built to show
};

/// Writes the starting corpus of regression cases under `directory` (one folder each; an existing
/// case is an error, nothing is overwritten): small rooms rendered from two poses into an OctoMap,
/// the room mesh as ground truth, and 3D or pixel proposals covering corner cutting, overhanging
/// table tops, thin legs, narrow doorways, unknown space behind occluders, markers on table tops,
/// waypoints against walls, narrow corridors and sloped or uneven floors. Expectations are
/// recorded by running each case; every proposal's ground truth is checked against what its
/// scenario was built to show (problems are reported, not thrown).
CorpusReport generateCorpus(const std::string& directory, const CorpusParams& params = {});

}  // namespace aonav::evaluation
