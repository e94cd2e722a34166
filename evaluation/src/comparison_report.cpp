// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/comparison_report.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "aonav/evaluation/interval_text.hpp"

namespace aonav::evaluation {

using nlohmann::json;

namespace {

// A rate as a percentage with one decimal: "12.5 %".
std::string percent(double rate) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1) << 100.0 * rate << " %";
  return out.str();
}

}  // namespace

// What every column of the summary table means (written under the table in summary.md).
std::string comparisonColumnDefinitions() {
  return "\nColumns (sums over the arm's episodes unless a mean is said; ground truth is the scene's mesh, judged for "
         "the bare robot):\n\n"
         "- **arm**: `safety.mode`. `off` executes the raw proposals unchecked (as AO-Planner does); `check` offers the "
         "PathAgent only candidates the validator proves free; `repair` replaces failing segments with OMPL detours and "
         "offers a repaired path only when the validator passes it again; `oracle` puts the scene mesh's exact judge in "
         "place of the validator and as the repairer's validity checker: the upper bound — what a perfect safety layer "
         "would cost; simulator only, never a result of the safety layer.\n"
         "- **episodes**: episodes with a complete result row in the arm.\n"
         "- **SR**: mean success, STOP called with the final position's geodesic distance to the goal below the goal "
         "radius (3 m in R2R-CE), as VLN-CE's online evaluation.\n"
         "- **OSR**: mean oracle success, some position of the trajectory within the goal radius.\n"
         "- **SPL**: mean of success × l / max(l, p), l the geodesic start-goal distance, p the path length.\n"
         "- **NE (m)**: mean navigation error, the geodesic distance from the final position to the goal.\n"
         "- **nDTW**: mean of exp(−DTW(trajectory, reference path) / (|reference| × 3 m)), against each episode's "
         "`reference_path` (in R2R-CE the route's sparse viewpoints, so a perfect agent scores well below 1); "
         "VLN-CE's nDTW uses the dense `{split}_gt` locations: rescore an arm's `predictions.json` with "
         "`aonav metrics --gt`.\n"
         "- **collisions/ep**: mean per episode of FORWARD moves the navmesh shortened (Habitat's collision rule).\n"
         "- **contact (mesh)**: executed FORWARDs whose actual displacement touched the scene mesh, whether or not "
         "the navmesh reported a collision.\n"
         "- **truly colliding proposals**: raw candidate paths (every candidate of every decision, before the safety "
         "layer) that collide with the mesh or have no mesh floor under them.\n"
         "- **caught**: the validator's true positives, truly colliding raw paths it did not pass as free.\n"
         "- **validator misses**: its false negatives, truly colliding raw paths it passed as free where the "
         "unknown-space policy does not explain it (target 0).\n"
         "- **unobserved-space misses (policy)**: truly colliding raw paths passed only because the contact lies in "
         "unobserved space the policy allows (`blind_region`: inside the cameras' blind region); not counted as "
         "misses.\n"
         "- **miss rate**: validator misses / truly colliding proposals (0 when there is none).\n"
         "- **false alarms (rate)**: truly free raw candidates (no mesh contact, mesh floor all along) the validator "
         "did not pass as free, with their share of the truly free raw candidates.\n"
         "- **of which near surface / unknown / unsupported**: the false alarms by the first blocked segment's status: "
         "a collision where the bare robot grown by one map voxel (`map.resolution`, in radius, top and bottom) "
         "touches the mesh along the path (a true surface within a voxel, below what the map resolves); unobserved "
         "space the unknown-space policy forbids; no observed floor. The rest (in `summary.json`'s "
         "`false_alarms`) are `collision` with nothing within a voxel (map noise) and `budget`, candidates that "
         "could not be judged.\n"
         "- **no-usable decisions**: decisions at which no candidate was usable (offered to the PathAgent), those "
         "with no candidate at all included, with their share of the decisions.\n"
         "- **repairs**: candidates the repairer changed (status `repaired`); repairs are computed in every arm for "
         "the record, and only the `repair` arm follows them.\n"
         "- **repaired truly colliding**: repaired paths that truly collide with the mesh or lack floor (the ones "
         "only the unknown-space policy let through included).\n"
         "- **added length (m)**: length the repairs added to their paths (negative where a repair was cut short).\n"
         "- **LLM calls**, **tokens** (input + output), **LLM latency (s)**: model calls of the low level and the "
         "PathAgent, and the time spent waiting for them.\n"
         "- **step overhead (ms)**: mean over episodes of the proposal step's wall time minus model time, per "
         "decision (masks, markers, unprojection, validation, repair, drawing).\n";
}

