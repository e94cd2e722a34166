// SPDX-License-Identifier: Apache-2.0
// The plan of `aonav safety-cost`: its options checked, its scenes and their episodes, its units
// (each (scene, arm) a child `aonav run`) and the refusal of a folder run with other settings.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "aonav/common/errors.hpp"
#include "aonav/common/output_paths.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/arm_runner.hpp"
#include "aonav/evaluation/run_split.hpp"
#include "safety_cost_parts.hpp"

namespace aonav::evaluation::internal {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kKnownArms = {"off", "check", "repair", "oracle"};
// Keys the command sets itself for every unit: a --set of one would make the arms disagree with the plan.
const std::map<std::string, std::string> kOwnKeys = {{"sim.scene", "--apartments / --first-apartment / --home"},
                                                     {"sim.scale", "--home-scale"},
                                                     {"run.episodes", "--episodes-per-scene / --home-episodes"},
                                                     {"run.min_geodesic", "--min-geodesic"},
                                                     {"safety.mode", "--arms"}};

std::string number(double value) {
  char buffer[64];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return error == std::errc() ? std::string(buffer, end) : std::to_string(value);
}

}  // namespace

std::vector<std::string> parseArms(const std::string& text) {
  std::vector<std::string> arms;
  std::stringstream in(text);
  for (std::string arm; std::getline(in, arm, ',');) {
    if (std::find(kKnownArms.begin(), kKnownArms.end(), arm) == kKnownArms.end()) {
      throwInvalid("--arms", text, "arm \"" + shortPrefix(arm, 20) + "\" is not off, check, repair or oracle");
    }
    if (std::find(arms.begin(), arms.end(), arm) != arms.end()) throwInvalid("--arms", text, "arm " + arm + " twice");
    arms.push_back(arm);
  }
  if (arms.empty()) throwInvalid("--arms", text, "no arms");
  return arms;
}

std::vector<PlannedScene> planScenes(const SafetyCostOptions& o) {
  std::vector<PlannedScene> scenes;
  if (!o.home.empty()) {
    // Absolute, so every unit resolves it (its episodes' scene_id names it) from any folder.
    const std::string source = fs::absolute(o.home).lexically_normal().string();
    scenes.push_back({fs::path(source).stem().string(), source, o.home_scale, o.home_seed, o.home_episodes});
  }
  for (int k = o.first_apartment; k < o.first_apartment + o.apartments; ++k) {
    scenes.push_back({"builtin_" + std::to_string(k), "builtin:" + std::to_string(k), 0, k, o.episodes_per_scene});
  }
  // Each name is a folder under OUT/scenes: the mesh's must be a plain file name, and one name
  // shared by two scenes (a mesh named builtin_1.ply) would run both into one folder.
  if (!o.home.empty()) {
    requireFileNameComponent(scenes.front().name, "--home " + shortPrefix(o.home, 200) + ": its scene name");
    for (size_t i = 1; i < scenes.size(); ++i) {
      if (scenes[i].name == scenes.front().name) {
        throwInvalid("--home", shortPrefix(o.home, 200), "its scene name " + scenes.front().name + " is also " +
                                                             scenes[i].source + "'s folder name; rename the mesh");
      }
    }
  }
  return scenes;
}

// Every option checked before anything is written; the message names the option and its value.
void validate(const SafetyCostOptions& o) {
  parseArms(o.arms);
  if (o.apartments < 1 || o.apartments > 1000) throwInvalid("--apartments", o.apartments, "expected 1 to 1000");
  if (o.first_apartment < 0 || o.first_apartment > 100000000) {
    throwInvalid("--first-apartment", o.first_apartment, "expected 0 to 100000000");
  }
  if (o.episodes_per_scene < 1 || o.episodes_per_scene > 100000) {
    throwInvalid("--episodes-per-scene", o.episodes_per_scene, "expected 1 to 100000");
  }
  if (o.home_episodes < 1 || o.home_episodes > 100000) throwInvalid("--home-episodes", o.home_episodes, "expected 1 to 100000");
  if (!(o.home_scale > 0) || !std::isfinite(o.home_scale)) throwInvalid("--home-scale", o.home_scale, "expected > 0");
  if (o.home_seed < 0) throwInvalid("--home-seed", o.home_seed, "expected >= 0");
  if (!(o.min_geodesic >= 0) || !std::isfinite(o.min_geodesic)) throwInvalid("--min-geodesic", o.min_geodesic, "expected >= 0");
  if (!o.home.empty()) {
    std::error_code error;
    if (!fs::is_regular_file(o.home, error)) throwInvalid("--home", o.home, "no such mesh file");
  }
  if (o.jobs < 1 || o.jobs > 256) throwInvalid("--jobs", o.jobs, "expected 1 to 256");
  if (o.dry_run && o.report_only) throw InvalidArgument("--dry-run and --report-only: give one of them");
  for (const std::string& set : o.sets) {
    const auto own = kOwnKeys.find(set.substr(0, set.find('=')));
    if (own != kOwnKeys.end()) throwInvalid("--set", set, "safety-cost sets " + own->first + " itself: use " + own->second);
  }
  if (!o.config_file.empty() && !fs::is_regular_file(o.config_file)) throwInvalid("--config", o.config_file, "no such file");
}

