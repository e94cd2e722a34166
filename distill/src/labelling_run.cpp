// SPDX-License-Identifier: Apache-2.0
// The labelling run of `aonav pseudolabels` over a folder: its setup checks, shards, cost budget,
// progress and answer, over the records, the label check, the export and the evaluation.
#include "aonav/distill/labelling_run.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <utility>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/distill/label_check.hpp"
#include "aonav/distill/label_evaluation.hpp"
#include "aonav/distill/label_export.hpp"
#include "aonav/distill/label_records.hpp"
#include "aonav/distill/label_scenes.hpp"
#include "aonav/distill/labelling.hpp"
#include "aonav/evaluation/config_redaction.hpp"
#include "aonav/evaluation/cost_control.hpp"
#include "aonav/evaluation/folder_lock.hpp"
#include "aonav/evaluation/json_output.hpp"
#include "aonav/evaluation/run_setup.hpp"
#include "aonav/evaluation/run_split.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/reference_waypoints.hpp"
#include "aonav/sim/scene_catalog.hpp"

namespace aonav::distill {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr int kLowLevelViews = 4;  // front, left, back, right: one low-level call each

bool callsAModel(const std::string& provider) {
  return provider == "openai" || provider == "gemini" || provider == "replay";
}

// The estimate printed before a run starts (and by --dry-run): 4 low-level calls per location whose
// provider calls a model, tokens as estimateCost counts them (prompt bytes / 4, images by tiles),
// output tokens at llm.low.max_tokens, priced from llm.prices. The PathAgent is never asked.
json costEstimate(const executive::AonavConfig& c, size_t locations, size_t instruction_bytes) {
  json out = {{"locations", locations}, {"low_provider", c.low.provider}};
  long calls = 0, input = 0, output = 0;
  if (callsAModel(c.low.provider)) {
    calls = static_cast<long>(locations) * kLowLevelViews;
    const size_t text = c.prompts.low_system.size() + c.prompts.low_user.size() + instruction_bytes +
                        static_cast<size_t>(c.markers.max_markers) * 4;
    input = calls * (evaluation::approximateTextTokens(text) + evaluation::approximateImageTokens(c.sim.view_size));
    output = calls * c.low.http.max_tokens;
  }
  out["calls_max"] = calls;
  out["calls_max_with_retries"] = 2 * calls;
  out["input_tokens"] = input;
  out["output_tokens_max"] = output;
  const auto price = c.low.http.prices.find(c.low.http.model);
  if (calls == 0) {
    out["cost_usd_max"] = 0.0;
  } else if (price == c.low.http.prices.end()) {
    out["cost_usd_max"] = json();
    out["note"] = "no price for model " + c.low.http.model + " in llm.prices";
  } else {
    out["cost_usd_max"] = (static_cast<double>(input) * price->second.input_per_mtok +
                           static_cast<double>(output) * price->second.output_per_mtok) / 1e6;
  }
  out["rule"] = "4 low-level calls per location to label (its front, left, back and right views); the PathAgent is "
                "not asked; tokens as aonav run --dry-run counts them; cassette replays cost nothing";
  return out;
}

void progress(size_t k, size_t total, const std::string& id, size_t usable, size_t candidates, double elapsed,
              bool tty) {
  const double eta = elapsed / static_cast<double>(k + 1) * static_cast<double>(total - k - 1);
  std::ostringstream line;
  line << "[" << k + 1 << "/" << total << "] location " << id << ": " << usable << "/" << candidates
       << " waypoints pass the safety layer, ETA " << std::fixed << std::setprecision(0) << eta << " s";
  if (tty) {
    const int width = 30;
    const int filled = static_cast<int>(width * (k + 1) / total);
    std::cerr << "\r[" << std::string(static_cast<size_t>(filled), '#')
              << std::string(static_cast<size_t>(width - filled), ' ') << "] " << line.str() << std::flush;
  } else {
    std::cerr << line.str() << "\n";
  }
}

// What a scene's labels are made from besides the configuration: the mesh file's bytes (SHA-256;
// the id of a builtin scene) and the scale and up axis it is loaded with. A rerun over a changed
// file is refused as a resumed aonav run is (run_setup.hpp).
json sceneSetup(const LabelScene& s, const executive::AonavConfig& config) {
  const sim::MeshLoadParams load = executive::sceneLoadFor(config, s.scene_id);
  const sim::SceneFrame frame = sim::sceneFrameOf(s.source, load);
  const std::string sha256 =
      sim::parseBuiltinScene(s.source) ? s.source : evaluation::sha256OfFile(s.source, load.max_file_bytes, "sim.max_mesh_bytes");
  return {{"scene_sha256", sha256}, {"scale", frame.scale}, {"up", frame.up}};
}

// What one invocation labelled, over all its scenes.
struct LabelTally {
  size_t labelled = 0, position = 0, total = 0;
  double spent = 0.0;
  std::map<std::string, size_t> verdicts = {{"free", 0}, {"repaired", 0}, {"rejected", 0}};
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
};


// Labels the locations `todo` of one scene, appending one fsynced record per location to its labels.jsonl.
void labelScene(const std::shared_ptr<const sim::Scene>& scene, const LabelScene& where,
                const std::vector<AgentPose>& poses, const std::vector<size_t>& todo,
                const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                const PseudolabelsOptions& o, evaluation::CostBudget& budget, LabelTally& tally) {
  const std::string records_file = (fs::path(where.folder) / "labels.jsonl").string();
  executive::Components parts = evaluation::makeComponents(config, secrets, scene.get(), std::nullopt);
  const bool tty = ::isatty(::fileno(stderr)) != 0;
  for (const size_t i : todo) {
    if (i >= poses.size()) {  // never: locationsFor returns --locations poses or throws
      throw InvalidArgument((fs::path(where.folder) / "locations.json").string() + ": no pose for location " +
                            distill::locationId(i));
    }
    if (!budget.admit()) break;  // llm.budget_usd: the finished records stay
    const std::string id = distill::locationId(i);
    json record = distill::labelLocation(*scene, where.source, where.scene_id, poses, i, config, parts, o.instruction);
    (void)evaluation::dumpAnswer(record);  // throws naming the field of a non-finite number (it would be written as null)
    appendFileDurably(records_file, record.dump() + "\n");  // the commit: one fsynced line per location
    size_t usable = 0;
    for (const json& w : record["waypoints"]) {
      ++tally.verdicts[w["verdict"].get<std::string>()];
      usable += w["verdict"] != "rejected";
    }
    budget.charge(record["cost"]["cost"].get<double>());
    tally.spent += record["cost"]["cost"].get<double>();
    ++tally.labelled;
    progress(tally.position++, tally.total, where.rel.empty() ? id : where.rel + " " + id, usable,
             record["waypoints"].size(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - tally.t0).count(), tty);
  }
}

std::string recordsFile(const LabelScene& s) { return (fs::path(s.folder) / "labels.jsonl").string(); }

// How many of a scene's share the records already hold (ids are the zero-padded location index).
size_t doneOfShare(const sim::ShardShare& share, const std::map<std::string, json>& done) {
  size_t n = 0;
  for (const auto& entry : done) {
    const std::string& id = entry.first;
    if (id.empty() || id.size() > 18 || id.find_first_not_of("0123456789") != std::string::npos) continue;
    const size_t i = static_cast<size_t>(std::stoull(id));
    n += share.contains(i) && distill::locationId(i) == id;
  }
  return n;
}

// Quoted (JSON is YAML): a path is text, whatever characters it holds.
std::string quotedPath(const char* option, const std::string& path) {
  try {
    return json(path).dump();
  } catch (const json::exception&) {
    throw InvalidArgument(std::string(option) + ": the path is not valid UTF-8 text");
  }
}

// The configuration labels are made with: `sets` (the options' --set keys, --scene and --scenes-dir
// already added) and the labelling keys.
executive::AonavConfig labellingConfig(const PseudolabelsOptions& o, std::vector<std::string> sets) {
  // Labels are the safety layer's: every candidate is validated and repaired (safety.mode repair);
  // the PathAgent is not part of labelling, so it never costs anything (heuristic).
  sets.push_back("safety.mode=repair");
  sets.push_back("llm.high.provider=heuristic");
  executive::AonavConfig config = executive::loadConfig(o.config_file, sets);
  if (callsAModel(config.low.provider) && config.cassette_mode == "off") {
    sets.push_back("llm.cassette.mode=replay_or_record");  // as aonav run: a resumed run asks nothing twice
    config = executive::loadConfig(o.config_file, sets);
  }
  return config;
}

// One labelling invocation: its configuration, scenes, shard and the export it gathers.
struct LabellingRun {
  LabellingRun(const PseudolabelsOptions& options, executive::AonavConfig configuration,
               const executive::SecretLookup& secret_lookup)
      : o(options), config(std::move(configuration)), secrets(secret_lookup) {}
  const PseudolabelsOptions& o;
  executive::AonavConfig config;
  const executive::SecretLookup& secrets;
  bool multi = false;
  std::string dataset;  ///< datasetFolder(--scenes-dir); "" for --scene
  sim::LabelLocationParams params;
  std::vector<LabelScene> scenes;
  std::vector<sim::ShardShare> assigned;  ///< per scene: this shard's locations
  std::shared_ptr<const sim::Scene> single;  ///< --scene: loaded before anything else
  std::map<size_t, json> scene_setups;  ///< by scene index: sceneSetup now, of scenes with locations.json
  fs::path export_dir;
  distill::ExportRows rows;
  double export_seconds = 0.0;

