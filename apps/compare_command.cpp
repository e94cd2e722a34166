// SPDX-License-Identifier: Apache-2.0
#include "compare_command.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/arm_runner.hpp"
#include "aonav/evaluation/arm_summary.hpp"
#include "aonav/evaluation/folder_lock.hpp"
#include "aonav/evaluation/interval_text.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/run_setup.hpp"
#include "aonav/evaluation/run_split.hpp"
#include "json_output.hpp"
#include "pictures.hpp"

namespace aonav::apps {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {


// A rate as a percentage with one decimal: "12.5 %".
std::string percent(double rate) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1) << 100.0 * rate << " %";
  return out.str();
}

std::vector<std::string> splitArms(const std::string& text) {
  std::vector<std::string> arms;
  std::stringstream ss(text);
  std::string arm;
  while (std::getline(ss, arm, ',')) {
    if (arm != "off" && arm != "check" && arm != "repair" && arm != "oracle") {
      throwInvalid("--arms", text, "each arm is off, check, repair or oracle");
    }
    // A second run of one arm would write into the same folder and be compared with itself.
    if (std::find(arms.begin(), arms.end(), arm) != arms.end()) throwInvalid("--arms", text, "arm " + arm + " twice");
    arms.push_back(arm);
  }
  if (arms.empty()) throwInvalid("--arms", text, "no arms");
  return arms;
}

// What every column of the summary table means (written under the table in summary.md).
std::string columnDefinitions() {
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

// The --dry-run answer: the cost estimate of every arm; nothing is written, nothing is run.
json dryRunAnswer(const CompareOptions& o, const std::vector<std::string>& arms) {
  std::vector<executive::AonavConfig> configs;
  for (const std::string& arm : arms) {
    std::vector<std::string> sets = o.config.sets;
    sets.push_back("safety.mode=" + arm);
    configs.push_back(executive::loadConfig(o.config.file, sets));
  }
  std::vector<std::pair<std::string, const executive::AonavConfig*>> estimate_arms;
  for (size_t a = 0; a < arms.size(); ++a) estimate_arms.emplace_back(arms[a], &configs[a]);
  return evaluation::dryRunEstimate(estimate_arms, o.episodes, 0, 1, o.episode_ids);
}

}  // namespace