// The --set values of a scene's units: the demo's proposers, the scene's seed, the user's sets
// (which override both), then the scene.
std::vector<std::string> sceneSets(const SafetyCostOptions& o, const PlannedScene& s) {
  std::vector<std::string> sets = {"llm.high.provider=oracle", "run.seed=" + std::to_string(s.seed)};
  sets.insert(sets.end(), o.sets.begin(), o.sets.end());
  sets.push_back("run.min_geodesic=" + number(o.min_geodesic));
  sets.push_back("sim.scene=" + s.source);
  if (s.scale > 0) sets.push_back("sim.scale=" + number(s.scale));
  return sets;
}

fs::path sceneFolder(const std::string& out, const std::string& name) { return fs::path(out) / "scenes" / name; }

// Per episode, a Home_env episode took about nine times an apartment's (measured, see apps/README.md);
// any mesh is taken to be as heavy.
double sceneWeight(const PlannedScene& s) { return s.source.rfind("builtin:", 0) != 0 ? 9.0 : 1.0; }

std::vector<Unit> planUnits(const SafetyCostOptions& o, const std::vector<PlannedScene>& scenes,
                            const std::vector<std::string>& arms) {
  const fs::path out = fs::absolute(o.out).lexically_normal();
  std::vector<Unit> units;
  for (size_t i = 0; i < scenes.size(); ++i) {
    const fs::path folder = sceneFolder(out.string(), scenes[i].name);
    for (const std::string& arm : arms) {
      Unit u;
      u.scene = i;
      u.arm = arm;
      u.cost = scenes[i].episodes * sceneWeight(scenes[i]);
      u.out = (folder / arm).string();
      u.log = (folder / (arm + ".log")).string();
      u.argv = {"aonav", "run", "--safety", arm, "--episodes", (folder / "episodes.json.gz").string(), "--out", u.out};
      if (!o.config_file.empty()) u.argv.insert(u.argv.end(), {"--config", fs::absolute(o.config_file).string()});
      for (const std::string& set : sceneSets(o, scenes[i])) u.argv.insert(u.argv.end(), {"--set", set});
      units.push_back(std::move(u));
    }
  }
  std::stable_sort(units.begin(), units.end(), [](const Unit& a, const Unit& b) { return a.cost > b.cost; });
  return units;
}

json planJson(const SafetyCostOptions& o, const std::vector<PlannedScene>& scenes, const std::vector<std::string>& arms,
              const std::vector<Unit>& units) {
  json scene_list = json::array();
  int total = 0;
  for (const PlannedScene& s : scenes) {
    const fs::path folder = sceneFolder(o.out, s.name);
    scene_list.push_back({{"name", s.name}, {"scene", s.source}, {"scale", s.scale > 0 ? json(s.scale) : json()},
                          {"seed", s.seed}, {"episodes", s.episodes},
                          {"episodes_file", (folder / "episodes.json.gz").string()}});
    total += s.episodes;
  }
  json unit_list = json::array();
  for (const Unit& u : units) {
    unit_list.push_back({{"scene", scenes[u.scene].name}, {"arm", u.arm}, {"out", u.out}, {"log", u.log},
                         {"argv", u.argv}, {"command", commandText(u.argv)}});
  }
  return {{"arms", arms}, {"scenes", scene_list}, {"episodes_per_arm", total}, {"jobs", o.jobs},
          {"config", o.config_file}, {"sets", o.sets}, {"units", unit_list}, {"command", thisCommandLine()},
          // What "aonav" in the units' commands is: this binary (they run as /proc/self/exe).
          {"binary", fs::read_symlink("/proc/self/exe").string()}};
}

