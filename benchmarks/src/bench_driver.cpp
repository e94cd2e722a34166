// SPDX-License-Identifier: Apache-2.0
// `aonav bench`: runs the sections (bench_sections.cpp) and prints them with their anchors, then
// the targets of issue 24 beside their figures.
#include "aonav/benchmarks/bench_driver.hpp"

#include <fstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "aonav/benchmarks/report.hpp"
#include "bench_output.hpp"

namespace aonav::benchmarks {

namespace {

using internal::num;
using nlohmann::json;

std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

double loadAverage() {
  std::ifstream in("/proc/loadavg");
  double load = -1.0;
  in >> load;
  return load;
}

// The targets of issue 24, each printed beside its figure; their booleans go into the JSON line.
void reportTargets(json& line, std::ostream& table) {
  const double map1 = line["map_speedup_vs_octomap_discretize_1t"];
  const double cold1 = line["map_speedup_vs_octomap_discretize_cold_1t"];
  const double med1 = line["decision_4x256_1t_median_ms"], p95_1 = line["decision_4x256_1t_p95_ms"];
  const double flat = line["decision_flat_ratio"];
  const double equal = line.value("decision_equal_work_ratio", 0.0);
  const bool equal_same = line.value("decision_equal_work_same_work", false);
  const double rep95 = line["repair_p95_ms"];
  const int exists = line["repair_oracle_exists"], solved = line["repair_solved_where_exists"];
  const double check = line["check_speedup_vs_sampled_fcl_2cm"];
  const double unknown = line["check_unknown_policy_cost"],
               shipped = line["check_shipped_policy_cost"];
  const std::vector<std::pair<std::string, Target>> targets = {
      {"target_map_1t_warm_30x_met",
       {"map update 4x512^2, 1 thread, warm, vs OctoMap discretize", ">= 30x", num(map1) + "x",
        map1 >= 30.0}},
      {"target_map_1t_cold_15x_met",
       {"map update 4x512^2, 1 thread, cold, vs OctoMap discretize", ">= 15x", num(cold1) + "x",
        cold1 >= 15.0}},
      {"target_decision_1t_median_15ms_met",
       {"decision 4x256^2, one thread, median", "<= 15 ms",
        num(med1) + " ms (p95 " + num(p95_1) + " ms)", med1 <= 15.0}},
      {"target_decision_flat_met",
       {"decision_flat_ratio vs warm decisions 2-5, large apartment, shipped settings", "<= 1.1",
        num(flat, 2) +
            (equal > 0.0 ? " (equal work " + num(equal, 2) + (equal_same ? ")" : ", work differed)") : std::string()),
        flat > 0.0 && flat <= 1.1}},
      {"target_repair_p95_20ms_met",
       {"repair p95 per span, shipped settings", "<= 20 ms", num(rep95) + " ms", rep95 <= 20.0}},
      {"target_repair_solved_where_exists_met",
       {"repair solved where the oracle finds a path", "100 %",
        std::to_string(solved) + "/" + std::to_string(exists), exists > 0 && solved == exists}},
      {"target_check_15x_fcl_2cm_met",
       {"swept check vs FCL@2cm, equal work", ">= 15x",
        num(check) + "x (policy: x" + num(unknown, 1) + " time, with floor check x" +
            num(shipped, 1) + ")",
        check >= 15.0}},
  };
  table << "\ntargets (issue 24):\n";
  for (const auto& [key, target] : targets) {
    table << formatTarget(target) << "\n";
    line[key] = target.met;
  }
}

}  // namespace

json runBench(const BenchSettings& options, std::ostream& table, std::ostream& progress) {
  internal::BenchOutput out{table, progress, json()};
  json& line = out.line;
  const double load_before = loadAverage();
  const unsigned threads = std::thread::hardware_concurrency();
  const bool comparable = absoluteFiguresComparable(load_before, threads);
  line["machine_cpu"] = cpuModel();
  line["machine_threads"] = threads;
  line["machine_load_1m_at_start"] = load_before;
  line["absolute_figures_comparable"] = comparable;
  table << "aonav bench: " << cpuModel() << ", " << threads << " hardware threads, load average "
        << num(load_before, 2) << " at start"
        << (options.quick ? " (--quick: fewer repeats and samples, figures less stable)" : "")
        << "\n";
  if (!comparable) {
    const std::string warning = loadWarning(load_before, threads);
    table << warning << "\n";
    progress << "aonav bench: " << warning << "\n";
  }
  table << "\n| " << std::string(54, ' ').replace(0, 6, "figure")
        << " |     aonav     |   anchor    |  ratio  | note\n"
        << "|" << std::string(56, '-') << "|---------------|-------------|---------|-----\n";
  const MapUpdateFigures at512 = internal::benchMapUpdate(options, out);
  internal::benchSweptCheck(options, at512, out);
  internal::benchRepair(options, out);
  internal::benchDecisions(options, out);
  internal::benchScaling(options, out);
  internal::benchRenderingAndModels(options, out);
  internal::benchOverlap(options, out);
  internal::benchThroughput(options, out);

  const double load_after = loadAverage();
  line["machine_load_1m_at_end"] = load_after;
  table << "\nload average " << num(load_before, 2) << " at start, " << num(load_after, 2)
        << " at end (" << threads << " hardware threads): absolute figures "
        << (comparable ? "comparable with an idle machine's"
                       : "NOT comparable (load at start above half the threads)")
        << (comparable && !absoluteFiguresComparable(load_after, threads)
                ? "; the load rose during the run"
                : "")
        << "\n";
  table << "map agreement 4x512^2 (1 thread) with discretize=true: occupied " << at512.occupied_both
        << "/" << at512.occupied_reference << " (ours " << at512.occupied_ours << "), free "
        << at512.free_both << "/" << at512.free_reference << "\n";
  reportTargets(line, table);
  return line;
}

}  // namespace aonav::benchmarks