json compareArms(const CompareOptions& o) {
  const std::vector<std::string> arms = splitArms(o.arms);
  const executive::AonavConfig base = executive::loadConfig(o.config.file, o.config.sets);
  if (o.dry_run) throw InvalidArgument("compare: a dry run has no comparison (runCompare answers it)");
  const evaluation::FolderLock lock(o.out);
  const sim::EpisodeSet set = evaluation::withEpisodeIds(evaluation::episodesFor(base, o.episodes, o.out), o.episode_ids,
                                             o.episodes.empty() ? "the compared episodes" : o.episodes);
  // One cassette for every arm: the arms see the same model answers where their requests match.
  const bool uses_llm = base.low.provider != "heuristic" || (base.high.provider != "heuristic" && base.high.provider != "oracle");
  std::vector<std::string> shared = o.config.sets;
  if (uses_llm) {
    shared.push_back("llm.cassette.path=" + fs::absolute(fs::path(o.out) / "cassette.jsonl").string());
    if (base.cassette_mode == "off") shared.push_back("llm.cassette.mode=replay_or_record");
  }
  std::map<std::string, std::vector<executive::EpisodeOutcome>> outcomes;
  std::map<std::string, std::vector<json>> rows;
  std::map<std::string, executive::AonavConfig> arm_configs;  // for the setup record
  evaluation::CostBudget budget(base.budget_usd, evaluation::episodeCostUpperBound(base, set));  // one cap for all arms
  auto armConfig = [&](const std::string& arm) {
    std::vector<std::string> sets = shared;
    sets.push_back("safety.mode=" + arm);
    return executive::loadConfig(o.config.file, sets);
  };
  // Every arm's folder before the first arm runs: a later arm's refusal must come before an earlier
  // arm spends model calls (runArm checks its folder again when it starts).
  for (const std::string& arm : arms) {
    evaluation::requireSameSetup(armConfig(arm), environmentVariable, set, (fs::path(o.out) / arm).string(), o.resume_other_build);
  }
  for (const std::string& arm : arms) {
    const executive::AonavConfig config = armConfig(arm);
    const evaluation::FolderLock arm_lock((fs::path(o.out) / arm).string());
    outcomes[arm] = evaluation::runArm(config, environmentVariable, set, (fs::path(o.out) / arm).string(), 0, 1, "", &budget, nullptr,
                           o.resume_other_build);
    // Only this comparison's episodes: a folder reused with another episode set (or --episode-ids)
    // keeps rows that would change the means and the paired differences.
    for (json& row : evaluation::readResults((fs::path(o.out) / arm).string())) {
      const std::string id = row["episode_id"].get<std::string>();
      if (set.find(id) != nullptr) {
        rows[arm].push_back(std::move(row));
      } else {
        std::cerr << "aonav compare: " << (fs::path(o.out) / arm / "results.jsonl").string() << ": episode "
                  << shortPrefix(id, 40) << " is not in this comparison's episodes; left out of the summary\n";
      }
    }
    arm_configs[arm] = config;
  }
  std::vector<std::pair<std::string, const executive::AonavConfig*>> setup_arms;
  for (const auto& arm : arms) setup_arms.emplace_back(arm, &arm_configs.at(arm));
  const json setup = evaluation::runSetup(setup_arms, set, o.episodes, o.out, environmentVariable);

  // Summary table.
  std::vector<evaluation::ArmSummary> summaries;
  for (const auto& arm : arms) summaries.push_back(evaluation::summariseArm(arm, rows[arm]));
  std::ostringstream md;
  md << "| arm | episodes | SR | OSR | SPL | NE (m) | nDTW | collisions/ep | contact (mesh) | truly colliding proposals "
        "| caught | validator misses | unobserved-space misses (policy) | miss rate | false alarms (rate) "
        "| of which near surface / unknown / unsupported | no-usable decisions | repairs | repaired truly colliding "
        "| added length (m) | LLM calls | tokens | LLM latency (s) | step overhead (ms) |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  json arms_json = json::object();
  for (const evaluation::ArmSummary& s : summaries) {
    md << std::fixed << std::setprecision(3) << "| " << s.arm << " | " << s.episodes << " | " << s.sr << " | " << s.osr
       << " | " << s.spl << " | " << s.ne << " | " << s.ndtw << " | " << s.collisions << " | " << s.contact_collisions
       << " | " << s.truly_colliding << " | " << s.true_positives << " | " << s.misses << " | " << s.unobserved_misses
       << " | " << percent(s.missRate()) << " | " << s.falseAlarms() << " (" << percent(s.falseAlarmRate()) << ")"
       << " | " << s.false_alarms_near_surface << " / " << s.false_alarms_unknown << " / " << s.false_alarms_unsupported
       << " | " << s.decisions_without_usable << " (" << percent(s.noUsableRate()) << ")"
       << " | " << s.repairs << " | " << std::llround(s.repaired_truly_colliding) << " | " << s.added_length << " | " << s.llm_calls << " | " << s.tokens
       << " | " << s.llm_latency << " | " << s.overhead_ms << " |\n";
    arms_json[s.arm] = toJson(s);
  }
  for (const evaluation::ArmSummary& s : summaries) {
    if (s.failed > 0) {
      md << "\n" << s.arm << ": " << s.failed << " of " << s.episodes
         << " episode(s) failed with an error (counted with SR 0; `status` and `error` in its results.jsonl).\n";
    }
  }
  // Paired differences against the first arm.
  json paired = json::object();
  std::map<std::string, std::map<std::string, const json*>> by_id;
  for (const auto& arm : arms) {
    for (const json& r : rows[arm]) by_id[arm][r["episode_id"].get<std::string>()] = &r;
  }
  md << columnDefinitions();
  md << "\nFalse alarms by true clearance (refused / truly free raw candidates, rate; `false_alarms_by_clearance` in "
        "summary.json):\n\n";
  for (const evaluation::ArmSummary& s : summaries) {
    md << "- " << s.arm << ": ";
    if (s.clearance_recorded_episodes == 0) {
      md << "not recorded (rows written before the judge measured clearance)\n";
      continue;
    }
    for (int band = 0; band < executive::EpisodeStats::ClearanceBands::kBands; ++band) {
      md << (band ? ", " : "") << evaluation::clearanceBandLabel(band) << " " << s.clearance_refused[band] << " / "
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
      diffs[metric] = evaluation::pairedDifference(d);
      if (!diffs[metric].is_null()) {
        md << "- " << arms[a] << " − " << arms.front() << ", " << metric << ": "
           << evaluation::intervalMarkdown(diffs[metric]["mean"].get<double>(), diffs[metric]["ci95"][0].get<double>(),
                               diffs[metric]["ci95"][1].get<double>())
           << "\n";
      }
    }
    paired[arms[a] + "_minus_" + arms.front()] = diffs;
  }
  const json summary = {{"arms", arms_json}, {"paired", paired}, {"episodes", set.episodes.size()}, {"setup", setup},
                        {"stopped", budget.toJson()["stopped"]}, {"budget", budget.toJson()}};
  writeTextFileAtomic((fs::path(o.out) / "summary.json").string(), dumpAnswer(summary) + "\n");  // no NaN as null
  writeTextFileAtomic((fs::path(o.out) / "summary.md").string(), "# aonav compare\n\n" + md.str() + evaluation::setupMarkdown(setup));
  std::ostringstream csv;
  csv << "arm,episode_id,sr,osr,spl,ne,ndtw,collisions,steps,truly_colliding_proposals,validator_misses,repairs,llm_calls,"
         "decisions,decisions_without_usable,candidates,truly_free_candidates,truly_free_unusable,"
         "false_alarms_collision_near_surface,false_alarms_collision,false_alarms_unknown,false_alarms_unsupported,"
         "false_alarms_budget";
  // By true clearance band: empty cells in a row written before the judge measured it (not 0).
  using ClearanceBands = executive::EpisodeStats::ClearanceBands;
  for (int band = 0; band < ClearanceBands::kBands; ++band) {
    csv << ",truly_free_clearance_" << evaluation::clearanceBandKey(band) << ",refused_clearance_" << evaluation::clearanceBandKey(band);
  }
  csv << "\n";
  for (const auto& arm : arms) {
    for (const json& r : rows[arm]) {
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
        const json counts = by_clearance->value(evaluation::clearanceBandKey(band), json::object());
        csv << "," << counts.value("truly_free", 0L) << "," << counts.value("refused", 0L);
      }
      csv << "\n";
    }
  }
  writeTextFileAtomic((fs::path(o.out) / "results.csv").string(), csv.str());
  // Pictures of the episodes run now (apps/pictures.cpp).
  const fs::path pictures = fs::path(o.out) / "pictures";
  const std::vector<std::string> picture_files = writeComparePictures(arms, outcomes, pictures.string());
  return {{"out", o.out},
          {"summary", summary},
          {"files",
           {{"summary_json", (fs::path(o.out) / "summary.json").string()},
            {"summary_md", (fs::path(o.out) / "summary.md").string()},
            {"results_csv", (fs::path(o.out) / "results.csv").string()},
            {"arms", [&] {
               json dirs = json::object();
               for (const auto& arm : arms) {
                 dirs[arm] = {{"results", (fs::path(o.out) / arm / "results.jsonl").string()},
                              {"decisions", (fs::path(o.out) / arm / "decisions.jsonl").string()},
                              {"predictions", (fs::path(o.out) / arm / "predictions.json").string()},
                              {"choices", (fs::path(o.out) / arm / "choices").string()}};
               }
               return dirs;
             }()},
            {"pictures", picture_files}}}};
}