// Each scene's episodes, generated once (saved as out/scenes/NAME/episodes.json.gz with its _gt file)
// or read back on a rerun; the plan gets the number really there.
void prepareEpisodes(const SafetyCostOptions& o, std::vector<PlannedScene>& scenes) {
  for (PlannedScene& s : scenes) {
    std::vector<std::string> sets = sceneSets(o, s);
    sets.push_back("run.episodes=" + std::to_string(s.episodes));
    const executive::AonavConfig config = executive::loadConfig(o.config_file, sets);
    const fs::path folder = sceneFolder(o.out, s.name);
    const std::string file = (folder / "episodes.json.gz").string();
    const bool existed = fs::is_regular_file(file);
    const auto t0 = std::chrono::steady_clock::now();
    const sim::EpisodeSet set = episodesFor(config, "", folder.string());
    if (existed) {
      for (const sim::Episode& e : set.episodes) {
        if (e.scene_id != s.source) {
          throw InvalidArgument(file + ": its episodes are of scene " + shortPrefix(e.scene_id) + ", not " + s.source +
                                "; give another --out or remove " + folder.string());
        }
      }
      if (static_cast<int>(set.episodes.size()) != s.episodes) {
        throw InvalidArgument(file + " holds " + std::to_string(set.episodes.size()) + " episodes, this run asks for " +
                              std::to_string(s.episodes) + "; give another --out or remove " + folder.string());
      }
    } else {
      std::cerr << "aonav safety-cost: generated " << set.episodes.size() << " episodes in " << s.source << " ("
                << std::fixed << std::setprecision(1) << secondsSince(t0) << " s) -> " << file << "\n";
      if (static_cast<int>(set.episodes.size()) < s.episodes) {
        std::cerr << "aonav safety-cost: warning: " << s.name << ": " << set.episodes.size() << " of " << s.episodes
                  << " episodes generated (the scene holds no more routes within run.min_geodesic .. "
                     "run.max_geodesic)\n";
      }
    }
    s.episodes = static_cast<int>(set.episodes.size());
  }
}

// A folder that already holds units run with other settings would be resumed into them: its rows
// would mix two configurations. Refused before anything is written (exit 2), naming the first unit
// whose command differs.
void refuseOtherSettings(const std::string& out, const std::vector<Unit>& units,
                         const std::vector<PlannedScene>& scenes) {
  const fs::path plan_file = fs::path(out) / "plan.json";
  if (!fs::is_regular_file(plan_file)) return;
  const json old = json::parse(readTextFile(plan_file.string()), nullptr, false);
  if (!old.is_object() || !old.contains("units") || !old["units"].is_array()) return;
  for (const Unit& u : units) {
    for (const json& v : old["units"]) {
      if (v.value("scene", "") != scenes[u.scene].name || v.value("arm", "") != u.arm || !v.contains("argv")) continue;
      if (v["argv"] != json(u.argv)) {
        throwInvalid("--out", out,
                     "holds unit " + scenes[u.scene].name + "/" + u.arm + " run with other settings (" +
                         plan_file.string() + "); rerun it with the same options, or use another --out");
      }
    }
  }
}

// The same units' commands can still run under another setup (a --config file or a --home mesh
// whose contents changed): each unit's folder is checked as its aonav run checks it, before
// plan.json is written, so the refusal names the keys that differ and nothing is started.
void refuseOtherSetups(const SafetyCostOptions& o, const executive::SecretLookup& secrets, const std::vector<Unit>& units,
                       const std::vector<PlannedScene>& scenes) {
  std::map<size_t, sim::EpisodeSet> episodes;  // by scene
  for (const Unit& u : units) {
    std::error_code error;
    if (!fs::exists(fs::path(u.out) / "results.jsonl", error)) continue;
    std::vector<std::string> sets = sceneSets(o, scenes[u.scene]);
    sets.push_back("safety.mode=" + u.arm);  // as the unit's --safety
    const executive::AonavConfig config = runConfig(o.config_file, sets);
    if (!episodes.count(u.scene)) {
      const std::string file = (sceneFolder(o.out, scenes[u.scene].name) / "episodes.json.gz").string();
      episodes.emplace(u.scene, sim::readEpisodes(file, config.max_episode_file_bytes));
    }
    try {
      requireSameSetup(config, secrets, episodes.at(u.scene), u.out, o.resume_other_build);
    } catch (const InvalidArgument& e) {
      throwInvalid("--out", o.out, "holds unit " + scenes[u.scene].name + "/" + u.arm +
                                       " run with other settings: " + e.what());
    }
  }
}


}  // namespace aonav::evaluation::internal
