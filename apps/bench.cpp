// SPDX-License-Identifier: Apache-2.0
// `aonav bench`: calls the measurements of benchmarks/ and prints them with their anchors.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "commands.hpp"
#include "json_output.hpp"

namespace aonav::apps {

namespace {

namespace bm = aonav::benchmarks;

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

std::string num(double value, int digits = 1) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

// One table row: figure, anchor (0 = none), ratio anchor / figure (0 = none) and a note.
void row(const std::string& name, double value, const std::string& unit, double anchor, double ratio,
         const std::string& note) {
  char buffer[1024];
  std::snprintf(buffer, sizeof buffer, "| %-48s | %9.2f %-3s | %11s | %7s | %s\n", name.c_str(), value, unit.c_str(),
                anchor > 0.0 ? (num(anchor, 2) + " ms").c_str() : "", ratio > 0.0 ? (num(ratio) + "x").c_str() : "",
                note.c_str());
  std::cout << buffer;
}

const char* verdict(bool met) { return met ? "met" : "NOT MET"; }

std::string cm(double spacing) { return std::to_string(static_cast<int>(spacing * 100.0 + 0.5)) + "cm"; }

}  // namespace

int runBench(const BenchOptions& options) {
  nlohmann::json line;
  const double load_before = loadAverage();
  line["machine_cpu"] = cpuModel();
  line["machine_threads"] = std::thread::hardware_concurrency();
  line["machine_load_1m_at_start"] = load_before;
  std::cout << "aonav bench: " << cpuModel() << ", " << std::thread::hardware_concurrency()
            << " hardware threads, load average " << load_before << " at start"
            << (options.quick ? " (--quick: fewer repeats and samples, figures less stable)" : "") << "\n\n";
  std::cout << "| figure                                         |     aonav     |   anchor    |  ratio  | note\n"
            << "|------------------------------------------------|---------------|-------------|---------|-----\n";

  // 1. Map update against OctoMap discretize (single-threaded), aonav at 1 and at 2 threads.
  std::vector<int> sizes = {256, 512};
  if (!options.quick) sizes.push_back(1024);
  bm::MapUpdateFigures at512;
  for (const int size : sizes) {
    std::cerr << "aonav bench: map update 4x" << size << "^2\n";
    bm::MapUpdateOptions mo;
    mo.view_size = size;
    mo.repeats = options.repeats;
    mo.seed = options.seed;
    mo.octomap_plain = size == 512;
    bm::MapUpdateFigures f = bm::measureMapUpdate(mo);
    const std::string tag = "map_4x" + std::to_string(size);
    const double disc = f.octomap_discretize_ms;
    for (const bm::MapUpdateTimes& t : f.aonav) {
      const std::string th = std::to_string(t.threads) + "t";
      row("map update 4x" + std::to_string(size) + "^2, " + std::to_string(t.threads) + " thread(s), warm", t.warm_ms, "ms",
          disc, disc / t.warm_ms, "OctoMap insertPointCloud discretize=true, 1 thread, same points");
      row("map update 4x" + std::to_string(size) + "^2, " + std::to_string(t.threads) + " thread(s), cold", t.cold_ms, "ms",
          disc, disc / t.cold_ms, "first insertion of a new builder");
      line[tag + "_ms_" + th] = t.warm_ms;
      line[tag + "_cold_ms_" + th] = t.cold_ms;
      line[tag + "_speedup_vs_octomap_discretize_" + th] = disc / t.warm_ms;
      line[tag + "_cold_speedup_vs_octomap_discretize_" + th] = disc / t.cold_ms;
    }
    if (!f.aonav.empty()) {
      row("map update 4x" + std::to_string(size) + "^2, 1 thread, warm, sub-voxel evidence", f.aonav_with_evidence_ms,
          "ms", f.aonav.front().warm_ms, f.aonav_with_evidence_ms / f.aonav.front().warm_ms,
          "map.subvoxel_evidence: true (opt-in); the ratio is its time over the default's");
    }
    line[tag + "_ms_1t_with_evidence"] = f.aonav_with_evidence_ms;
    line[tag + "_octomap_discretize_ms"] = disc;
    line[tag + "_returns"] = f.returns;
    line[tag + "_occupied_agreement"] = static_cast<double>(f.occupied_both) / std::max<size_t>(1, f.occupied_reference);
    line[tag + "_free_agreement"] = static_cast<double>(f.free_both) / std::max<size_t>(1, f.free_reference);
    if (size == 512) at512 = std::move(f);
  }
  {
    const bm::MapUpdateTimes& one = at512.aonav[0];
    const bm::MapUpdateTimes& two = at512.aonav[1];
    const double disc = at512.octomap_discretize_ms;
    row("map update 4x512^2, 2 threads, vs plain insert", two.warm_ms, "ms", at512.octomap_plain_ms,
        at512.octomap_plain_ms / two.warm_ms, "OctoMap discretize=false (more rays: not equal work)");
    line["map_ms"] = two.warm_ms;
    line["map_cold_ms"] = two.cold_ms;
    line["map_octomap_discretize_ms"] = disc;
    line["map_octomap_plain_ms"] = at512.octomap_plain_ms;
    line["map_speedup_vs_octomap_discretize"] = disc / two.warm_ms;
    line["map_cold_speedup_vs_octomap_discretize"] = disc / two.cold_ms;
    line["map_speedup_vs_octomap_plain"] = at512.octomap_plain_ms / two.warm_ms;
    line["map_speedup_vs_octomap_discretize_1t"] = disc / one.warm_ms;
    line["map_speedup_vs_octomap_discretize_cold_1t"] = disc / one.cold_ms;
    line["map_speedup_vs_octomap_discretize_2t"] = disc / two.warm_ms;
    line["map_speedup_vs_octomap_discretize_cold_2t"] = disc / two.cold_ms;
    line["map_occupied_agreement"] = static_cast<double>(at512.occupied_both) / std::max<size_t>(1, at512.occupied_reference);
    line["map_free_agreement"] = static_cast<double>(at512.free_both) / std::max<size_t>(1, at512.free_reference);
  }

  // 2. Swept check against FCL cylinders sampled at 2, 5 and 10 cm, on the 4x512^2 map.
  std::cerr << "aonav bench: swept check\n";
  const std::vector<double> spacings = {0.02, 0.05, 0.10};
  const bm::SweptCheckFigures check = bm::measureSweptCheck(at512.map, options.segments, spacings, options.seed);
  for (const bm::SampledCheckFigures& s : check.sampled) {
    row("swept check, " + std::to_string(check.segments) + " segments, vs FCL every " + cm(s.spacing), check.exact_ms, "ms",
        s.ms, s.ms / check.exact_ms,
        "1 thread, segments 0.5-3 m; samples: " + std::to_string(s.missed) + " of " + std::to_string(check.exact_hits) +
            " collisions missed; exact missed " + std::to_string(s.exact_missed) + " of the samples' " +
            std::to_string(s.hits));
    line["check_speedup_vs_sampled_fcl_" + cm(s.spacing)] = s.ms / check.exact_ms;
    line["check_sampled_missed_" + cm(s.spacing)] = s.missed;
    line["check_exact_missed_" + cm(s.spacing)] = s.exact_missed;
  }
  line["check_ms_per_segment"] = check.exact_ms / check.segments;
  line["check_exact_collisions"] = check.exact_hits;
  line["check_speedup_vs_sampled_fcl"] = line["check_speedup_vs_sampled_fcl_2cm"];
  line["check_sampled_missed"] = line["check_sampled_missed_2cm"];

  // 3. Repair under the shipped defaults on maps seen along a route, the grid oracle deciding existence.
  std::cerr << "aonav bench: repair\n";
  bm::RepairOptions ro;
  ro.decisions = options.repair_decisions;
  ro.seed = options.seed;
  const bm::RepairFigures rep = bm::measureRepair(ro);
  const double rep_max = bm::percentile(rep.span_ms, 1.0);
  const bool bound = rep_max <= rep.budget_ms;
  row("repair, p50 per failing span", bm::median(rep.span_ms), "ms", 0, 0,
      "p95 " + num(bm::percentile(rep.span_ms, 0.95)) + " ms, max " + num(rep_max) + " ms");
  row("repair, solved where a path exists", rep.exists ? 100.0 * rep.solved_where_exists / rep.exists : 0.0, "%", 0, 0,
      std::to_string(rep.solved_where_exists) + "/" + std::to_string(rep.exists) + " (oracle: path exists) of " +
          std::to_string(rep.spans) + " spans over " + std::to_string(rep.decisions) + " decisions; solved where the oracle found none: " +
          std::to_string(rep.solved_where_none));
  row("repair, slowest span vs its time budget", rep_max, "ms", rep.budget_ms, 0,
      std::string(bound ? "within" : "OVER") + " repair.time_budget (budget is " + (bound ? "" : "not ") +
          "a bound here); planning max " + num(rep.max_planning_ms) + " ms, " + std::to_string(rep.time_capped) +
          " spans time-capped");
  line["repair_policy"] = rep.policy;
  line["repair_spans"] = rep.spans;
  line["repair_oracle_exists"] = rep.exists;
  line["repair_solved_where_exists"] = rep.solved_where_exists;
  line["repair_solved_where_oracle_none"] = rep.solved_where_none;
  line["repair_solved_fraction_where_exists"] = rep.exists ? static_cast<double>(rep.solved_where_exists) / rep.exists : 0.0;
  line["repair_solved_fraction"] =
      rep.spans ? static_cast<double>(rep.solved_where_exists + rep.solved_where_none) / rep.spans : 0.0;
  line["repair_median_ms"] = bm::median(rep.span_ms);
  line["repair_p50_ms"] = bm::median(rep.span_ms);
  line["repair_p95_ms"] = bm::percentile(rep.span_ms, 0.95);
  line["repair_max_ms"] = rep_max;
  line["repair_max_planning_ms"] = rep.max_planning_ms;
  line["repair_budget_ms"] = rep.budget_ms;
  line["repair_budget_is_bound"] = bound;
  line["repair_time_capped"] = rep.time_capped;

  // 4. Whole decisions along a long route at 4x256^2 and 4x512^2.
  for (const int size : {256, 512}) {
    std::cerr << "aonav bench: decisions at 4x" << size << "^2\n";
    bm::DecisionOptions dopt;
    dopt.view_size = size;
    dopt.decisions = size == 256 ? options.decisions : std::max(6, options.decisions / 2);
    dopt.seed = options.seed;
    const bm::DecisionFigures d = bm::measureDecisions(dopt);
    std::vector<double> total, map, proposal, control;
    for (size_t i = 1; i < d.route.size(); ++i) {
      total.push_back(d.route[i].total_ms);
      map.push_back(d.route[i].map_ms);
      proposal.push_back(d.route[i].proposal_ms);
      control.push_back(d.route[i].control_ms);
    }
    const double med = bm::median(total), p95 = bm::percentile(total, 0.95);
    const double target = size == 256 ? 50.0 : 150.0;
    const std::string tag = "decision_4x" + std::to_string(size);
    row("decision 4x" + std::to_string(size) + "^2, median (map+proposal+control)", med, "ms", 0, 0,
        std::to_string(total.size()) + " decisions on a " + std::to_string(static_cast<int>(d.route_length_m)) +
            " m route: map " + num(bm::median(map)) + " + proposal " + num(bm::median(proposal)) +
            " + control " + num(bm::median(control)) + " ms; target <= " + std::to_string(static_cast<int>(target)) +
            " ms " + verdict(med <= target));
    if (size == 256) {
      row("decision 4x256^2, p95", p95, "ms", 0, 0, std::string("target <= 80 ms ") + verdict(p95 <= 80.0));
    } else {
      row("decision 4x512^2, p95", p95, "ms", 0, 0, "");
    }
    row("decision 4x" + std::to_string(size) + "^2, first on a new map", bm::median(d.cold_ms), "ms", 0, 0,
        "median of " + std::to_string(d.cold_ms.size()) + " new maps");
    line[tag + "_median_ms"] = med;
    line[tag + "_p95_ms"] = p95;
    line[tag + "_first_cold_ms"] = bm::median(d.cold_ms);
    line[tag + "_map_ms"] = bm::median(map);
    line[tag + "_proposal_ms"] = bm::median(proposal);
    line[tag + "_control_ms"] = bm::median(control);
    line[tag + "_median_target_met"] = med <= target;
    if (size == 256) {
      line["decision_4x256_p95_target_met"] = p95 <= 80.0;
      line["step_overhead_ms"] = med;
      line["step_overhead_first_decision_ms"] = bm::median(d.cold_ms);
      line["step_map_update_ms"] = bm::median(map);
      line["step_proposal_ms"] = bm::median(proposal);
    }
  }

  // 5. Scaling: the same figure along a long route through a large apartment.
  {
    std::cerr << "aonav bench: scaling\n";
    bm::DecisionOptions dopt;
    dopt.decisions = options.quick ? 50 : 100;
    dopt.rooms_per_row = 6;
    dopt.cold_samples = 0;
    dopt.seed = options.seed;
    const bm::DecisionFigures d = bm::measureDecisions(dopt);
    for (const int k : {1, 25, 50, 100}) {
      if (k > static_cast<int>(d.route.size())) continue;
      // Decision 1 alone (a new map); later ones the median of the five decisions ending at k.
      std::vector<double> window, window_map, window_proposal;
      for (int i = k == 1 ? 1 : std::max(1, k - 4); i <= k; ++i) {
        const bm::DecisionRecord& r = d.route[static_cast<size_t>(i - 1)];
        window.push_back(r.total_ms);
        window_map.push_back(r.map_ms);
        window_proposal.push_back(r.proposal_ms);
      }
      const double first = d.route[0].total_ms;
      row("decision " + std::to_string(k) + ", 4x256^2, large apartment", bm::median(window), "ms", 0, 0,
          (k == 1 ? std::string("a new map") : num(bm::median(window) / first) + "x decision 1, median of 5 ending here") +
              "; map " + num(bm::median(window_map)) + " + proposal " + num(bm::median(window_proposal)) +
              " ms; map of " + std::to_string(d.route[static_cast<size_t>(k - 1)].map_leaves) + " leaves; scene " +
              std::to_string(static_cast<int>(d.scene_extent_m)) + " m across");
      line["scaling_decision_" + std::to_string(k) + "_ms"] = bm::median(window);
      line["scaling_decision_" + std::to_string(k) + "_map_update_ms"] = bm::median(window_map);
      line["scaling_decision_" + std::to_string(k) + "_proposal_ms"] = bm::median(window_proposal);
      line["scaling_decision_" + std::to_string(k) + "_map_leaves"] = d.route[static_cast<size_t>(k - 1)].map_leaves;
    }
  }

  // Rendering and concurrent model calls.
  std::cerr << "aonav bench: rendering and model calls\n";
  const bm::RenderFigures render = bm::measureRendering(options.seed, options.quick ? 8 : 30);
  row("render 4x256^2, textured", render.textured_4x256_ms, "ms", render.untextured_4x256_ms,
      render.textured_4x256_ms / render.untextured_4x256_ms, "slowdown vs the same triangles untextured; 4 x 2048^2 textures");
  const double llm_ms = bm::measureLlmBatch(300, 3);
  row("4 concurrent model calls, 300 ms each", llm_ms, "ms", 300.0, llm_ms / 300.0, "loopback server; 1.0x = fully concurrent");
  line["render_4x256_ms"] = render.scene_4x256_ms;
  line["render_textured_4x256_ms"] = render.textured_4x256_ms;
  line["render_untextured_4x256_ms"] = render.untextured_4x256_ms;
  line["render_textured_slowdown"] = render.textured_4x256_ms / render.untextured_4x256_ms;
  line["llm_4x300ms_batch_ms"] = llm_ms;

  // 6. The map update hidden behind the low-level model calls: one decision at 4x256^2 with a loopback
  // model answering every call in 300 ms, the map update overlapped (as the tree runs it) and sequential.
  {
    std::cerr << "aonav bench: map update overlapped with the model calls\n";
    bm::OverlapOptions oo;
    oo.decisions = options.quick ? 3 : 6;
    oo.seed = options.seed;
    const bm::OverlapFigures ov = bm::measureOverlap(oo);
    std::vector<double> o_wall, o_llm, s_wall, s_llm, s_map, o_map;
    size_t o_candidates = 0, s_candidates = 0;
    for (const bm::OverlapRecord& r : ov.overlapped) {
      o_wall.push_back(r.wall_ms);
      o_llm.push_back(r.llm_ms);
      o_map.push_back(r.map_ms);
      o_candidates += r.candidates;
    }
    for (const bm::OverlapRecord& r : ov.sequential) {
      s_wall.push_back(r.wall_ms);
      s_llm.push_back(r.llm_ms);
      s_map.push_back(r.map_ms);
      s_candidates += r.candidates;
    }
    const double ow = bm::median(o_wall), sw = bm::median(s_wall), smap = bm::median(s_map);
    const double hidden = sw - ow;
    const std::string n = std::to_string(o_wall.size());
    row("decision 4x256^2, 300 ms model, map overlapped", ow, "ms", sw, sw / ow,
        "anchor: sequential (map, then step); model wait " + num(bm::median(o_llm)) + " vs " + num(bm::median(s_llm)) +
            " ms; median of " + n + " decisions; candidates " + std::to_string(o_candidates) + " vs " +
            std::to_string(s_candidates));
    row("map update hidden behind the model calls", hidden, "ms", smap, 0,
        "sequential wall - overlapped wall, of a map update of " + num(smap) + " ms (" +
            num(smap > 0.0 ? 100.0 * hidden / smap : 0.0, 0) + " %); on its thread it took " + num(bm::median(o_map)) +
            " ms");
    line["decision_llm300_overlapped_ms"] = ow;
    line["decision_llm300_sequential_ms"] = sw;
    line["decision_llm300_overlapped_llm_wait_ms"] = bm::median(o_llm);
    line["decision_llm300_sequential_llm_wait_ms"] = bm::median(s_llm);
    line["decision_llm300_sequential_map_ms"] = smap;
    line["decision_llm300_overlapped_map_ms"] = bm::median(o_map);
    line["decision_llm300_decisions"] = o_wall.size();
    line["decision_llm300_candidates_overlapped"] = o_candidates;
    line["decision_llm300_candidates_sequential"] = s_candidates;
    line["map_hidden_ms"] = hidden;
    line["map_hidden_fraction"] = smap > 0.0 ? hidden / smap : 0.0;
  }

  // Targets of issue 13.
  const double map1 = line["map_speedup_vs_octomap_discretize_1t"], cold1 = line["map_speedup_vs_octomap_discretize_cold_1t"];
  const double c2 = line["check_speedup_vs_sampled_fcl_2cm"], c10 = line["check_speedup_vs_sampled_fcl_10cm"];
  int exact_missed = 0;
  for (const auto& s : check.sampled) exact_missed += s.exact_missed;
  std::cout << "\ntargets: map 1t warm >= 30x " << verdict(map1 >= 30.0) << " (" << map1 << "x), cold >= 15x "
            << verdict(cold1 >= 15.0) << " (" << cold1 << "x); swept check >= 10x FCL@2cm " << verdict(c2 >= 10.0)
            << ", faster than FCL@10cm " << verdict(c10 > 1.0) << ", exact misses 0 " << verdict(exact_missed == 0)
            << "; decision 4x256^2 median <= 50 ms " << verdict(line["decision_4x256_median_target_met"].get<bool>())
            << ", p95 <= 80 ms " << verdict(line["decision_4x256_p95_target_met"].get<bool>())
            << "; 4x512^2 <= 150 ms " << verdict(line["decision_4x512_median_target_met"].get<bool>())
            << "; repair budget a bound " << verdict(bound) << "\n";
  std::cout << "map agreement 4x512^2 (1 thread) with discretize=true: occupied " << at512.occupied_both << "/"
            << at512.occupied_reference << " (ours " << at512.occupied_ours << "), free " << at512.free_both << "/"
            << at512.free_reference << "\n";
  line["machine_load_1m_at_end"] = loadAverage();
  std::cout << line.dump() << "\n";
  return 0;
}

}  // namespace aonav::apps