std::string summaryTableMarkdown(const std::vector<ArmSummary>& summaries) {
  std::ostringstream md;
  md << "| arm | episodes | SR | OSR | SPL | NE (m) | nDTW | collisions/ep | contact (mesh) | truly colliding proposals "
        "| caught | validator misses | unobserved-space misses (policy) | miss rate | false alarms (rate) "
        "| of which near surface / unknown / unsupported | no-usable decisions | repairs | repaired truly colliding "
        "| added length (m) | LLM calls | tokens | LLM latency (s) | step overhead (ms) |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ArmSummary& s : summaries) {
    md << std::fixed << std::setprecision(3) << "| " << s.arm << " | " << s.episodes << " | " << s.sr << " | " << s.osr
       << " | " << s.spl << " | " << s.ne << " | " << s.ndtw << " | " << s.collisions << " | " << s.contact_collisions
       << " | " << s.truly_colliding << " | " << s.true_positives << " | " << s.misses << " | " << s.unobserved_misses
       << " | " << percent(s.missRate()) << " | " << s.falseAlarms() << " (" << percent(s.falseAlarmRate()) << ")"
       << " | " << s.false_alarms_near_surface << " / " << s.false_alarms_unknown << " / " << s.false_alarms_unsupported
       << " | " << s.decisions_without_usable << " (" << percent(s.noUsableRate()) << ")"
       << " | " << s.repairs << " | " << std::llround(s.repaired_truly_colliding) << " | " << s.added_length << " | " << s.llm_calls << " | " << s.tokens
       << " | " << s.llm_latency << " | " << s.overhead_ms << " |\n";
  }
  for (const ArmSummary& s : summaries) {
    if (s.failed > 0) {
      md << "\n" << s.arm << ": " << s.failed << " of " << s.episodes
         << " episode(s) failed with an error (counted with SR 0; `status` and `error` in its results.jsonl).\n";
    }
  }
  return md.str();
}

std::string clearanceMarkdown(const std::vector<ArmSummary>& summaries) {
  std::ostringstream md;
  md << "\nFalse alarms by true clearance (refused / truly free raw candidates, rate; `false_alarms_by_clearance` in "
        "summary.json):\n\n";
  for (const ArmSummary& s : summaries) {
    md << "- " << s.arm << ": ";
    if (s.clearance_recorded_episodes == 0) {
      md << "not recorded (rows written before the judge measured clearance)\n";
      continue;
    }
    for (int band = 0; band < JudgeStats::ClearanceBands::kBands; ++band) {
      md << (band ? ", " : "") << clearanceBandLabel(band) << " " << s.clearance_refused[band] << " / "
         << s.clearance_truly_free[band];
      if (s.clearance_truly_free[band] > 0) {
        md << " (" << percent(static_cast<double>(s.clearance_refused[band]) / s.clearance_truly_free[band]) << ")";
      }
    }
    if (s.clearance_recorded_episodes < s.episodes) {
      md << " (recorded in " << s.clearance_recorded_episodes << " of " << s.episodes << " episodes)";
    }
    md << "\n";
  }
  return md.str();
}

