// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/run_folder.hpp"

#include <filesystem>
#include <iostream>
#include <set>
#include <utility>

#include "aonav/common/errors.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/arm_runner.hpp"
#include "aonav/evaluation/arm_summary.hpp"
#include "aonav/evaluation/episode_records.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/run_setup.hpp"
#include "aonav/evaluation/run_split.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

RunReport runSplit(const executive::AonavConfig& config, const executive::SecretLookup& secrets, const SplitRun& r) {
  const sim::EpisodeSet set = withEpisodeIds(episodesFor(config, r.episodes, r.out), r.episode_ids,
                                             r.episodes.empty() ? "the run's episodes" : r.episodes);
  CostBudget budget(config.budget_usd, episodeCostUpperBound(config, set));
  size_t scenes_loaded = 0;
  runArm(config, secrets, set, r.out, r.shard, r.shards, r.capture_failures, &budget, &scenes_loaded,
         r.resume_other_build);
  // The summary covers this run's episodes only: a row of another episode set in the folder is
  // named and left out (it would change the averages).
  RunReport report;
  report.results = (fs::path(r.out) / "results.jsonl").string();
  for (json& row : readResults(r.out)) {
    const std::string id = row["episode_id"].get<std::string>();
    if (set.find(id) != nullptr) {
      report.rows.push_back(std::move(row));
    } else {
      std::cerr << "aonav run: " << report.results << ": episode " << shortPrefix(id, 40)
                << " is not in this run's episodes; left out of the summary\n";
    }
  }
  const json setup = runSetup({{executive::toString(config.safety), &config}}, set, r.episodes, r.out, secrets);
  report.answer = json{{"out", r.out}, {"results", report.results},
                       {"scenes_loaded", scenes_loaded}, {"summary", summarise(report.rows)}, {"setup", setup},
                       {"stopped", budget.toJson()["stopped"]}, {"budget", budget.toJson()},
                       {"episodes_not_run", episodesToRun(config, set, r.out, r.shard, r.shards).size()},
                       {"failed_episodes", failedEpisodes(report.rows).size()}};
  return report;
}

json mergeRunFolders(const std::vector<std::string>& inputs, const std::string& out, bool resume_other_build) {
  std::vector<json> rows;
  std::set<std::pair<std::string, std::string>> seen;
  std::vector<std::pair<std::string, std::set<std::pair<std::string, std::string>>>> taken;  // per folder
  size_t skipped = 0;
  std::vector<ShardRows> shard_rows;  // every shard's rows' setups, compared before anything is written
  for (const auto& dir : inputs) {
    const std::string file = (fs::path(dir) / "results.jsonl").string();
    if (!recordFileExists(file)) throw InvalidArgument(file + ": no results to merge");
    std::vector<json> part;
    finishedRows(file, &part, "left out of the merge", &skipped);
    shard_rows.push_back({dir, {}});
    for (const json& row : part) {
      shard_rows.back().rows.emplace_back(row["arm"].get<std::string>(),
                                          row.contains("setup_sha256") && row["setup_sha256"].is_string()
                                              ? row["setup_sha256"].get<std::string>()
                                              : std::string());
    }
    taken.emplace_back(dir, std::set<std::pair<std::string, std::string>>{});
    for (auto& row : part) {
      std::pair<std::string, std::string> key{row["episode_id"].get<std::string>(), row["arm"].get<std::string>()};
      if (seen.insert(key).second) {
        taken.back().second.insert(std::move(key));
        rows.push_back(std::move(row));
      }
    }
  }
  // Shards of one run share each arm's setup; the merged folder's setup.json describes its rows.
  const json setups = mergedSetup(shard_rows, resume_other_build);
  const std::string merged = (fs::path(out) / "results.jsonl").string();
  std::string text;
  for (const auto& row : rows) text += row.dump() + "\n";
  writeTextFileAtomic(merged, text);
  writeSetupFile(setups, out);  // after the rows: a full disk names results.jsonl and leaves the old one whole
  // Each row's decisions and trajectory come from the folder its row was taken from.
  const json records = mergeEpisodeRecords(taken, out);
  return json{{"out", merged}, {"episodes", rows.size()}, {"skipped_lines", skipped}, {"records", records},
              {"summary", summarise(rows)}};
}

}  // namespace aonav::evaluation
