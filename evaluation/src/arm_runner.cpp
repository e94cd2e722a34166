// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/arm_runner.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/output_paths.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/config_redaction.hpp"
#include "aonav/evaluation/episode_records.hpp"
#include "aonav/evaluation/mesh_judge.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/run_setup.hpp"
#include "aonav/evaluation/run_split.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/sim/scene_cache.hpp"

namespace aonav::evaluation {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// The folder of an arm made ready before its first episode: its setup checked against the rows
// already there, config.yaml and setup.json written, a torn last row cut away; `done` holds the
// finished (episode_id, arm) pairs.
struct PreparedFolder {
  RunFolderSetup setup;
  std::set<std::pair<std::string, std::string>> done;
};

PreparedFolder prepareFolder(const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                             const sim::EpisodeSet& set, const std::string& out, size_t shard, size_t shards,
                             bool resume_other_build) {
  const std::string arm = executive::toString(config.safety);
  const std::string results = (fs::path(out) / "results.jsonl").string();
  // A resume under another setup (a --set, the config, an episode, a scene file, its scale or up
  // axis) would add rows of a second setup to the first one's and count its rows as done: refused
  // before anything is written, naming what differs (issue 27). The folder's config.yaml and
  // setup.json then describe every row.
  std::vector<json> rows_before;
  const auto done_before = finishedRows(results, &rows_before, nullptr);
  RunFolderSetup setup(config, secrets, set, shardEpisodes(set, shard, shards, done_before, arm), out, rows_before,
                       resume_other_build);
  writeTextFileAtomic((fs::path(out) / "config.yaml").string(), redactedConfigYaml(config, secrets) + "\n");
  setup.write();
  // A line without its newline is the row a killed run was writing: cut it away (durably) before
  // appending, so the file stays one complete row per line.
  if (const std::uint64_t cut = truncateTornLastLine(results); cut > 0) {
    std::cerr << results << ": cut away a torn last line (" << cut
              << " bytes without a newline, left by an interrupted run); its episode runs again\n";
  }
  return {std::move(setup), finishedRows(results, nullptr, "its episode runs again")};
}

// One arm's episodes run in order, each result recorded as it ends. Not thread-safe.
class ArmRun {
 public:
  ArmRun(const executive::AonavConfig& config, const executive::SecretLookup& secrets, const sim::EpisodeSet& set,
         const std::string& out, const std::string& capture_dir, CostBudget* budget, const PreparedFolder& folder,
         std::vector<const sim::Episode*> todo)
      : config_(config),
        secrets_(secrets),
        set_(set),
        out_(out),
        capture_dir_(capture_dir),
        budget_(budget),
        setup_(folder.setup),
        todo_(std::move(todo)),
        arm_(executive::toString(config.safety)),
        results_((fs::path(out) / "results.jsonl").string()),
        log_((fs::path(out) / "bt_transitions.log").string()),
        // Each episode's tree run as Groot2's replay file, btlog/ARM/ID.btlog (arms may share a
        // folder; episode ids are file names already, sim::readEpisodes checks them); a resume
        // leaves the files of the episodes it skips.
        btlogs_((fs::path(out) / "btlog" / arm_).string()),
        scenes_(config.max_cached_scenes),
        records_(out, folder.done) {
    // Every scene is resolved before the first episode runs, so a missing mesh stops the run at
    // once rather than hours into a split.
    for (const sim::Episode* e : todo_) {
      if (!sources_.count(e->scene_id)) sources_.emplace(e->scene_id, sceneSourceFor(e->scene_id, config_));
      ++todo_per_scene_[e->scene_id];
    }
    // Progress goes to stderr: stdout holds only the JSON answer.
    std::cerr << "aonav run: " << todo_.size() << " episode(s) to run, arm " << arm_ << ", " << folder.done.size()
              << " already in " << results_ << "\n";
    t0_ = std::chrono::steady_clock::now();
    createFolders(btlogs_);
  }