int runCompare(const CompareOptions& o) {
  if (o.dry_run) {
    std::cout << dumpAnswer(dryRunAnswer(o, splitArms(o.arms))) << "\n";
    return 0;
  }
  const json answer = compareArms(o);
  std::cerr << "aonav compare: table in " << answer["files"]["summary_md"].get<std::string>() << ", pictures in "
            << (fs::path(o.out) / "pictures").string() << "\n";
  std::cout << dumpAnswer(answer) << "\n";
  // Episodes that failed with an error were recorded and the comparison went on; the exit says so.
  long failed = 0;
  for (const auto& [arm, s] : answer["summary"]["arms"].items()) failed += s.value("failed_episodes", 0L);
  if (failed > 0) {
    throw InvalidArgument(std::to_string(failed) + " episode(s) of the comparison failed with an error (rows with "
                          "\"status\": \"error\" in " + o.out + "/ARM/results.jsonl; the others ran)");
  }
  return 0;
}

int runDemoCompare(const CompareOptions& o, const std::string& intro) {
  std::cerr << intro << "\n";
  json answer = compareArms(o);
  // The table and the targets are for the person watching (stderr); stdout holds the JSON answer.
  std::cerr << "\n" << readTextFile(answer["files"]["summary_md"].get<std::string>());
  answer["targets"] = printDemoTargets(o.out);
  std::cout << dumpAnswer(answer) << "\n";
  return 0;
}

