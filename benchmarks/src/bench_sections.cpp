// SPDX-License-Identifier: Apache-2.0
// The sections of `aonav bench`: each runs one measurement of measurements.hpp, prints its table
// rows and puts its figures into the JSON line.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/report.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "bench_output.hpp"

namespace aonav::benchmarks::internal {

namespace {

// R2R-CE val_unseen, the split the throughput projection is for: its episodes and scans.
constexpr int kValUnseenEpisodes = 1839;
constexpr int kValUnseenScans = 11;
// The machines of the --shard example (README's Slurm job array), of 2 cores each.
constexpr int kShardMachines = 8;
constexpr int kCoresPerMachine = 2;

std::string cm(double spacing) {
  return std::to_string(static_cast<int>(spacing * 100.0 + 0.5)) + "cm";
}

double fraction(size_t part, size_t whole) {
  return static_cast<double>(part) / static_cast<double>(std::max<size_t>(1, whole));
}

// Decisions 2..N of a route (decision 1 maps onto a new map: its own row).
struct DecisionSummary {
  std::vector<double> total, map, proposal, control;
};
DecisionSummary laterDecisions(const DecisionFigures& d) {
  DecisionSummary s;
  for (size_t i = 1; i < d.route.size(); ++i) {
    s.total.push_back(d.route[i].total_ms);
    s.map.push_back(d.route[i].map_ms);
    s.proposal.push_back(d.route[i].proposal_ms);
    s.control.push_back(d.route[i].control_ms);
  }
  return s;
}

std::string breakdown(const DecisionSummary& s, const DecisionFigures& d) {
  return std::to_string(s.total.size()) + " decisions on a " +
         std::to_string(static_cast<int>(d.route_length_m)) + " m route: map " +
         num(median(s.map)) + " + proposal " + num(median(s.proposal)) + " + control " +
         num(median(s.control)) + " ms (medians)";
}

}  // namespace

// 1. Map update against OctoMap discretize (single-threaded), aonav at 1 and at 2 threads. Returns
// the 4x512^2 figures (their map serves the swept check).
MapUpdateFigures benchMapUpdate(const BenchSettings& options, BenchOutput& out) {
  std::vector<int> sizes = {256, 512};
  if (!options.quick) sizes.push_back(1024);
  MapUpdateFigures at512;
  for (const int size : sizes) {
    out.progress << "aonav bench: map update 4x" << size << "^2\n";
    MapUpdateOptions mo;
    mo.view_size = size;
    mo.repeats = options.repeats;
    mo.seed = options.seed;
    mo.octomap_plain = size == 512;
    MapUpdateFigures f = measureMapUpdate(mo);
    const std::string views = "map update 4x" + std::to_string(size) + "^2, ";
    const std::string tag = "map_4x" + std::to_string(size);
    const double disc = f.octomap_discretize_ms;
    for (const MapUpdateTimes& t : f.aonav) {
      const std::string th = std::to_string(t.threads) + "t";
      out.row(views + std::to_string(t.threads) + " thread(s), warm", t.warm_ms, "ms", disc,
              disc / t.warm_ms, "OctoMap insertPointCloud discretize=true, 1 thread, same points");
      out.row(views + std::to_string(t.threads) + " thread(s), cold", t.cold_ms, "ms", disc,
              disc / t.cold_ms, "first insertion of a new builder");
      out.line[tag + "_ms_" + th] = t.warm_ms;
      out.line[tag + "_cold_ms_" + th] = t.cold_ms;
      out.line[tag + "_speedup_vs_octomap_discretize_" + th] = disc / t.warm_ms;
      out.line[tag + "_cold_speedup_vs_octomap_discretize_" + th] = disc / t.cold_ms;
    }
    if (!f.aonav.empty()) {
      out.row(views + "1 thread, warm, sub-voxel evidence", f.aonav_with_evidence_ms, "ms",
              f.aonav.front().warm_ms, f.aonav_with_evidence_ms / f.aonav.front().warm_ms,
              "map.subvoxel_evidence: true (opt-in); the ratio is its time over the default's");
    }
    out.line[tag + "_ms_1t_with_evidence"] = f.aonav_with_evidence_ms;
    out.line[tag + "_octomap_discretize_ms"] = disc;
    out.line[tag + "_returns"] = f.returns;
    out.line[tag + "_occupied_agreement"] = fraction(f.occupied_both, f.occupied_reference);
    out.line[tag + "_free_agreement"] = fraction(f.free_both, f.free_reference);
    if (size == 512) at512 = std::move(f);
  }
  const MapUpdateTimes& one = at512.aonav[0];
  const MapUpdateTimes& two = at512.aonav[1];
  const double disc = at512.octomap_discretize_ms;
  out.row("map update 4x512^2, 2 threads, vs plain insert", two.warm_ms, "ms",
          at512.octomap_plain_ms, at512.octomap_plain_ms / two.warm_ms,
          "OctoMap discretize=false (more rays: not equal work)");
  out.line["map_ms"] = two.warm_ms;
  out.line["map_cold_ms"] = two.cold_ms;
  out.line["map_octomap_discretize_ms"] = disc;
  out.line["map_octomap_plain_ms"] = at512.octomap_plain_ms;
  out.line["map_speedup_vs_octomap_discretize"] = disc / two.warm_ms;
  out.line["map_cold_speedup_vs_octomap_discretize"] = disc / two.cold_ms;
  out.line["map_speedup_vs_octomap_plain"] = at512.octomap_plain_ms / two.warm_ms;
  out.line["map_speedup_vs_octomap_discretize_1t"] = disc / one.warm_ms;
  out.line["map_speedup_vs_octomap_discretize_cold_1t"] = disc / one.cold_ms;
  out.line["map_speedup_vs_octomap_discretize_2t"] = disc / two.warm_ms;
  out.line["map_speedup_vs_octomap_discretize_cold_2t"] = disc / two.cold_ms;
  out.line["map_occupied_agreement"] = fraction(at512.occupied_both, at512.occupied_reference);
  out.line["map_free_agreement"] = fraction(at512.free_both, at512.free_reference);
  return at512;
}

// 2. Swept check against FCL cylinders sampled at 2, 5 and 10 cm on the 4x512^2 map (equal work:
// collisions only on both sides), then the same segments under the shipped validator.
void benchSweptCheck(const BenchSettings& options, const MapUpdateFigures& at512,
                     BenchOutput& out) {
  out.progress << "aonav bench: swept check\n";
  const std::vector<double> spacings = {0.02, 0.05, 0.10};
  const SweptCheckFigures check =
      measureSweptCheck(at512.map, options.segments, spacings, options.seed, at512.agent, options.repeats);
  int exact_missed = 0;
  for (const SampledCheckFigures& s : check.sampled) {
    out.row("swept check, " + std::to_string(check.segments) + " segments, vs FCL every " +
                cm(s.spacing),
            check.exact_ms, "ms", s.ms, s.ms / check.exact_ms,
            "1 thread, segments 0.5-3 m, collisions only on both sides, median of " +
                std::to_string(check.repeats) + (check.repeats == 1 ? " pass" : " passes") + " each; samples: " +
                std::to_string(s.missed) + " of " + std::to_string(check.exact_hits) +
                " collisions missed; exact missed " + std::to_string(s.exact_missed) +
                " of the samples' " + std::to_string(s.hits));
    out.line["check_speedup_vs_sampled_fcl_" + cm(s.spacing)] = s.ms / check.exact_ms;
    out.line["check_sampled_missed_" + cm(s.spacing)] = s.missed;
    out.line["check_exact_missed_" + cm(s.spacing)] = s.exact_missed;
    exact_missed += s.exact_missed;
  }
  const double fcl2 = check.sampled.front().ms;
  out.row("swept check, same segments, unknown-space policy", check.unknown_policy_ms, "ms",
          check.exact_ms, check.unknown_policy_ms / check.exact_ms,
          "the shipped policy (" + check.shipped_policy +
              ") without the floor check; ratio: its time over the "
              "collisions-only sweep; " +
              std::to_string(check.unknown_policy_not_free) + " of " +
              std::to_string(check.segments) + " not proven free (" +
              std::to_string(check.exact_hits) + " collide)");
  out.row("swept check, same segments, shipped validator", check.shipped_policy_ms, "ms",
          check.exact_ms, check.shipped_policy_ms / check.exact_ms,
          "unknown-space policy and floor check; ratio: its time over the collisions-only sweep; " +
              std::to_string(check.shipped_policy_not_free) + " not proven free; FCL@2cm / this " +
              num(fcl2 / check.shipped_policy_ms) + "x (unequal work: FCL checks neither)");
  out.line["check_ms_per_segment"] = check.exact_ms / check.segments;
  out.line["check_repeats"] = check.repeats;
  out.line["check_exact_collisions"] = check.exact_hits;
  out.line["check_speedup_vs_sampled_fcl"] = out.line["check_speedup_vs_sampled_fcl_2cm"];
  out.line["check_sampled_missed"] = out.line["check_sampled_missed_2cm"];
  out.line["check_exact_missed_total"] = exact_missed;
  out.line["check_shipped_policy"] = check.shipped_policy;
  out.line["check_shipped_policy_ms_per_segment"] = check.shipped_policy_ms / check.segments;
  out.line["check_shipped_policy_cost"] = check.shipped_policy_ms / check.exact_ms;
  out.line["check_unknown_policy_ms_per_segment"] = check.unknown_policy_ms / check.segments;
  out.line["check_unknown_policy_cost"] = check.unknown_policy_ms / check.exact_ms;
  out.line["check_unknown_policy_not_free"] = check.unknown_policy_not_free;
  out.line["check_shipped_policy_not_free"] = check.shipped_policy_not_free;
  out.line["check_shipped_policy_speedup_vs_sampled_fcl_2cm"] = fcl2 / check.shipped_policy_ms;
}

// 3. Repair under the shipped defaults on maps seen along a route, the grid oracle deciding
// existence.
void benchRepair(const BenchSettings& options, BenchOutput& out) {
  out.progress << "aonav bench: repair\n";
  RepairOptions ro;
  ro.decisions = options.repair_decisions;
  ro.seed = options.seed;
  const RepairFigures rep = measureRepair(ro);
  const double rep_max = percentile(rep.span_ms, 1.0);
  const bool bound = rep_max <= rep.budget_ms;
  out.row("repair, p50 per failing span", median(rep.span_ms), "ms", 0, 0,
          "p95 " + num(percentile(rep.span_ms, 0.95)) + " ms, max " + num(rep_max) + " ms");
  out.row("repair, solved where a path exists",
          rep.exists ? 100.0 * rep.solved_where_exists / rep.exists : 0.0, "%", 0, 0,
          std::to_string(rep.solved_where_exists) + "/" + std::to_string(rep.exists) +
              " (oracle: path exists) of " + std::to_string(rep.spans) + " spans over " +
              std::to_string(rep.decisions) + " decisions; solved where the oracle found none: " +
              std::to_string(rep.solved_where_none));
  out.row("repair, slowest span vs its time budget", rep_max, "ms", rep.budget_ms, 0,
          std::string(bound ? "within" : "OVER") + " repair.time_budget (budget is " +
              (bound ? "" : "not ") + "a bound here); planning max " + num(rep.max_planning_ms) +
              " ms, " + std::to_string(rep.time_capped) + " spans time-capped");
  out.line["repair_policy"] = rep.policy;
  out.line["repair_spans"] = rep.spans;
  out.line["repair_oracle_exists"] = rep.exists;
  out.line["repair_solved_where_exists"] = rep.solved_where_exists;
  out.line["repair_solved_where_oracle_none"] = rep.solved_where_none;
  out.line["repair_solved_fraction_where_exists"] =
      rep.exists ? static_cast<double>(rep.solved_where_exists) / rep.exists : 0.0;
  out.line["repair_solved_fraction"] =
      rep.spans ? static_cast<double>(rep.solved_where_exists + rep.solved_where_none) / rep.spans
                : 0.0;
  out.line["repair_median_ms"] = median(rep.span_ms);
  out.line["repair_p50_ms"] = median(rep.span_ms);
  out.line["repair_p95_ms"] = percentile(rep.span_ms, 0.95);
  out.line["repair_max_ms"] = rep_max;
  out.line["repair_max_planning_ms"] = rep.max_planning_ms;
  out.line["repair_budget_ms"] = rep.budget_ms;
  out.line["repair_budget_is_bound"] = bound;
  out.line["repair_time_capped"] = rep.time_capped;
}

// 4. Whole decisions along a long route at 4x256^2 and 4x512^2 under the shipped configuration, and
// at 4x256^2 on one core (map.threads 1, the decision's threads pinned to one CPU).
void benchDecisions(const BenchSettings& options, BenchOutput& out) {
  for (const int size : {256, 512}) {
    out.progress << "aonav bench: decisions at 4x" << size << "^2\n";
    DecisionOptions dopt;
    dopt.view_size = size;
    dopt.decisions = size == 256 ? options.decisions : std::max(6, options.decisions / 2);
    dopt.seed = options.seed;
    const DecisionFigures d = measureDecisions(dopt);
    const DecisionSummary s = laterDecisions(d);
    const double med = median(s.total), p95 = percentile(s.total, 0.95);
    const double target = size == 256 ? 50.0 : 150.0;  // issue 13's targets, kept in the JSON
    const std::string tag = "decision_4x" + std::to_string(size);
    const std::string name = "decision 4x" + std::to_string(size) + "^2";
    out.row(
        name + ", median (map+proposal+control)", med, "ms", 0, 0,
        "shipped settings (map.threads " + std::to_string(d.map_threads) + "); " + breakdown(s, d));
    out.row(name + ", p95", p95, "ms", 0, 0, "");
    out.row(name + ", first on a new map", median(d.cold_ms), "ms", 0, 0,
            "median of " + std::to_string(d.cold_ms.size()) + " new maps");
    out.line[tag + "_median_ms"] = med;
    out.line[tag + "_p95_ms"] = p95;
    out.line[tag + "_first_cold_ms"] = median(d.cold_ms);
    out.line[tag + "_map_ms"] = median(s.map);
    out.line[tag + "_proposal_ms"] = median(s.proposal);
    out.line[tag + "_control_ms"] = median(s.control);
    out.line[tag + "_median_target_met"] = med <= target;
    if (size == 256) {
      out.line["decision_4x256_p95_target_met"] = p95 <= 80.0;
      out.line["step_overhead_ms"] = med;
      out.line["step_overhead_first_decision_ms"] = median(d.cold_ms);
      out.line["step_map_update_ms"] = median(s.map);
      out.line["step_proposal_ms"] = median(s.proposal);
    }
  }
  out.progress << "aonav bench: decisions at 4x256^2 on one core\n";
  DecisionOptions dopt;
  dopt.decisions = options.decisions;
  dopt.cold_samples = 0;
  dopt.one_core = true;
  dopt.seed = options.seed;
  const DecisionFigures d = measureDecisions(dopt);
  const DecisionSummary s = laterDecisions(d);
  const double med = median(s.total), p95 = percentile(s.total, 0.95);
  const std::string how =
      std::string("map.threads 1, ") +
      (d.one_core ? "every thread pinned to one CPU" : "pinning to one CPU FAILED (threads free)");
  out.row("decision 4x256^2, one thread, median", med, "ms", 0, 0, how + "; " + breakdown(s, d));
  out.row("decision 4x256^2, one thread, p95", p95, "ms", 0, 0, "");
  out.line["decision_4x256_1t_median_ms"] = med;
  out.line["decision_4x256_1t_p95_ms"] = p95;
  out.line["decision_4x256_1t_map_ms"] = median(s.map);
  out.line["decision_4x256_1t_proposal_ms"] = median(s.proposal);
  out.line["decision_4x256_1t_control_ms"] = median(s.control);
  out.line["decision_4x256_1t_pinned"] = d.one_core;
}

// 5. Scaling and flatness: a 100-decision route (50 with --quick) through a large apartment under
// the shipped settings, walked `--walks` times on new maps; every figure is a per-decision median
// over the walks.
void benchScaling(const BenchSettings& options, BenchOutput& out) {
  out.progress << "aonav bench: scaling (" << options.walks << " walks)\n";
  DecisionOptions dopt;
  dopt.decisions = options.quick ? 50 : 100;
  dopt.rooms_per_row = 6;
  dopt.cold_samples = 0;
  dopt.walks = options.walks;
  dopt.seed = options.seed;
  dopt.probe_after = {1, 25, 50, 100};
  const DecisionFigures d = measureDecisions(dopt);
  std::vector<std::vector<double>> total(d.walks.size()), map(d.walks.size()),
      proposal(d.walks.size());
  for (size_t r = 0; r < d.walks.size(); ++r) {
    for (const DecisionRecord& record : d.walks[r]) {
      total[r].push_back(record.total_ms);
      map[r].push_back(record.map_ms);
      proposal[r].push_back(record.proposal_ms);
    }
  }
  const FlatRatio flat = decisionFlatRatio(total);
  const std::vector<double> map_k = decisionFlatRatio(map).decision_median_ms;
  const std::vector<double> proposal_k = decisionFlatRatio(proposal).decision_median_ms;
  const std::vector<double>& total_k = flat.decision_median_ms;
  const std::string walks = std::to_string(d.walks.size()) + " walks";
  for (const int k : {1, 25, 50, 100}) {
    if (k > static_cast<int>(total_k.size())) continue;
    const size_t i = static_cast<size_t>(k - 1);
    out.row("decision " + std::to_string(k) + ", 4x256^2, large apartment", total_k[i], "ms", 0, 0,
            (k == 1 ? std::string("a new map (cold), ") : std::string()) +
                (flat.warm_baseline_ms > 0.0
                     ? num(total_k[i] / flat.warm_baseline_ms, 2) + "x the warm baseline"
                     : std::string("no warm baseline")) +
                "; median of " + walks + "; map " + num(map_k[i]) + " + proposal " +
                num(proposal_k[i]) + " ms; map of " + std::to_string(d.route[i].map_leaves) +
                " leaves; scene " + std::to_string(static_cast<int>(d.scene_extent_m)) +
                " m across");
    const std::string key = "scaling_decision_" + std::to_string(k);
    out.line[key + "_ms"] = total_k[i];
    out.line[key + "_map_update_ms"] = map_k[i];
    out.line[key + "_proposal_ms"] = proposal_k[i];
    out.line[key + "_map_leaves"] = d.route[i].map_leaves;
  }
  out.row("decision flat ratio, large apartment", flat.ratio, "", 0, 0,
          "max over k = 2.." + std::to_string(total_k.size()) +
              " of decision k / the warm baseline (median of decisions 2.." +
              std::to_string(kLastWarmBaselineDecision) + ", " + num(flat.warm_baseline_ms) +
              " ms), each the median of " + walks +
              "; worst k = " + std::to_string(flat.worst_decision) +
              (flat.worst_decision > 0
                   ? " (" + num(total_k[static_cast<size_t>(flat.worst_decision - 1)]) + " ms)"
                   : "") +
              "; decision 1 (new map, cold) " + num(flat.cold_first_ratio, 2) +
              "x the baseline, not in the ratio");
  out.line["decision_flat_ratio"] = flat.ratio;
  out.line["decision_flat_warm_baseline_ms"] = flat.warm_baseline_ms;
  out.line["decision_flat_cold_first_ms"] = flat.cold_first_ms;
  out.line["decision_flat_cold_first_ratio"] = flat.cold_first_ratio;
  out.line["decision_flat_worst_decision"] = flat.worst_decision;
  out.line["decision_flat_decisions"] = total_k.size();
  out.line["decision_flat_walks"] = d.walks.size();

  // The same work on a larger map: decision 1's observation replayed on copies of a map of decision
  // k's size that holds decision 1's map near its pose.
  const EqualWorkSeries equal = equalWorkSeries(d.probes, d.first_work);
  for (const EqualWorkSeries::Point& p : equal.points) {
    out.row("equal work, map of decision " + std::to_string(p.after_decision) + "'s size", p.total_ms, "ms",
            equal.baseline_ms,
            equal.baseline_ms > 0.0 ? p.total_ms / equal.baseline_ms : 0.0,
            "decision 1 replayed: map " + num(p.map_ms) + " + proposal " + num(p.proposal_ms) + " ms on a map of " +
                std::to_string(p.map_leaves) + " leaves; the same work as at k = 1 in " +
                std::to_string(p.same_work) + " of " + std::to_string(p.walks) + " walks");
    const std::string key = "scaling_equal_work_" + std::to_string(p.after_decision);
    out.line[key + "_ms"] = p.total_ms;
    out.line[key + "_map_update_ms"] = p.map_ms;
    out.line[key + "_proposal_ms"] = p.proposal_ms;
    out.line[key + "_map_leaves"] = p.map_leaves;
    out.line[key + "_same_work_walks"] = p.same_work;
    out.line[key + "_work"] = {{"rays", p.work.rays},         {"voxel_updates", p.work.voxel_updates},
                               {"candidates", p.work.candidates}, {"raw_free", p.work.raw_free},
                               {"repaired", p.work.repaired}, {"repair_failed", p.work.repair_failed},
                               {"chosen", p.work.chosen}, {"skipped_clamped", p.work.skipped_clamped},
                               {"paths_hash", p.work.paths_hash}};
  }
  out.row("equal-work ratio, large apartment", equal.ratio, "", 0, 0,
          "max over k of decision 1 replayed on a map of decision k's size / of decision 1's (" +
              std::to_string(dopt.probe_repeats) + " copies a probe, median over them and " + walks +
              "): what the map's size alone costs; map update " + num(equal.map_ratio, 2) + "x, proposal " +
              num(equal.proposal_ratio, 2) + "x; " +
              (equal.same_work ? "every replay did the same work" : "the work DIFFERED: not comparable") +
              (equal.matches_route ? ", the route's decision 1's" : ", NOT the route's decision 1's"));
  out.line["decision_equal_work_ratio"] = equal.ratio;
  out.line["decision_equal_work_same_work"] = equal.same_work;
  out.line["decision_equal_work_matches_route"] = equal.matches_route;
  out.line["decision_equal_work_map_ratio"] = equal.map_ratio;
  out.line["decision_equal_work_proposal_ratio"] = equal.proposal_ratio;
}

// Rendering and concurrent model calls.
void benchRenderingAndModels(const BenchSettings& options, BenchOutput& out) {
  out.progress << "aonav bench: rendering and model calls\n";
  const RenderFigures render = measureRendering(options.seed, options.quick ? 8 : 30);
  out.row("render 4x256^2, textured", render.textured_4x256_ms, "ms", render.untextured_4x256_ms,
          render.textured_4x256_ms / render.untextured_4x256_ms,
          "slowdown vs the same triangles untextured; 4 x 2048^2 textures");
  const double llm_ms = measureLlmBatch(300, 3);
  out.row("4 concurrent model calls, 300 ms each", llm_ms, "ms", 300.0, llm_ms / 300.0,
          "loopback server; 1.0x = fully concurrent");
  out.line["render_4x256_ms"] = render.scene_4x256_ms;
  out.line["render_textured_4x256_ms"] = render.textured_4x256_ms;
  out.line["render_untextured_4x256_ms"] = render.untextured_4x256_ms;
  out.line["render_textured_slowdown"] = render.textured_4x256_ms / render.untextured_4x256_ms;
  out.line["llm_4x300ms_batch_ms"] = llm_ms;
}

// 6. The map update hidden behind the low-level model calls: one decision at 4x256^2 with a
// loopback model answering every call in 300 ms, the map update overlapped (as the tree runs it)
// and sequential.
void benchOverlap(const BenchSettings& options, BenchOutput& out) {
  out.progress << "aonav bench: map update overlapped with the model calls\n";
  OverlapOptions oo;
  oo.decisions = options.quick ? 3 : 6;
  oo.seed = options.seed;
  const OverlapFigures ov = measureOverlap(oo);
  std::vector<double> o_wall, o_llm, s_wall, s_llm, s_map, o_map;
  size_t o_candidates = 0, s_candidates = 0;
  for (const OverlapRecord& r : ov.overlapped) {
    o_wall.push_back(r.wall_ms);
    o_llm.push_back(r.llm_ms);
    o_map.push_back(r.map_ms);
    o_candidates += r.candidates;
  }
  for (const OverlapRecord& r : ov.sequential) {
    s_wall.push_back(r.wall_ms);
    s_llm.push_back(r.llm_ms);
    s_map.push_back(r.map_ms);
    s_candidates += r.candidates;
  }
  const double ow = median(o_wall), sw = median(s_wall), smap = median(s_map);
  const double hidden = sw - ow;
  const std::string n = std::to_string(o_wall.size());
  out.row("decision 4x256^2, 300 ms model, map overlapped", ow, "ms", sw, sw / ow,
          "anchor: sequential (map, then step); model wait " + num(median(o_llm)) + " vs " +
              num(median(s_llm)) + " ms; median of " + n + " decisions; candidates " +
              std::to_string(o_candidates) + " vs " + std::to_string(s_candidates));
  out.row("map update hidden behind the model calls", hidden, "ms", smap, 0,
          "sequential wall - overlapped wall, of a map update of " + num(smap) + " ms (" +
              num(smap > 0.0 ? 100.0 * hidden / smap : 0.0, 0) + " %); on its thread it took " +
              num(median(o_map)) + " ms");
  out.line["decision_llm300_overlapped_ms"] = ow;
  out.line["decision_llm300_sequential_ms"] = sw;
  out.line["decision_llm300_overlapped_llm_wait_ms"] = median(o_llm);
  out.line["decision_llm300_sequential_llm_wait_ms"] = median(s_llm);
  out.line["decision_llm300_sequential_map_ms"] = smap;
  out.line["decision_llm300_overlapped_map_ms"] = median(o_map);
  out.line["decision_llm300_decisions"] = o_wall.size();
  out.line["decision_llm300_candidates_overlapped"] = o_candidates;
  out.line["decision_llm300_candidates_sequential"] = s_candidates;
  out.line["map_hidden_ms"] = hidden;
  out.line["map_hidden_fraction"] = smap > 0.0 ? hidden / smap : 0.0;
}

// 7. Throughput for users: an offline `aonav compare` of three arms run as a child, and the wall
// time of R2R-CE val_unseen it projects; a failed child is said on stderr and in the table.
void benchThroughput(const BenchSettings& options, BenchOutput& out) {
  out.progress << "aonav bench: throughput of an offline aonav compare ("
               << options.compare_episodes << " episodes x 3 arms)\n";
  CompareThroughputOptions to;
  to.aonav_binary = options.aonav_binary;
  to.episodes = options.compare_episodes;
  to.seed = options.seed;
  const CompareThroughputFigures t = measureCompareThroughput(to);
  out.line["throughput_compare_arms"] = to.arms;
  out.line["throughput_ok"] = t.ok;
  if (!t.ok) {
    out.progress << "aonav bench: the throughput run failed: " << t.error << "\n";
    out.row("offline compare, 3 arms, episodes per hour per core", 0.0, "", 0, 0,
            "FAILED (see stderr)");
    return;
  }
  const double per_core = episodesPerHourPerCore(t.episodes, t.cpu_s);
  const int busy2 = busyShards(kCoresPerMachine, 1, kValUnseenScans);
  const int busy_n = busyShards(kCoresPerMachine, kShardMachines, kValUnseenScans);
  const double hours2 =
      projectedWallHours(kValUnseenEpisodes, per_core, kCoresPerMachine, 1, kValUnseenScans);
  const double hours_n = projectedWallHours(kValUnseenEpisodes, per_core, kCoresPerMachine,
                                            kShardMachines, kValUnseenScans);
  // One --shard process per core; a shard takes whole scans, so only as many have work as there are
  // scans, and the processes beyond them idle.
  const int saturating_machines = (kValUnseenScans + kCoresPerMachine - 1) / kCoresPerMachine;
  out.row("offline compare, 3 arms, episodes per hour per core", per_core, "", 0, 0,
          std::to_string(t.episodes) + " generated episodes in builtin:" +
              std::to_string(options.seed) + " x " + std::to_string(t.arms) + " arms (" +
              std::to_string(t.decisions) + " decisions) in " + num(t.wall_s) + " s wall, " +
              num(t.cpu_s) + " s CPU; heuristic low level, oracle PathAgent, no model time");
  out.row("R2R-CE val_unseen (1839 episodes), 3 arms, 2 cores", hours2, "h", 0, 0,
          "1839 / (e x " + std::to_string(busy2) +
              "), e the episodes per hour per core above, both cores busy (two "
              "--shard processes); equal scans assumed, so a lower bound (the shard with the "
              "larger scans bounds it)");
  out.row("the same with --shard over " + std::to_string(kShardMachines) + " machines of 2 cores",
          hours_n, "h", 0, 0,
          "1839 / (e x min(" + std::to_string(kCoresPerMachine * kShardMachines) + " processes, " +
              std::to_string(kValUnseenScans) + " scans) = " + std::to_string(busy_n) +
              "): whole scans go to shards, so more than " + std::to_string(saturating_machines) +
              " machines gain nothing; equal scans assumed, a lower bound (the largest scan bounds "
              "it)");
  out.line["throughput_episodes"] = t.episodes;
  out.line["throughput_decisions"] = t.decisions;
  out.line["throughput_wall_s"] = t.wall_s;
  out.line["throughput_cpu_s"] = t.cpu_s;
  out.line["throughput_episodes_per_hour_per_core"] = per_core;
  out.line["throughput_val_unseen_hours_2_cores"] = hours2;
  out.line["throughput_val_unseen_hours_8_machines_2_cores"] = hours_n;
  out.line["throughput_val_unseen_busy_shards_8_machines_2_cores"] = busy_n;
}

}  // namespace aonav::benchmarks::internal