  std::vector<EpisodeOutcome> runAll() {
    std::vector<EpisodeOutcome> outcomes;
    for (size_t k = 0; k < todo_.size(); ++k) {
      if (budget_ != nullptr && !budget_->admit()) break;  // llm.budget_usd: the finished rows stay
      const sim::Episode& e = *todo_[k];
      // An episode that throws (its scene, the environment, a node, the tree's tick budget) gets a
      // row with status "error" and its message, and the run goes on with the next one.
      const auto episode_t0 = std::chrono::steady_clock::now();
      std::string error;
      std::optional<EpisodeOutcome> ran = attempt(e, error);
      if (!ran) {
        recordError(k, e, std::chrono::duration<double>(std::chrono::steady_clock::now() - episode_t0).count(), error);
        continue;
      }
      outcomes.push_back(recordOutcome(k, e, std::move(*ran)));
    }
    finish();
    return outcomes;
  }

  size_t sceneLoads() const { return scenes_.loads(); }

 private:
  std::optional<EpisodeOutcome> attempt(const sim::Episode& e, std::string& error) {
    const SceneSource& source = sources_.at(e.scene_id);
    std::optional<EpisodeOutcome> ran;
    try {
      const size_t loads_before = scenes_.loads();
      const auto scene = scenes_.get(source.source, source.load);
      if (scenes_.loads() != loads_before) {
        std::cerr << "aonav run: arm " << arm_ << ": loaded scene " << e.scene_id
                  << (source.source != e.scene_id ? " (" + source.source + ")" : std::string()) << ", "
                  << (source.load.up == sim::UpAxis::kY ? "y" : "z") << " up, for " << todo_per_scene_[e.scene_id]
                  << " episode(s)\n";
      }
      // The scene's own load parameters (its up axis) go with it, e.g. into captured regression cases.
      executive::AonavConfig episode_config = config_;
      episode_config.scene_load = source.load;
      ran = evaluation::runJudgedEpisode(e, scene, episode_config, secrets_, log_, capture_dir_,
                                         /*keep_choice_images=*/true, pathUnder(btlogs_, e.episode_id + ".btlog"));
    } catch (const bt::TransitionLogError& x) {
      // A file of the run that cannot be written (a full disk) ends the run, naming it: it is not
      // an episode's failure.
      throw InvalidArgument(x.what());
    } catch (const std::exception& x) {
      error = x.what();
    }
    return ran;
  }

  void recordError(size_t k, const sim::Episode& e, double seconds, const std::string& error) {
    const json row = errorRow(e, arm_, seconds, error, setup_.hashOf(e));
    // What the episode spent is not known: the budget counts its upper bound.
    if (budget_ != nullptr) budget_->charge(episodeCostUpperBound(config_, set_));
    appendFileDurably(results_, row.dump() + "\n");
    if (tty_) std::cerr << "\n";
    std::cerr << "[" << k + 1 << "/" << todo_.size() << "] " << arm_ << " episode " << e.episode_id
              << ": error: " << row["error"].get<std::string>() << " (recorded in " << results_ << "; the run goes on)\n";
  }

  // The annotated view of every chosen step, written now (not kept in memory for the whole run).
  void writeChoiceImages(const sim::Episode& e, EpisodeOutcome& result) const {
    const fs::path choices = fs::path(out_) / "choices" / ("episode_" + e.episode_id);
    if (!result.choice_images.empty()) createFolders(choices.string());
    for (const auto& c : result.choice_images) {
      perception::writeRgbPng(c.image, (choices / ("decision_" + std::to_string(c.decision) + "_candidate_" +
                                                   std::to_string(c.candidate) + "_" + viewName(c.view) + ".png"))
                                           .string());
    }
    result.choice_images.clear();
  }

  EpisodeOutcome recordOutcome(size_t k, const sim::Episode& e, EpisodeOutcome result) {
    writeChoiceImages(e, result);
    captured_ += result.judged.stats.captured_cases;
    if (budget_ != nullptr) budget_->charge(result.stats.llm.cost);
    const json row = episodeRow(e, arm_, result, setup_.hashOf(e));
    // Only a row this reader would count as done is written (a NaN metric would be dumped as null).
    const std::string line_text = row.dump();
    const std::string problem = resultRowProblem(json::parse(line_text));
    if (!problem.empty()) {
      throw InvalidArgument(results_ + ": the row of episode " + e.episode_id + " would be incomplete (" + problem +
                            "); not written");
    }
    records_.append(arm_, result);
    appendFileDurably(results_, line_text + "\n");
    printProgress(k, e, result);
    return result;
  }