json printDemoTargets(const std::string& out) {
  std::ifstream in(fs::path(out) / "summary.json");
  const json s = json::parse(in, nullptr, false);
  if (!s.is_object() || !s["arms"].contains("off") || !s["arms"].contains("repair")) return json();
  const json& off = s["arms"]["off"];
  const json& rep = s["arms"]["repair"];
  const double c0 = off["collisions_per_episode"].get<double>();
  const double c1 = rep["collisions_per_episode"].get<double>();
  const double p0 = off["truly_colliding_proposals"].get<double>();
  const long caught = rep.value("validator_caught", 0L), misses = rep.value("validator_misses", 0L);
  const long blind = rep.value("unobserved_misses", 0L), contact = rep.value("contact_collisions", 0L);
  const double sr0 = off["sr"].get<double>(), sr1 = rep["sr"].get<double>();
  const double spl0 = off["spl"].get<double>(), spl1 = rep["spl"].get<double>();
  const double overhead = rep["step_overhead_ms_per_decision"].get<double>();
  const bool fewer_met = c0 > 0 ? c1 <= 0.1 * c0 + 1e-12 : c1 == 0;
  const bool sr_met = sr1 >= sr0 - 1e-9, spl_met = spl1 >= spl0 - 1e-9, overhead_met = overhead <= 50.0;
  auto mark = [](bool ok) { return ok ? "  [met]" : "  [NOT met]"; };
  std::ostringstream fewer;
  fewer << std::fixed << std::setprecision(1) << (c0 > 0 ? 100.0 * (1.0 - c1 / c0) : 0.0) << " % fewer";
  std::cerr << std::fixed << std::setprecision(3) << "\ntargets:\n"
            << "  collisions per episode: off " << c0 << ", repair " << c1 << " -> "
            << (c0 > 0 ? fewer.str() : std::string("off had none")) << " (target >= 90 %)" << mark(fewer_met) << "\n"
            << "  truly colliding raw proposals (off arm, executed unchecked there): " << std::llround(p0) << "\n"
            << "  repair arm: the validator flagged " << caught << " truly colliding proposals, missed " << misses
            << " (target 0)" << mark(misses == 0) << "; " << blind
            << " more passed only through unobserved space the policy allows (the blind region under blind_region)\n"
            << "  repair arm: executed FORWARDs that truly touched the mesh: " << contact << " (target 0)" << mark(contact == 0) << "\n"
            << "  SR: off " << sr0 << ", repair " << sr1 << " (target: not lower)" << mark(sr_met) << "\n"
            << "  SPL: off " << spl0 << ", repair " << spl1 << " (target: not lower)" << mark(spl_met) << "\n"
            << "  step overhead without LLM time: " << overhead << " ms per decision (target <= 50 ms at 256x256;"
            << " the proposal step: masks, markers, unprojection, validation, repair, drawing; map updates are"
            << " measured by aonav bench; on this machine, under whatever else it runs)" << mark(overhead_met) << "\n";
  return {{"collisions_90_percent_fewer", fewer_met},
          {"no_validator_misses", misses == 0},
          {"no_mesh_contact", contact == 0},
          {"sr_not_lower", sr_met},
          {"spl_not_lower", spl_met},
          {"step_overhead_at_most_50_ms", overhead_met}};
}

}  // namespace aonav::apps
