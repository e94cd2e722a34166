// SPDX-License-Identifier: Apache-2.0
#include "run_command.hpp"

#include <iostream>
#include <tuple>

#include "aonav/common/errors.hpp"
#include "aonav/evaluation/folder_lock.hpp"
#include "aonav/evaluation/json_output.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/run_folder.hpp"
#include "aonav/evaluation/run_split.hpp"

namespace aonav::apps {

int runRun(const RunOptions& o) {
  size_t shard = 0, shards = 1;
  if (!o.shard.empty()) std::tie(shard, shards) = evaluation::parseShard(o.shard);
  std::vector<std::string> sets = o.config.sets;
  if (!o.safety.empty()) sets.push_back("safety.mode=" + o.safety);
  const executive::AonavConfig config = evaluation::runConfig(o.config.file, sets);
  if (o.dry_run) {  // nothing is written, nothing is run
    std::cout << evaluation::dumpAnswer(evaluation::dryRunEstimate({{executive::toString(config.safety), &config}},
                                                                   o.episodes, shard, shards, o.episode_ids))
              << "\n";
    return 0;
  }
  const evaluation::FolderLock lock(o.out);
  const evaluation::RunReport report = evaluation::runSplit(
      config, environmentVariable,
      {o.episodes, o.episode_ids, o.out, shard, shards, o.capture_failures, o.resume_other_build});
  std::cout << evaluation::dumpAnswer(report.answer) << "\n";
  evaluation::throwIfEpisodesFailed(report.rows, report.results);
  return 0;
}

int runMerge(const MergeOptions& o) {
  if (o.inputs.empty()) throw InvalidArgument("merge: give the run folders to join");
  const evaluation::FolderLock lock(o.out);
  std::cout << evaluation::dumpAnswer(evaluation::mergeRunFolders(o.inputs, o.out, o.resume_other_build)) << "\n";
  return 0;
}

}  // namespace aonav::apps