  void printProgress(size_t k, const sim::Episode& e, const EpisodeOutcome& result) const {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const double eta = elapsed / static_cast<double>(k + 1) * static_cast<double>(todo_.size() - k - 1);
    std::ostringstream line;
    line << "[" << k + 1 << "/" << todo_.size() << "] " << arm_ << " episode " << e.episode_id << ": SR "
         << result.metrics.success << " NE " << std::fixed << std::setprecision(2) << result.metrics.navigation_error
         << " m, collisions " << std::setprecision(0) << result.metrics.collisions << ", ETA " << eta << " s";
    if (tty_) {
      const int width = 30;
      const int filled = static_cast<int>(width * (k + 1) / todo_.size());
      std::cerr << "\r[" << std::string(static_cast<size_t>(filled), '#') << std::string(static_cast<size_t>(width - filled), ' ')
                << "] " << line.str() << std::flush;
    } else {
      std::cerr << line.str() << "\n";
    }
  }

  void finish() const {
    if (tty_ && !todo_.empty()) std::cerr << "\n";
    std::cerr << "aonav run: arm " << arm_ << ": " << scenes_.loads() << " scene load(s) for " << todo_per_scene_.size()
              << " scene(s)\n";
    records_.writePredictions(arm_, set_);
    if (!capture_dir_.empty()) {
      std::cerr << "captured " << captured_ << " regression case(s) under " << capture_dir_
                << " (run them: aonav regress " << capture_dir_ << ")\n";
    }
  }

  const executive::AonavConfig& config_;
  const executive::SecretLookup& secrets_;
  const sim::EpisodeSet& set_;
  const std::string out_;
  const std::string capture_dir_;
  CostBudget* const budget_;
  const RunFolderSetup& setup_;
  const std::vector<const sim::Episode*> todo_;
  const std::string arm_;
  const std::string results_;
  const std::string log_;
  const std::string btlogs_;
  const bool tty_ = ::isatty(::fileno(stderr)) != 0;
  sim::SceneCache scenes_;
  // decisions.jsonl and predictions.jsonl: an episode's lines go before its result row (the commit).
  const EpisodeRecords records_;
  std::map<std::string, SceneSource> sources_;
  std::map<std::string, size_t> todo_per_scene_;
  std::chrono::steady_clock::time_point t0_;
  int captured_ = 0;
};

}  // namespace

std::vector<EpisodeOutcome> runArm(executive::AonavConfig config, const executive::SecretLookup& secrets,
                                              const sim::EpisodeSet& set, const std::string& out, size_t shard,
                                              size_t shards, const std::string& capture_dir, CostBudget* budget,
                                              size_t* scenes_loaded, bool resume_other_build) {
  createFolders(out);
  if (config.cassette_mode != "off" && fs::path(config.cassette_path).is_relative()) {
    config.cassette_path = (fs::path(out) / config.cassette_path).string();
  }
  const PreparedFolder folder = prepareFolder(config, secrets, set, out, shard, shards, resume_other_build);
  ArmRun run(config, secrets, set, out, capture_dir, budget, folder,
             shardEpisodes(set, shard, shards, folder.done, executive::toString(config.safety)));
  std::vector<EpisodeOutcome> outcomes = run.runAll();
  if (scenes_loaded != nullptr) *scenes_loaded = run.sceneLoads();
  return outcomes;
}

void requireSameSetup(const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                      const sim::EpisodeSet& set, const std::string& out, bool resume_other_build) {
  const std::string results = (fs::path(out) / "results.jsonl").string();
  std::vector<json> rows;
  finishedRows(results, &rows, nullptr);
  if (rows.empty()) return;
  const RunFolderSetup checked(config, secrets, set, {}, out, rows, resume_other_build);  // throws when a row's setup differs
}

}  // namespace aonav::evaluation