json pairedAgainstFirst(const std::vector<std::string>& arms, const std::map<std::string, std::vector<json>>& rows,
                        std::string& markdown) {
  json paired = json::object();
  std::map<std::string, std::map<std::string, const json*>> by_id;
  for (const auto& arm : arms) {
    for (const json& r : rows.at(arm)) by_id[arm][r["episode_id"].get<std::string>()] = &r;
  }
  std::ostringstream md;
  md << "\nPaired differences against `" << arms.front() << "` (mean, 95 % bootstrap interval; an interval marked "
        "(spans 0) holds 0: at 95 % the arms are not told apart on that metric):\n\n";
  for (size_t a = 1; a < arms.size(); ++a) {
    json diffs = json::object();
    for (const char* metric : {"sr", "spl", "collisions"}) {
      std::vector<double> d;
      for (const auto& [id, row] : by_id[arms[a]]) {
        const auto other = by_id[arms.front()].find(id);
        if (other == by_id[arms.front()].end()) continue;
        d.push_back((*row)["metrics"][metric].get<double>() - (*other->second)["metrics"][metric].get<double>());
      }
      diffs[metric] = pairedDifference(d);
      if (!diffs[metric].is_null()) {
        md << "- " << arms[a] << " − " << arms.front() << ", " << metric << ": "
           << intervalMarkdown(diffs[metric]["mean"].get<double>(), diffs[metric]["ci95"][0].get<double>(),
                               diffs[metric]["ci95"][1].get<double>())
           << "\n";
      }
    }
    paired[arms[a] + "_minus_" + arms.front()] = diffs;
  }
  markdown = md.str();
  return paired;
}

std::string resultsCsv(const std::vector<std::string>& arms, const std::map<std::string, std::vector<json>>& rows) {
  std::ostringstream csv;
  csv << "arm,episode_id,sr,osr,spl,ne,ndtw,collisions,steps,truly_colliding_proposals,validator_misses,repairs,llm_calls,"
         "decisions,decisions_without_usable,candidates,truly_free_candidates,truly_free_unusable,"
         "false_alarms_collision_near_surface,false_alarms_collision,false_alarms_unknown,false_alarms_unsupported,"
         "false_alarms_budget";
  // By true clearance band: empty cells in a row written before the judge measured it (not 0).
  using ClearanceBands = JudgeStats::ClearanceBands;
  for (int band = 0; band < ClearanceBands::kBands; ++band) {
    csv << ",truly_free_clearance_" << clearanceBandKey(band) << ",refused_clearance_" << clearanceBandKey(band);
  }
  csv << "\n";
  for (const auto& arm : arms) {
    for (const json& r : rows.at(arm)) {
      const json& m = r["metrics"];
      const json& st = r["stats"];
      csv << arm << "," << r["episode_id"].get<std::string>() << "," << m["sr"] << "," << m["osr"] << "," << m["spl"] << ","
          << m["ne"] << "," << m["ndtw"] << "," << m["collisions"] << "," << m["steps"] << ","
          << st["truly_colliding_proposals"] << "," << st["validator"]["false_negatives"] << "," << st["repairs"] << ","
          << st["llm"]["calls"];
      // Rows written before these counters give 0.
      const json alarms = st.value("false_alarms", json::object());
      csv << "," << st.value("decisions", 0L) << "," << st.value("decisions_without_usable", 0L) << ","
          << st.value("candidates", 0L) << "," << st.value("truly_free_candidates", 0L) << ","
          << st.value("truly_free_unusable", 0L);
      for (const char* reason : {"collision_near_surface", "collision", "unknown", "unsupported", "budget"}) {
        csv << "," << alarms.value(reason, 0L);
      }
      const auto by_clearance = st.find("false_alarms_by_clearance");
      for (int band = 0; band < ClearanceBands::kBands; ++band) {
        if (by_clearance == st.end()) {
          csv << ",,";
          continue;
        }
        const json counts = by_clearance->value(clearanceBandKey(band), json::object());
        csv << "," << counts.value("truly_free", 0L) << "," << counts.value("refused", 0L);
      }
      csv << "\n";
    }
  }
  return csv.str();
}

}  // namespace aonav::evaluation
