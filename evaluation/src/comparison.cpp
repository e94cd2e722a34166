// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/comparison.hpp"

#include <filesystem>
#include <iostream>
#include <map>
#include <utility>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/arm_runner.hpp"
#include "aonav/evaluation/arm_summary.hpp"
#include "aonav/evaluation/comparison_pictures.hpp"
#include "aonav/evaluation/comparison_report.hpp"
#include "aonav/evaluation/folder_lock.hpp"
#include "aonav/evaluation/json_output.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/run_setup.hpp"
#include "aonav/evaluation/run_split.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// What the arms produced: the episodes, each arm's outcomes run now and its rows of these episodes,
// the setup record and the budget.
struct ComparedArms {
  sim::EpisodeSet set;
  std::map<std::string, std::vector<EpisodeOutcome>> outcomes;
  std::map<std::string, std::vector<json>> rows;
  json setup;
  json budget;
};

// Runs every arm of `spec` on the same episodes into `out`/ARM (under the caller's lock on `out`);
// `base` is the configuration without an arm.
ComparedArms runArms(const ComparisonSpec& spec, const executive::AonavConfig& base,
                     const executive::SecretLookup& secrets) {
  ComparedArms ran;
  ran.set = withEpisodeIds(episodesFor(base, spec.episodes, spec.out), spec.episode_ids,
                           spec.episodes.empty() ? "the compared episodes" : spec.episodes);
  const sim::EpisodeSet& set = ran.set;
  // One cassette for every arm: the arms see the same model answers where their requests match.
  const bool uses_llm = base.low.provider != "heuristic" || (base.high.provider != "heuristic" && base.high.provider != "oracle");
  std::vector<std::string> shared = spec.sets;
  if (uses_llm) {
    shared.push_back("llm.cassette.path=" + fs::absolute(fs::path(spec.out) / "cassette.jsonl").string());
    if (base.cassette_mode == "off") shared.push_back("llm.cassette.mode=replay_or_record");
  }
  std::map<std::string, executive::AonavConfig> arm_configs;  // for the setup record
  CostBudget budget(base.budget_usd, episodeCostUpperBound(base, set));  // one cap for all arms
  auto armConfig = [&](const std::string& arm) {
    std::vector<std::string> sets = shared;
    sets.push_back("safety.mode=" + arm);
    return executive::loadConfig(spec.config_file, sets);
  };
  // Every arm's folder before the first arm runs: a later arm's refusal must come before an earlier
  // arm spends model calls (runArm checks its folder again when it starts).
  for (const std::string& arm : spec.arms) {
    requireSameSetup(armConfig(arm), secrets, set, (fs::path(spec.out) / arm).string(), spec.resume_other_build);
  }
  for (const std::string& arm : spec.arms) {
    const executive::AonavConfig config = armConfig(arm);
    const FolderLock arm_lock((fs::path(spec.out) / arm).string());
    ran.outcomes[arm] = runArm(config, secrets, set, (fs::path(spec.out) / arm).string(), 0, 1, "", &budget, nullptr,
                               spec.resume_other_build);
    // Only this comparison's episodes: a folder reused with another episode set (or --episode-ids)
    // keeps rows that would change the means and the paired differences.
    for (json& row : readResults((fs::path(spec.out) / arm).string())) {
      const std::string id = row["episode_id"].get<std::string>();
      if (set.find(id) != nullptr) {
        ran.rows[arm].push_back(std::move(row));
      } else {
        std::cerr << "aonav compare: " << (fs::path(spec.out) / arm / "results.jsonl").string() << ": episode "
                  << shortPrefix(id, 40) << " is not in this comparison's episodes; left out of the summary\n";
      }
    }
    arm_configs[arm] = config;
  }
  std::vector<std::pair<std::string, const executive::AonavConfig*>> setup_arms;
  for (const auto& arm : spec.arms) setup_arms.emplace_back(arm, &arm_configs.at(arm));
  ran.setup = runSetup(setup_arms, set, spec.episodes, spec.out, secrets);
  for (const auto& arm : spec.arms) ran.rows[arm];  // an arm without rows is summarised as empty
  ran.budget = budget.toJson();
  return ran;
}

// The files of a comparison for its JSON answer.
json comparisonFiles(const std::string& out, const std::vector<std::string>& arms,
                     const std::vector<std::string>& picture_files) {
  json dirs = json::object();
  for (const auto& arm : arms) {
    dirs[arm] = {{"results", (fs::path(out) / arm / "results.jsonl").string()},
                 {"decisions", (fs::path(out) / arm / "decisions.jsonl").string()},
                 {"predictions", (fs::path(out) / arm / "predictions.json").string()},
                 {"choices", (fs::path(out) / arm / "choices").string()}};
  }
  return {{"summary_json", (fs::path(out) / "summary.json").string()},
          {"summary_md", (fs::path(out) / "summary.md").string()},
          {"results_csv", (fs::path(out) / "results.csv").string()},
          {"arms", dirs},
          {"pictures", picture_files}};
}

}  // namespace

json comparisonDryRun(const ComparisonSpec& spec) {
  std::vector<executive::AonavConfig> configs;
  for (const std::string& arm : spec.arms) {
    std::vector<std::string> sets = spec.sets;
    sets.push_back("safety.mode=" + arm);
    configs.push_back(executive::loadConfig(spec.config_file, sets));
  }
  std::vector<std::pair<std::string, const executive::AonavConfig*>> estimate_arms;
  for (size_t a = 0; a < spec.arms.size(); ++a) estimate_arms.emplace_back(spec.arms[a], &configs[a]);
  return dryRunEstimate(estimate_arms, spec.episodes, 0, 1, spec.episode_ids);
}

json compareArms(const ComparisonSpec& spec, const executive::SecretLookup& secrets) {
  const executive::AonavConfig base = executive::loadConfig(spec.config_file, spec.sets);
  const FolderLock lock(spec.out);
  const ComparedArms ran = runArms(spec, base, secrets);
  const std::vector<std::string>& arms = spec.arms;
  std::vector<ArmSummary> summaries;
  json arms_json = json::object();
  for (const auto& arm : arms) {
    summaries.push_back(summariseArm(arm, ran.rows.at(arm)));
    arms_json[arm] = toJson(summaries.back());
  }
  std::string paired_md;
  const json paired = pairedAgainstFirst(arms, ran.rows, paired_md);
  const std::string md =
      summaryTableMarkdown(summaries) + comparisonColumnDefinitions() + clearanceMarkdown(summaries) + paired_md;
  const json summary = {{"arms", arms_json}, {"paired", paired}, {"episodes", ran.set.episodes.size()},
                        {"setup", ran.setup}, {"stopped", ran.budget["stopped"]}, {"budget", ran.budget}};
  writeTextFileAtomic((fs::path(spec.out) / "summary.json").string(), dumpAnswer(summary) + "\n");  // no NaN as null
  writeTextFileAtomic((fs::path(spec.out) / "summary.md").string(),
                      "# aonav compare\n\n" + md + setupMarkdown(ran.setup));
  writeTextFileAtomic((fs::path(spec.out) / "results.csv").string(), resultsCsv(arms, ran.rows));
  // Pictures of the episodes run now (comparison_pictures.cpp).
  const std::vector<std::string> picture_files =
      writeComparePictures(arms, ran.outcomes, (fs::path(spec.out) / "pictures").string());
  return {{"out", spec.out}, {"summary", summary}, {"files", comparisonFiles(spec.out, arms, picture_files)}};
}

}  // namespace aonav::evaluation
