// SPDX-License-Identifier: Apache-2.0
#pragma once

// The driver of `aonav bench`: every measurement of measurements.hpp in one run, each printed as a
// table row beside its anchor (measured in the same process, on the same input, at the same thread
// count), then issue 24's targets beside their figures; the CLI only parses options and prints the
// returned JSON line.

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

namespace aonav::benchmarks {

/// The run's sizes (`aonav bench` options; --quick sets the smaller ones the CLI documents).
struct BenchSettings {
  unsigned seed = 7;          ///< scene and sample seed
  int repeats = 3;            ///< runs of each map measurement and of each swept-check pass (medians)
  bool quick = false;         ///< fewer sizes, samples and decisions: a quick, less stable run
  int segments = 1000;        ///< swept-check segments
  int repair_decisions = 30;  ///< route decisions whose maps the repair spans are drawn on
  int decisions = 60;         ///< decisions of the 4x256^2 route (half as many at 4x512^2)
  int walks = 3;              ///< walks of the large apartment's route (the flat ratio's repeats)
  int compare_episodes = 6;   ///< generated episodes of the throughput run (each in three arms)
  std::string aonav_binary;   ///< the aonav executable the throughput run starts as a child
};

/// Runs every measurement in order (map update, swept check, repair, decisions, scaling, rendering
/// and model calls, overlap, throughput), writing the machine line, the table, the load average at
/// start and end, the map agreement and the targets to `table`, and what runs now to `progress`.
/// Returns the JSON line: every figure by key, the machine, and each target's boolean. The
/// throughput run's failure is a figure ("throughput_ok": false), not an exception.
nlohmann::json runBench(const BenchSettings& settings, std::ostream& table, std::ostream& progress);

}  // namespace aonav::benchmarks