  // A scene dataset's meshes are loaded one at a time, as they are labelled.
  std::shared_ptr<const sim::Scene> load(const LabelScene& s) const {
    if (!multi) return single;
    std::cerr << "aonav pseudolabels: loading " << s.source << "\n";
    return sim::Scene::load(s.source, executive::sceneLoadFor(config, s.scene_id));
  }
  size_t countTodo() const {
    size_t todo = 0;
    for (size_t s = 0; s < scenes.size(); ++s) {
      const auto done = distill::readRecords(recordsFile(scenes[s]), nullptr);
      todo += assigned[s].count() - doneOfShare(assigned[s], done);
    }
    return todo;
  }
  void exportOf(const sim::Scene& scene, const LabelScene& s, const std::map<std::string, json>& records) {
    const auto t = std::chrono::steady_clock::now();
    distill::exportScene(records, scene, s.rel, config.sim, o.views, export_dir, rows, std::cerr);
    export_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
};

// The scenes of the run and this shard's (scene, location) pairs: whole scenes per shard when there
// are at least as many scenes as shards (each scene loaded by one shard), else locations dealt
// round-robin, as aonav run deals episodes (one scene: locations i, i + N, ...). Computed per scene
// (sim::shardEqualScenes), never listed: 300 meshes x 10^6 locations would be gigabytes as a list
// (issue 27 item 4).
void planScenes(LabellingRun& run) {
  const PseudolabelsOptions& o = run.o;
  size_t shard = 0, shards = 1;
  if (!o.shard.empty()) std::tie(shard, shards) = evaluation::parseShard(o.shard);
  run.params.count = o.locations;
  run.params.seed = o.seed;
  run.params.min_spacing = o.min_spacing;
  run.params.headings = o.headings;
  run.params.validate();
  if (run.multi) {
    run.scenes = distill::scenesUnder(run.dataset, o.out);
  } else {
    LabelScene one;
    one.source = one.scene_id = one.real = run.config.scene;
    one.folder = o.out;
    run.scenes.push_back(std::move(one));
  }
  const size_t per_scene = static_cast<size_t>(run.params.count);
  std::vector<std::string> scene_keys;
  for (const LabelScene& s : run.scenes) scene_keys.push_back(s.rel);
  run.assigned = sim::shardEqualScenes(scene_keys, per_scene, shard, shards);
  // One scene: loaded first, so that a bad --scene is refused by the dry run too, before anything is
  // written.
  if (!run.multi) {
    run.single = sim::Scene::load(run.config.scene, executive::sceneLoadFor(run.config, run.config.scene));
  }
}

// The aonav builds that made the folder's records (OUT/builds.json; none before it was kept): another
// build may label otherwise under the same keys, so its records are resumed only with
// --resume-other-build, said on stderr. Returns the saved list (it only grows, so a later rerun
// still sees them).
json checkBuilds(const PseudolabelsOptions& o, bool has_records) {
  const std::string builds_file = (fs::path(o.out) / "builds.json").string();
  std::error_code ec;
  json builds = json::array();
  if (fs::is_regular_file(builds_file, ec)) {
    const json saved = distill::readSmallJson(builds_file);
    if (!saved.is_object() || !saved.contains("aonav_versions") || !saved["aonav_versions"].is_array()) {
      throw InvalidArgument(builds_file + ": not a builds file written by aonav pseudolabels (aonav_versions)");
    }
    builds = saved["aonav_versions"];
  }
  if (!has_records || o.export_only) return builds;  // an export labels nothing: it neither needs nor adds a build
  std::vector<std::string> others;
  if (builds.empty()) others.push_back("one from before builds were recorded");
  for (const json& b : builds) {
    if (!b.is_string()) throw InvalidArgument(builds_file + ": aonav_versions holds " + b.dump() + ", not a version");
    if (b.get<std::string>() != evaluation::aonavVersion()) others.push_back(b.get<std::string>());
  }
  if (others.empty()) return builds;
  std::string named;
  for (const std::string& b : others) named += (named.empty() ? "" : ", ") + b;
  if (!o.resume_other_build) {
    throw InvalidArgument(o.out + ": its labels were made by another aonav build (" + shortPrefix(named, 300) +
                          ") than this one (" + evaluation::aonavVersion() +
                          "), which may label otherwise under the same keys; give --resume-other-build to add "
                          "this build's labels to them, or label into a new --out");
  }
  std::cerr << "aonav pseudolabels: " << o.out << ": its labels were made by another aonav build ("
            << shortPrefix(named, 300) << ") than this one (" << evaluation::aonavVersion()
            << "); resumed as --resume-other-build asks: a behaviour change without a configuration key is not "
               "detected\n";
  return builds;
}

// The folder's records were made with its config.yaml: a rerun with another configuration (a
// --set, --config, --scene or --scenes-dir that differs) would mix labels of two setups and
// overwrite the record of the first, so it is refused. Compared key by key, as aonav run compares
// a resumed folder's setup (run_setup.hpp): the message names every key that differs.
void checkConfiguration(const PseudolabelsOptions& o, const std::string& config_file, const std::string& config_text) {
  std::set<std::string> one_sided;  // keys another aonav build added or removed: not compared
  const std::vector<std::string> differences = evaluation::setupDifferences(
      evaluation::configSetupOfYaml(readTextFile(config_file, 1 << 20, "the size of a configuration"), config_file),
      evaluation::configSetupOfYaml(config_text, "this run's configuration"), &one_sided);
  for (const std::string& key : one_sided) {
    std::cerr << "aonav pseudolabels: " << config_file << ": " << key
              << " is in only one of the two configurations (another aonav build's); not compared\n";
  }
  if (!differences.empty()) {
    std::string named;
    for (size_t i = 0; i < differences.size() && i < 12; ++i) named += (i ? "; " : "") + differences[i];
    if (differences.size() > 12) named += "; and " + std::to_string(differences.size() - 12) + " more";
    throw InvalidArgument(config_file + ": the labels in " + o.out +
                          " were made with another configuration (a --set, --config, --scene or --scenes-dir "
                          "differs: " + named + "); repeat the first run's options or label into a new --out");
  }
}

// Every scene whose locations were sampled here is checked before any is labelled: a mesh whose
// bytes (or scale, up) changed refuses the run before scenes ahead of it spend model calls.
void checkSceneSetups(LabellingRun& run) {
  std::error_code ec;
  for (size_t k = 0; k < run.scenes.size(); ++k) {
    const std::string file = (fs::path(run.scenes[k].folder) / "locations.json").string();
    if (!fs::is_regular_file(file, ec)) continue;
    json now;
    try {
      now = sceneSetup(run.scenes[k], run.config);
    } catch (const InvalidArgument&) {
      continue;  // a mesh that cannot be read fails its scene in the loop, as before
    }
    const json saved = distill::readSmallJson(file);
    if (!saved.is_object()) throw InvalidArgument(file + ": not a locations file written by aonav pseudolabels");
    for (const auto& [key, value] : now.items()) {
      if (saved.contains(key) && saved[key] != value) {
        throw InvalidArgument(file + ": " + key + " = " + saved[key].dump() + ", but this run asks " + value.dump() +
                              "; give another --out or the same options (no scene was labelled)");
      }
    }
    run.scene_setups.emplace(k, std::move(now));
  }
}

// The folder's setup against this run's (builds, configuration, scene list, scenes), refused before
// anything is labelled; then config.yaml and builds.json as this run leaves them.
void checkFolder(LabellingRun& run) {
  const PseudolabelsOptions& o = run.o;
  const std::string config_file = (fs::path(o.out) / "config.yaml").string();
  const std::string config_text = evaluation::redactedConfigYaml(run.config, run.secrets) + "\n";  // compared as written
  std::error_code ec;
  bool has_records = false;
  for (const LabelScene& s : run.scenes) {
    has_records = has_records || (fs::is_regular_file(recordsFile(s), ec) && fs::file_size(recordsFile(s), ec) > 0);
  }
  json builds = checkBuilds(o, has_records);
  const bool config_kept = fs::is_regular_file(config_file, ec) && has_records;
  if (config_kept) checkConfiguration(o, config_file, config_text);
  if (run.multi) distill::checkSceneList(run.scenes, run.dataset, o.out);
  checkSceneSetups(run);
  // A config.yaml the records were compared with stays the first run's (a key only one side had
  // is then named again by the next rerun, not absorbed).
  if (!config_kept) writeTextFileAtomic(config_file, config_text);
  if (!o.export_only) {
    if (std::find(builds.begin(), builds.end(), json(evaluation::aonavVersion())) == builds.end()) builds.push_back(evaluation::aonavVersion());
    writeTextFileAtomic((fs::path(o.out) / "builds.json").string(), json{{"aonav_versions", builds}}.dump() + "\n");
  }
}

// --export-only: the folder's records exported again, nothing labelled.
json exportOnly(LabellingRun& run) {
  size_t records = 0;
  std::vector<std::string> failed;
  for (const LabelScene& s : run.scenes) {
    const auto records_of_scene = distill::readRecords(recordsFile(s), &std::cerr);
    if (records_of_scene.empty()) continue;
    std::shared_ptr<const sim::Scene> scene;
    try {
      scene = run.load(s);
    } catch (const InvalidArgument& e) {
      if (!run.multi) throw;
      failed.push_back(s.rel + ": " + e.what());
      std::cerr << "aonav pseudolabels: scene " << s.rel << " failed: " << e.what() << "\n";
      continue;
    }
    run.exportOf(*scene, s, records_of_scene);
    records += records_of_scene.size();
  }
  if (!failed.empty()) {  // the export would drop that scene's records: the previous one is kept
    throw InvalidArgument(std::to_string(failed.size()) + " scene(s) with records could not be loaded, so the export "
                          "was not written (the previous one is left as it was); the first, " +
                          shortPrefix(failed.front(), 300));
  }
  const json exported = distill::writeExport(run.rows, run.export_dir, run.o.views, run.export_seconds);
  return {{"out", run.o.out}, {"records", records}, {"scenes", run.scenes.size()}, {"export", exported}};
}

// What the scenes of a labelling run came to, for the answer.
struct SceneResults {
  size_t records = 0, missing = 0;
  json per_scene = json::array();
  std::vector<std::string> failed;               // "REL: why" of each scene of a dataset that could not be labelled
  std::vector<std::string> failed_with_records;  // of those, the ones with records in this folder
};

// Labels scene k's share of locations not yet in its records and exports its records.
void labelAndExportScene(LabellingRun& run, size_t k, evaluation::CostBudget& budget, LabelTally& tally, SceneResults& results) {
  const LabelScene& s = run.scenes[k];
  const sim::ShardShare& share = run.assigned[k];
  const std::string file = recordsFile(s);
  const auto before = distill::readRecords(file, &std::cerr);
  std::vector<size_t> todo;
  for (size_t i = share.first; i < share.end; i += share.step) {
    if (!before.count(distill::locationId(i))) todo.push_back(i);
  }
  if (before.empty() && (todo.empty() || budget.stopped())) {
    results.missing += todo.size();
    return;  // nothing of this scene is in this folder, nor will be now: not loaded
  }
  json scene_answer = {{"scene", s.rel}};
  // A scene of a dataset that cannot be loaded, or cannot hold the locations, does not stop the
  // others: the run ends with exit 2 naming it, and a rerun tries it again. Everything else (the
  // provider, the disk, the folder's files, the configuration) stops the run at once, as for one scene.
  auto sceneFailed = [&](const std::exception& e) {
    results.failed.push_back(s.rel + ": " + e.what());
    if (!before.empty()) results.failed_with_records.push_back(s.rel);
    std::cerr << "aonav pseudolabels: scene " << s.rel << " failed: " << e.what() << "; the other scenes go on\n";
    scene_answer["status"] = "error";
    scene_answer["error"] = e.what();
  };
  std::shared_ptr<const sim::Scene> loaded, scene;  // scene: loaded and holding its locations
  std::vector<AgentPose> poses;
  try {
    loaded = run.load(s);
  } catch (const InvalidArgument& e) {
    if (!run.multi) throw;
    sceneFailed(e);
  }
  if (loaded) {
    createFolders(s.folder);
    try {
      poses = distill::locationsFor(*loaded, s.source, run.params, s.folder,
                                    run.scene_setups.count(k) ? run.scene_setups.at(k) : sceneSetup(s, run.config));
      scene = loaded;
    } catch (const distill::SceneCannotHoldLocations& e) {
      if (!run.multi) throw;
      sceneFailed(e);
    }
  }
  if (scene) {
    labelScene(scene, s, poses, todo, run.config, run.secrets, run.o, budget, tally);
  } else {
    tally.total -= std::min(tally.total, todo.size());
  }
  const auto after = distill::readRecords(file, nullptr);
  if (scene) run.exportOf(*scene, s, after);
  results.records += after.size();
  const size_t scene_missing = share.count() - doneOfShare(share, after);
  results.missing += scene_missing;
  if (run.multi) {
    scene_answer["records"] = after.size();
    scene_answer["locations_not_labelled"] = scene_missing;
    if (!scene_answer.contains("status")) scene_answer["status"] = "ok";
    results.per_scene.push_back(std::move(scene_answer));
  }
}

// Labels every scene's missing locations of this shard, exports, and answers.
PseudolabelsReport labelAll(LabellingRun& run) {
  const PseudolabelsOptions& o = run.o;
  const executive::AonavConfig& config = run.config;
  for (const LabelScene& s : run.scenes) {
    const std::string file = recordsFile(s);
    if (const std::uint64_t cut = truncateTornLastLine(file); cut > 0) {
      std::cerr << file << ": cut away a torn last line (" << cut
                << " bytes without a newline, left by an interrupted run); its location is labelled again\n";
    }
  }
  LabelTally tally;
  tally.total = run.countTodo();
  const json estimate = costEstimate(config, tally.total, o.instruction.size());
  std::cerr << "aonav pseudolabels: " << tally.total << " location(s) to label in "
            << (run.multi ? std::to_string(run.scenes.size()) + " scene(s) under " + run.dataset : config.scene)
            << "; estimate: " << estimate["calls_max"] << " model call(s), at most " << estimate["cost_usd_max"].dump()
            << " USD (" << config.low.provider << " low level)\n";
  const json one = costEstimate(config, 1, o.instruction.size())["cost_usd_max"];
  evaluation::CostBudget budget(config.budget_usd, one.is_number() ? one.get<double>() : 0.0);
  SceneResults results;
  for (size_t k = 0; k < run.scenes.size(); ++k) labelAndExportScene(run, k, budget, tally, results);
  if (::isatty(::fileno(stderr)) != 0 && tally.labelled > 0) std::cerr << "\n";
  // An export without a scene whose records are in the folder would silently drop them: the
  // previous export is kept instead, and the answer says why.
  const json exported = results.failed_with_records.empty()
                            ? distill::writeExport(run.rows, run.export_dir, o.views, run.export_seconds)
                            : json{{"written", false},
                                   {"why", "scene(s) with records could not be loaded: " +
                                               shortPrefix(results.failed_with_records.front(), 200) +
                                               "; the previous export is left as it was"}};
  json answer = {{"out", o.out}, {"scene", run.multi ? json() : json(config.scene)},
                 {"labelled_now", tally.labelled}, {"records", results.records},
                 {"locations_not_labelled", results.missing}, {"verdicts_now", tally.verdicts},
                 {"spent_usd", tally.spent}, {"budget", budget.toJson()}, {"estimate", estimate},
                 {"export", exported}};
  if (run.multi) {
    answer["scenes_dir"] = run.dataset;
    answer["scenes"] = results.per_scene;
  } else {
    answer["labels"] = recordsFile(run.scenes.front());
  }
  if (run.multi) answer["scenes_failed"] = results.failed.size();
  answer["policy"] = evaluation::policyJson(config.validator);
  answer["safe_labels"] = distill::labelGuarantee();
  PseudolabelsReport report{answer, ""};
  const std::vector<std::string>& failed = results.failed;
  if (!failed.empty()) {
    const bool none = failed.size() == run.scenes.size();
    report.failure = (std::to_string(failed.size()) + " of " + std::to_string(run.scenes.size()) +
                          " scene(s) under " + run.dataset +
                          " could not be labelled (\"status\": \"error\" in the answer's scenes; " +
                          (none ? std::string("no scene ran") : std::string("the others ran and their labels are written")) +
                          "; a rerun tries them again; to leave a scene out, give a folder of links to the others); "
                          "the first, " + shortPrefix(failed.front(), 300));
  }
  return report;
}

}  // namespace

PseudolabelsReport runPseudolabels(const PseudolabelsOptions& o, const executive::SecretLookup& secrets) {
  std::vector<std::string> sets = o.sets;
  const bool multi = o.scenes_dir_given;
  if (multi && o.scenes_dir.empty()) throw InvalidArgument("--scenes-dir: an empty value; give the dataset folder");
  if (!o.scene.empty() && multi) {
    throw InvalidArgument("give --scene (one scene) or --scenes-dir (every mesh under a folder), not both");
  }
  if (!o.scene.empty()) sets.push_back("sim.scene=" + quotedPath("--scene", o.scene));
  if (!o.evaluate.empty()) {
    const executive::AonavConfig config = executive::loadConfig(o.config_file, sets);
    return {distill::evaluateLabels(o.evaluate, o.reference, config, std::cerr), ""};
  }
  if (o.views != 0 && o.views != 12) throwInvalid("--views", o.views, "must be 0 (no images) or 12 (ETPNav's input)");
  const std::string dataset = multi ? distill::datasetFolder(o.scenes_dir) : std::string();
  if (multi) sets.push_back("sim.scenes_dir=" + quotedPath("--scenes-dir", dataset));
  LabellingRun run(o, labellingConfig(o, sets), secrets);
  run.multi = multi;
  run.dataset = dataset;
  planScenes(run);
  if (o.dry_run) {
    json estimate = costEstimate(run.config, run.countTodo(), o.instruction.size());
    estimate["dry_run"] = true;
    estimate["scenes"] = run.scenes.size();
    if (multi) estimate["meshes_loaded"] = false;  // a dry run lists a dataset's meshes, it does not load them
    return {estimate, ""};
  }
  const evaluation::FolderLock lock(o.out);
  if (run.config.cassette_mode != "off" && fs::path(run.config.cassette_path).is_relative()) {
    run.config.cassette_path = (fs::path(o.out) / run.config.cassette_path).string();
  }
  checkFolder(run);
  run.export_dir = fs::path(o.out) / "export";
  if (o.export_only) return {exportOnly(run), ""};
  return labelAll(run);
}

}  // namespace aonav::distill
