// SPDX-License-Identifier: Apache-2.0
// What the sections of `aonav bench` share: the streams, the table row and the JSON line.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "aonav/benchmarks/bench_driver.hpp"
#include "aonav/benchmarks/measurements.hpp"

namespace aonav::benchmarks::internal {

inline std::string num(double value, int digits = 1) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

struct BenchOutput {
  std::ostream& table;     ///< rows, the load line and the targets
  std::ostream& progress;  ///< what runs now
  nlohmann::json line;     ///< every figure by key

  // One table row: figure, anchor (0 = none), ratio (0 = none) and a note.
  void row(const std::string& name, double value, const std::string& unit, double anchor,
           double ratio, const std::string& note) {
    char buffer[1024];
    std::snprintf(buffer, sizeof buffer, "| %-54s | %9.2f %-3s | %11s | %7s | %s\n", name.c_str(),
                  value, unit.c_str(), anchor > 0.0 ? (num(anchor, 2) + " ms").c_str() : "",
                  ratio > 0.0 ? (num(ratio) + "x").c_str() : "", note.c_str());
    table << buffer;
  }
};

// The sections, in the order runBench runs them (bench_sections.cpp).
MapUpdateFigures benchMapUpdate(const BenchSettings& options, BenchOutput& out);
void benchSweptCheck(const BenchSettings& options, const MapUpdateFigures& at512, BenchOutput& out);
void benchRepair(const BenchSettings& options, BenchOutput& out);
void benchDecisions(const BenchSettings& options, BenchOutput& out);
void benchScaling(const BenchSettings& options, BenchOutput& out);
void benchRenderingAndModels(const BenchSettings& options, BenchOutput& out);
void benchOverlap(const BenchSettings& options, BenchOutput& out);
void benchThroughput(const BenchSettings& options, BenchOutput& out);

}  // namespace aonav::benchmarks::internal
