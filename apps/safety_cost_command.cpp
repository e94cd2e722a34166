// SPDX-License-Identifier: Apache-2.0
// `aonav safety-cost` (issue 23): one command, every safety arm on the same generated episodes of
// several scenes, each (scene, arm) a child `aonav run` (so a rerun resumes where it stopped), at
// most --jobs at once; then one pooled report with paired bootstrap differences and the targets.
#include "safety_cost_command.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "aonav/common/errors.hpp"
#include "aonav/common/output_paths.hpp"
#include "aonav/common/text.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/evaluation/arm_runner.hpp"
#include "aonav/evaluation/arm_summary.hpp"
#include "aonav/evaluation/folder_lock.hpp"
#include "aonav/evaluation/result_rows.hpp"
#include "aonav/evaluation/run_split.hpp"
#include "json_output.hpp"

namespace aonav::apps {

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
const char* kFalseAlarmReasons[] = {"collision_near_surface", "collision", "unknown", "unsupported", "budget"};
const char* kPairedMetrics[] = {"sr", "spl", "osr", "ne", "ndtw", "collisions"};

std::string armLabel(const std::string& arm) { return arm == "oracle" ? kOracleArmLabel : arm; }

std::string number(double value) {
  char buffer[64];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return error == std::errc() ? std::string(buffer, end) : std::to_string(value);
}

std::string shellQuote(const std::string& word) {
  if (!word.empty() && word.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                              "_-./:=,+@%") == std::string::npos) {
    return word;
  }
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

std::string commandText(const std::vector<std::string>& argv) {
  std::string text;
  for (const std::string& word : argv) text += (text.empty() ? "" : " ") + shellQuote(word);
  return text;
}

// This process's command line, as typed (argv from /proc/self/cmdline).
std::string thisCommandLine() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> argv;
  for (std::string word; std::getline(in, word, '\0');) argv.push_back(word);
  return commandText(argv);
}

json loadAverage() {
  double load[3] = {0, 0, 0};
  if (::getloadavg(load, 3) != 3) return json();
  const auto round2 = [](double x) { return std::round(100.0 * x) / 100.0; };
  return {round2(load[0]), round2(load[1]), round2(load[2])};
}

std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

std::string utcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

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

// One scene of the benchmark: a generated apartment or the user's mesh.
struct PlannedScene {
  std::string name;    // folder under out/scenes
  std::string source;  // sim.scene
  double scale = 0;    // sim.scale, 0 = not set (builtin scenes ignore it)
  int seed = 1;        // run.seed of its episodes
  int episodes = 0;    // planned (after generation: generated)
};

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
  for (const std::string& set : o.config.sets) {
    const auto own = kOwnKeys.find(set.substr(0, set.find('=')));
    if (own != kOwnKeys.end()) throwInvalid("--set", set, "safety-cost sets " + own->first + " itself: use " + own->second);
  }
  if (!o.config.file.empty() && !fs::is_regular_file(o.config.file)) throwInvalid("--config", o.config.file, "no such file");
}

// The --set values of a scene's units: the demo's proposers, the scene's seed, the user's sets
// (which override both), then the scene.
std::vector<std::string> sceneSets(const SafetyCostOptions& o, const PlannedScene& s) {
  std::vector<std::string> sets = {"llm.high.provider=oracle", "run.seed=" + std::to_string(s.seed)};
  sets.insert(sets.end(), o.config.sets.begin(), o.config.sets.end());
  sets.push_back("run.min_geodesic=" + number(o.min_geodesic));
  sets.push_back("sim.scene=" + s.source);
  if (s.scale > 0) sets.push_back("sim.scale=" + number(s.scale));
  return sets;
}

fs::path sceneFolder(const std::string& out, const std::string& name) { return fs::path(out) / "scenes" / name; }

// One work unit: a scene's episodes under one arm, as a child `aonav run`.
struct Unit {
  size_t scene = 0;
  std::string arm;
  double cost = 0;  // relative, for the order (longest first)
  std::vector<std::string> argv;
  std::string out, log;
};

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
      if (!o.config.file.empty()) u.argv.insert(u.argv.end(), {"--config", fs::absolute(o.config.file).string()});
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
          {"config", o.config.file}, {"sets", o.config.sets}, {"units", unit_list}, {"command", thisCommandLine()},
          // What "aonav" in the units' commands is: this binary (they run as /proc/self/exe).
          {"binary", fs::read_symlink("/proc/self/exe").string()}};
}

// Each scene's episodes, generated once (saved as out/scenes/NAME/episodes.json.gz with its _gt file)
// or read back on a rerun; the plan gets the number really there.
void prepareEpisodes(const SafetyCostOptions& o, std::vector<PlannedScene>& scenes) {
  for (PlannedScene& s : scenes) {
    std::vector<std::string> sets = sceneSets(o, s);
    sets.push_back("run.episodes=" + std::to_string(s.episodes));
    const executive::AonavConfig config = executive::loadConfig(o.config.file, sets);
    const fs::path folder = sceneFolder(o.out, s.name);
    const std::string file = (folder / "episodes.json.gz").string();
    const bool existed = fs::is_regular_file(file);
    const auto t0 = std::chrono::steady_clock::now();
    const sim::EpisodeSet set = evaluation::episodesFor(config, "", folder.string());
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

struct UnitRun {
  int exit_code = -1;
  int signal = 0;
  double seconds = 0;
};

// Starts a unit: this very binary (/proc/self/exe, so a rebuild during the benchmark changes
// nothing), stdin /dev/null, stdout and stderr appended to its log. The child dies with us.
pid_t startUnit(const Unit& u) {
  std::ofstream(u.log, std::ios::app) << "=== " << utcNow() << " aonav safety-cost unit: " << commandText(u.argv)
                                      << " ===\n";
  const int log = ::open(u.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log < 0) throw InvalidArgument(u.log + ": cannot open the unit's log: " + std::strerror(errno));
  const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  std::vector<char*> argv;
  for (const std::string& word : u.argv) argv.push_back(const_cast<char*>(word.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    if (null >= 0) ::dup2(null, 0);
    ::dup2(log, 1);
    ::dup2(log, 2);
    ::execv("/proc/self/exe", argv.data());
    ::_exit(127);
  }
  const int error = errno;
  ::close(log);
  if (null >= 0) ::close(null);
  if (pid < 0) throw InvalidArgument(std::string("cannot start a unit (fork): ") + std::strerror(error));
  return pid;
}

// Runs the units, at most `jobs` at once, in order; progress on stderr.
std::vector<UnitRun> runUnits(const std::vector<Unit>& units, const std::vector<PlannedScene>& scenes, int jobs,
                              std::chrono::steady_clock::time_point t0) {
  std::vector<UnitRun> runs(units.size());
  std::map<pid_t, std::pair<size_t, std::chrono::steady_clock::time_point>> running;
  size_t next = 0, done = 0;
  auto name = [&](size_t i) { return scenes[units[i].scene].name + "/" + units[i].arm; };
  while (next < units.size() || !running.empty()) {
    while (next < units.size() && running.size() < static_cast<size_t>(jobs)) {
      running[startUnit(units[next])] = {next, std::chrono::steady_clock::now()};
      std::cerr << "aonav safety-cost: [" << std::fixed << std::setprecision(0) << secondsSince(t0) << " s] started "
                << name(next) << " (" << scenes[units[next].scene].episodes << " episodes; " << running.size()
                << " running, " << done << " of " << units.size() << " done)\n";
      ++next;
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw InvalidArgument(std::string("waiting for the units: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;  // not one of ours
    const size_t i = it->second.first;
    runs[i].seconds = secondsSince(it->second.second);
    if (WIFEXITED(status)) runs[i].exit_code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) runs[i].signal = WTERMSIG(status);
    running.erase(it);
    ++done;
    const bool ok = runs[i].exit_code == 0;
    std::cerr << "aonav safety-cost: [" << std::fixed << std::setprecision(0) << secondsSince(t0) << " s] "
              << (ok ? "finished " : "FAILED ") << name(i) << " in " << runs[i].seconds << " s"
              << (ok ? std::string()
                     : runs[i].signal ? ", killed by signal " + std::to_string(runs[i].signal)
                                      : ", exit " + std::to_string(runs[i].exit_code))
              << (ok ? std::string() : " (log: " + units[i].log + ")") << "; " << done << " of " << units.size()
              << " done\n";
  }
  return runs;
}

// ---- aggregation -------------------------------------------------------------------------------

// An arm's summary (summariseArm: means, counters, false alarms by reason, miss and no-usable rates)
// with its label and whether every planned episode has its row.
json armJson(const std::string& arm, const std::vector<const json*>& rows, int planned) {
  std::vector<json> copies;
  for (const json* row : rows) copies.push_back(*row);
  const evaluation::ArmSummary summary = evaluation::summariseArm(arm, copies);
  json out = toJson(summary);
  out["label"] = armLabel(arm);
  out["planned_episodes"] = planned;
  out["complete"] = static_cast<int>(rows.size()) == planned;
  out["false_alarms_total"] = summary.falseAlarms();
  return out;
}

// A rate of `a` that is not measured (null) when its denominator is 0: summariseArm says 0 there.
json measured(const json& a, const char* rate, const char* denominator) {
  return a[denominator].get<long>() > 0 ? a[rate] : json();
}


// (a, b) pairs reported as a − b: every arm − off, repair − oracle, check − oracle (those run).
std::vector<std::pair<std::string, std::string>> pairsOf(const std::vector<std::string>& arms) {
  const auto has = [&](const char* arm) { return std::find(arms.begin(), arms.end(), arm) != arms.end(); };
  std::vector<std::pair<std::string, std::string>> pairs;
  if (has("off")) {
    for (const std::string& arm : arms) {
      if (arm != "off") pairs.emplace_back(arm, "off");
    }
  }
  if (has("oracle") && has("repair")) pairs.emplace_back("repair", "oracle");
  if (has("oracle") && has("check")) pairs.emplace_back("check", "oracle");
  return pairs;
}

using RowsByKey = std::map<std::pair<std::string, std::string>, const json*>;  // (scene, episode_id)

json pairedJson(const RowsByKey& a, const RowsByKey& b) {
  json out = json::object();
  for (const char* metric : kPairedMetrics) {
    std::vector<double> d;
    for (const auto& [key, row] : a) {
      const auto other = b.find(key);
      if (other != b.end()) d.push_back((*row)["metrics"][metric].get<double>() - (*other->second)["metrics"][metric].get<double>());
    }
    out[metric] = evaluation::pairedDifference(d);
  }
  return out;
}

// One target of the "Done when": met, NOT met, or not measured (null).
json target(const std::string& what, const json& value, const json& met, const std::string& note = "") {
  json t = {{"target", what}, {"value", value}, {"met", met}};
  if (!note.empty()) t["note"] = note;
  return t;
}

json targetsFor(const std::string& arm, const json& arms, const json& paired) {
  json out = json::array();
  if (!arms.contains(arm)) return out;
  const json& a = arms[arm];
  if (arms.contains("off")) {
    const double sr = a["sr"].get<double>(), off = arms["off"]["sr"].get<double>();
    out.push_back(target(arm + " SR >= off SR", {{arm, sr}, {"off", off}}, sr >= off - 1e-12));
  } else {
    out.push_back(target(arm + " SR >= off SR", json(), json(), "off arm not run"));
  }
  const std::string key = arm + "_minus_oracle";
  if (paired.contains(key) && !paired[key]["spl"].is_null()) {
    const json& d = paired[key]["spl"];
    out.push_back(target(arm + " - oracle SPL >= -0.02", d, d["mean"].get<double>() >= -0.02,
                         "mean of paired differences; its 95 % interval is ci95"));
  } else {
    out.push_back(target(arm + " - oracle SPL >= -0.02", json(), json(), "oracle arm not run"));
  }
  const json false_alarms = measured(a, "false_alarm_rate", "truly_free_candidates");
  if (!false_alarms.is_null()) {
    out.push_back(target("false alarms <= 5 % of truly free raw candidates", false_alarms,
                         false_alarms.get<double>() <= 0.05 + 1e-12));
  } else {
    out.push_back(target("false alarms <= 5 % of truly free raw candidates", json(), json(),
                         "no truly free raw candidates counted"));
  }
  out.push_back(target("validator misses 0", a["validator_misses"], a["validator_misses"].get<long>() == 0));
  out.push_back(target("executed mesh contacts 0", a["contact_collisions"], a["contact_collisions"].get<long>() == 0));
  return out;
}

// ---- summary.md --------------------------------------------------------------------------------

std::string fixed(const json& value, int digits = 3) {
  if (value.is_null()) return "–";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << value.get<double>();
  return s.str();
}

std::string percent(const json& value) { return value.is_null() ? "–" : fixed(json(100.0 * value.get<double>()), 1) + " %"; }

std::string interval(const json& d, bool with_n = true) {
  if (d.is_null()) return "–";
  std::ostringstream s;
  s << std::showpos << std::fixed << std::setprecision(3) << d["mean"].get<double>() << " ["
    << d["ci95"][0].get<double>() << ", " << d["ci95"][1].get<double>() << "]" << std::noshowpos;
  if (with_n) s << " (n = " << d["episodes"].get<long>() << ")";
  return s.str();
}

std::string pooledTable(const json& summary) {
  std::ostringstream md;
  md << "| arm | episodes | SR | OSR | SPL | NE (m) | nDTW | collisions/ep | mesh contact | false-alarm rate "
        "| near surface | collision | unknown | unsupported | budget | miss rate | validator misses | no usable "
        "| step overhead (ms) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& arm : summary["arm_order"]) {
    const json& a = summary["arms"][arm.get<std::string>()];
    const bool free_counted = a["truly_free_candidates"].get<long>() > 0;
    md << "| " << a["label"].get<std::string>() << " | " << a["episodes"].get<long>()
       << (a["complete"].get<bool>() ? "" : " of " + std::to_string(a["planned_episodes"].get<long>())) << " | "
       << fixed(a["sr"]) << " | " << fixed(a["osr"]) << " | " << fixed(a["spl"]) << " | " << fixed(a["ne"]) << " | "
       << fixed(a["ndtw"]) << " | " << fixed(a["collisions_per_episode"]) << " | " << a["contact_collisions"].get<long>()
       << " | " << percent(measured(a, "false_alarm_rate", "truly_free_candidates"));
    for (const char* reason : kFalseAlarmReasons) {
      md << " | " << (free_counted ? percent(a["false_alarm_rate_by_reason"][reason]) : "–");
    }
    md << " | " << percent(measured(a, "miss_rate", "truly_colliding_proposals")) << " | "
       << a["validator_misses"].get<long>() << " | " << percent(measured(a, "no_usable_rate", "decisions")) << " | " << fixed(a["step_overhead_ms_per_decision"], 1) << " |\n";
  }
  return md.str();
}

std::string columnDefinitions() {
  return std::string(
             "\nColumns (pooled over every scene's episodes; ground truth is the scene's mesh, judged for the bare "
             "robot):\n\n"
             "- **arm**: `safety.mode`. `off` executes the raw proposals unchecked (as AO-Planner does); `check` offers "
             "the PathAgent only candidates the validator proves free; `repair` replaces failing segments with OMPL "
             "detours the validator passes again; `") +
         kOracleArmLabel +
         "` is the repair arm with the scene mesh's exact judge as validator and as the repairer's validity "
         "checker: **the upper bound**, what a perfect safety layer would cost; it needs the mesh, so it exists "
         "only in the simulator and is never a result of the safety layer.\n"
         "- **episodes**: episodes with a complete result row (\"of N\" when fewer than planned: rerun to finish).\n"
         "- **SR**, **OSR**, **SPL**, **NE (m)**, **nDTW**: means over episodes, VLN-CE's definitions (geodesic on "
         "the scene's navmesh; SR within the goal radius at STOP, OSR anywhere along the trajectory).\n"
         "- **collisions/ep**: mean per episode of FORWARD moves the navmesh shortened (Habitat's rule).\n"
         "- **mesh contact**: executed FORWARDs whose displacement touched the scene mesh (target 0).\n"
         "- **false-alarm rate**: truly free raw candidates the arm refused ÷ truly free raw candidates; then the "
         "same split by the first blocking reason: **near surface** (`collision` within a voxel of a surface), "
         "**collision** (further), **unknown** (unobserved space the policy forbids), **unsupported** (no "
         "observed floor), **budget** (the check or repair ran out of time); each ÷ truly free raw candidates.\n"
         "- **miss rate**: validator misses ÷ truly colliding raw candidates; **validator misses**: truly "
         "colliding raw paths passed as free that the unknown-space policy does not explain (target 0).\n"
         "- **no usable**: decisions where the PathAgent had no usable candidate ÷ decisions.\n"
         "- **step overhead (ms)**: mean per decision of the proposal step's wall time minus model time.\n"
         "- A rate is – when its denominator is 0 (summary.json then says 0).\n";
}

// False alarms by the candidates' true clearance (summary.json: arms.ARM.false_alarms_by_clearance).
// An arm whose rows predate the measurement says "not recorded", never 0.
std::string clearanceTable(const json& summary) {
  using Bands = executive::EpisodeStats::ClearanceBands;
  std::ostringstream md;
  md << "\nFalse alarms by true clearance: per band of the candidate's true clearance (the largest extra radius the "
        "bare robot could have along the raw path without touching the mesh, to 1 mm, measured up to 10 cm), "
        "refused ÷ truly free raw candidates (rate). A candidate closer to a surface than the sensor's noise and the "
        "rays' spacing cannot be proven free by any map.\n\n| arm";
  for (int band = 0; band < Bands::kBands; ++band) md << " | " << evaluation::clearanceBandLabel(band);
  md << " |\n|---";
  for (int band = 0; band < Bands::kBands; ++band) md << "|---";
  md << "|\n";
  bool partial = false, missing = false;
  for (const auto& arm : summary["arm_order"]) {
    const json& a = summary["arms"][arm.get<std::string>()];
    const json by_clearance = a.value("false_alarms_by_clearance", json::object());
    const long recorded = by_clearance.value("episodes_recorded", 0L);
    const long episodes = a["episodes"].get<long>();
    md << "| " << a["label"].get<std::string>();
    if (recorded < episodes) {
      md << " (recorded in " << recorded << " of " << episodes << " episodes)";
      (recorded == 0 ? missing : partial) = true;
    }
    const json& bands = by_clearance.contains("bands") ? by_clearance["bands"] : json();
    for (int band = 0; band < Bands::kBands; ++band) {
      if (bands.is_null()) {
        md << " | not recorded";
        continue;
      }
      const json& b = bands[evaluation::clearanceBandKey(band)];
      md << " | " << b["refused"].get<long>() << " / " << b["truly_free"].get<long>() << " (" << percent(b["rate"])
         << ")";
    }
    md << " |\n";
  }
  if (missing) {
    md << "\nNot recorded: the arm's rows were written before the judge measured clearance "
          "(`stats.false_alarms_by_clearance` absent); rerun the arm in a fresh folder to measure it.\n";
  }
  if (partial) {
    md << "\nAn arm recorded in fewer than all its episodes counts only those rows; the others were written before "
          "the judge measured clearance.\n";
  }
  return md.str();
}

std::string pairedTable(const json& summary) {
  std::ostringstream md;
  md << "\nPaired differences, keyed by (scene, episode): mean of the per-episode differences a − b, 95 % bootstrap "
        "interval (2000 resamples), n pairs:\n\n| a − b | n | SR | SPL | OSR | NE (m) | nDTW | collisions/ep |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const auto& key : summary["paired_order"]) {
    const json& diffs = summary["paired"][key.get<std::string>()];
    const json& first = diffs[kPairedMetrics[0]];
    md << "| " << armLabel(diffs["a"].get<std::string>()) << " − " << armLabel(diffs["b"].get<std::string>()) << " | "
       << (first.is_null() ? 0L : first["episodes"].get<long>());
    for (const char* metric : kPairedMetrics) md << " | " << interval(diffs[metric], false);
    md << " |\n";
  }
  return md.str();
}

std::string sceneTable(const json& summary) {
  std::ostringstream md;
  md << "\nPer scene:\n\n| scene | arm | episodes | SR | SPL | NE (m) | collisions/ep | mesh contact | false-alarm "
        "rate | validator misses |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& name_json : summary["scene_order"]) {
    const std::string name = name_json.get<std::string>();
    const json& scene = summary["scenes"][name];
    for (const auto& arm : summary["arm_order"]) {
      const json& a = scene["arms"][arm.get<std::string>()];
      md << "| " << name << " | " << arm.get<std::string>() << " | " << a["episodes"].get<long>() << " | "
         << fixed(a["sr"]) << " | " << fixed(a["spl"]) << " | " << fixed(a["ne"]) << " | "
         << fixed(a["collisions_per_episode"]) << " | " << a["contact_collisions"].get<long>() << " | "
         << percent(measured(a, "false_alarm_rate", "truly_free_candidates")) << " | " << a["validator_misses"].get<long>() << " |\n";
    }
  }
  return md.str();
}

std::string targetLines(const json& targets) {
  std::ostringstream md;
  for (const json& t : targets) {
    const json& v = t["value"];
    std::string value;
    if (v.is_object() && v.contains("mean")) {
      value = interval(v);
    } else if (v.is_object()) {
      for (const auto& [k, x] : v.items()) value += (value.empty() ? "" : ", ") + k + " " + fixed(x);
    } else if (v.is_number_float()) {
      value = percent(v);
    } else if (!v.is_null()) {
      value = v.dump();
    }
    md << "- " << t["target"].get<std::string>() << ": " << (value.empty() ? "" : value + " ")
       << (t["met"].is_null() ? "— not measured" : t["met"].get<bool>() ? "— **met**" : "— **NOT met**");
    if (t.contains("note")) md << " (" << t["note"].get<std::string>() << ")";
    md << "\n";
  }
  return md.str();
}

std::string summaryMarkdown(const json& summary) {
  std::ostringstream md;
  md << "# aonav safety-cost\n\nWhat the safety layer costs: every arm on the same " << summary["episodes_per_arm"]
     << " episodes (" << summary["scenes"].size() << " scene(s)), heuristic low level with its error model, oracle "
     << "PathAgent unless the command's --set says otherwise.\n\n"
     << pooledTable(summary) << columnDefinitions() << clearanceTable(summary) << pairedTable(summary)
     << sceneTable(summary);
  const auto block = [&](const char* arm) {
    const json& t = summary["targets"][arm];
    return t.empty() ? std::string("- ") + arm + " arm not run\n" : targetLines(t);
  };
  md << "\n## Done when (issue 23)\n\nThe repair arm:\n\n" << block("repair")
     << "\nThe same figures for the check arm (reported, not targets):\n\n" << block("check");
  if (!summary["failed_units"].empty()) {
    md << "\nUnits that failed (their rows so far are counted; rerun the command to resume):\n\n";
    for (const json& u : summary["failed_units"]) {
      md << "- " << u["scene"].get<std::string>() << "/" << u["arm"].get<std::string>() << ": exit "
         << u["exit_code"] << ", log `" << u["log"].get<std::string>() << "`\n";
    }
  }
  const json& m = summary["machine"];
  md << "\n## Command and machine\n\n```sh\n" << summary["command"].get<std::string>() << "\n```\n\n";
  if (m.contains("wall_s")) {
    md << "- run: " << fixed(m["wall_s"], 0) << " s wall for " << m["units_run"] << " units at --jobs " << m["jobs"]
       << ", started " << m["started"].get<std::string>() << "\n- cores: " << m["cores"] << " (" << m["cpu"].get<std::string>()
       << ")\n- load average (1, 5, 15 min) at start: " << m["load_start"].dump() << ", at end: " << m["load_end"].dump()
       << "\n";
  } else {
    md << "- no run.json: the units were not run by this folder's last command to the end\n";
  }
  if (summary.contains("report_command")) md << "- re-aggregated by `" << summary["report_command"].get<std::string>() << "`\n";
  return md.str();
}

}  // namespace

json summariseSafetyCost(const std::string& out) {
  const fs::path plan_file = fs::path(out) / "plan.json";
  if (!fs::is_regular_file(plan_file)) {
    throw InvalidArgument(plan_file.string() + ": no plan (run aonav safety-cost --out " + out + " first)");
  }
  const json plan = json::parse(readTextFile(plan_file.string()));
  const fs::path run_file = fs::path(out) / "run.json";
  const json run = fs::is_regular_file(run_file) ? json::parse(readTextFile(run_file.string())) : json::object();
  const std::vector<std::string> arms = plan["arms"].get<std::vector<std::string>>();
  std::map<std::string, RowsByKey> by_key;  // per arm
  std::map<std::string, std::vector<json>> rows;  // owns every row read
  std::map<std::string, std::vector<const json*>> pooled;
  json scenes = json::object(), scene_order = json::array();
  int total = 0;  // episodes per arm
  for (const json& s : plan["scenes"]) {
    const std::string name = s["name"].get<std::string>();
    std::set<std::string> ids;
    for (const sim::Episode& e : sim::readEpisodes((sceneFolder(out, name) / "episodes.json.gz").string()).episodes) {
      ids.insert(e.episode_id);
    }
    total += static_cast<int>(ids.size());
    json scene = {{"scene", s["scene"]}, {"episodes", ids.size()}, {"arms", json::object()}};
    for (const std::string& arm : arms) {
      std::vector<json>& kept = rows[name + "/" + arm];
      for (json& row : evaluation::readResults((sceneFolder(out, name) / arm).string())) {
        if (row["arm"] == arm && ids.count(row["episode_id"].get<std::string>())) kept.push_back(std::move(row));
      }
      std::vector<const json*> mine;
      for (const json& row : kept) {
        mine.push_back(&row);
        by_key[arm][{name, row["episode_id"].get<std::string>()}] = &row;
      }
      pooled[arm].insert(pooled[arm].end(), mine.begin(), mine.end());
      scene["arms"][arm] = armJson(arm, mine, static_cast<int>(ids.size()));
    }
    scenes[name] = scene;
    scene_order.push_back(name);
  }
  json arms_json = json::object();
  for (const std::string& arm : arms) arms_json[arm] = armJson(arm, pooled[arm], total);
  json paired = json::object(), paired_order = json::array();
  for (const auto& [a, b] : pairsOf(arms)) {
    json d = pairedJson(by_key[a], by_key[b]);
    d["a"] = a;
    d["b"] = b;
    paired[a + "_minus_" + b] = d;
    paired_order.push_back(a + "_minus_" + b);
  }
  json failed = json::array();
  for (const json& u : run.value("units", json::array())) {
    if (u["exit_code"] != 0) failed.push_back(u);
  }
  json machine = run.value("machine", json::object());
  return {{"arms", arms_json}, {"arm_order", arms}, {"paired", paired}, {"paired_order", paired_order},
          {"scenes", scenes}, {"scene_order", scene_order},
          {"episodes_per_arm", total},
          {"targets", {{"repair", targetsFor("repair", arms_json, paired)}, {"check", targetsFor("check", arms_json, paired)}}},
          {"command", plan["command"]}, {"machine", machine}, {"units", run.value("units", json::array())},
          {"failed_units", failed}};
}

// A folder that already holds units run with other settings would be resumed into them: its rows
// would mix two configurations. Refused before anything is written (exit 2), naming the first unit
// whose command differs.
namespace {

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
void refuseOtherSetups(const SafetyCostOptions& o, const std::vector<Unit>& units,
                       const std::vector<PlannedScene>& scenes) {
  std::map<size_t, sim::EpisodeSet> episodes;  // by scene
  for (const Unit& u : units) {
    std::error_code error;
    if (!fs::exists(fs::path(u.out) / "results.jsonl", error)) continue;
    std::vector<std::string> sets = sceneSets(o, scenes[u.scene]);
    sets.push_back("safety.mode=" + u.arm);  // as the unit's --safety
    const executive::AonavConfig config = evaluation::runConfig(o.config.file, sets);
    if (!episodes.count(u.scene)) {
      const std::string file = (sceneFolder(o.out, scenes[u.scene].name) / "episodes.json.gz").string();
      episodes.emplace(u.scene, sim::readEpisodes(file, config.max_episode_file_bytes));
    }
    try {
      evaluation::requireSameSetup(config, environmentVariable, episodes.at(u.scene), u.out, o.resume_other_build);
    } catch (const InvalidArgument& e) {
      throwInvalid("--out", o.out, "holds unit " + scenes[u.scene].name + "/" + u.arm +
                                       " run with other settings: " + e.what());
    }
  }
}

}  // namespace

int runSafetyCost(const SafetyCostOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const json load_start = loadAverage();
  const std::string started = utcNow();
  validate(o);
  const std::vector<std::string> arms = parseArms(o.arms);
  std::vector<PlannedScene> scenes = planScenes(o);
  // The config loads (a bad --set key names itself), and so does every arm's (an arm the executive
  // does not know), before anything is written.
  executive::loadConfig(o.config.file, sceneSets(o, scenes.front()));
  for (const std::string& arm : arms) {
    std::vector<std::string> sets = sceneSets(o, scenes.front());
    sets.push_back("safety.mode=" + arm);
    try {
      executive::loadConfig(o.config.file, sets);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(std::string("--arms = ") + o.arms + ": arm " + arm + ": " + e.what());
    }
  }
  if (o.dry_run) {
    json plan = planJson(o, scenes, arms, planUnits(o, scenes, arms));
    plan["dry_run"] = true;
    for (json& s : plan["scenes"]) s["episodes_exist"] = fs::is_regular_file(s["episodes_file"].get<std::string>());
    std::cout << dumpAnswer(plan) << "\n";
    return 0;
  }
  if (fs::exists(o.out) && !fs::is_directory(o.out)) throwInvalid("--out", o.out, "is not a folder");
  if (o.report_only && !fs::is_regular_file(fs::path(o.out) / "plan.json")) {
    throwInvalid("--report-only", o.out, "no " + (fs::path(o.out) / "plan.json").string() +
                                             " (run aonav safety-cost --out " + o.out + " first)");
  }
  const evaluation::FolderLock lock(o.out);
  json failed_units = json::array();
  if (!o.report_only) {
    const std::vector<Unit> units = planUnits(o, scenes, arms);
    refuseOtherSettings(o.out, units, scenes);
    prepareEpisodes(o, scenes);
    refuseOtherSetups(o, units, scenes);
    writeTextFileAtomic((fs::path(o.out) / "plan.json").string(), dumpAnswer(planJson(o, scenes, arms, units)) + "\n");
    fs::remove(fs::path(o.out) / "run.json");  // an earlier invocation's facts are not this one's
    // --resume-other-build goes to every unit's aonav run, not into plan.json's commands (the flag
    // accepts a folder; it is not one of its settings).
    std::vector<Unit> unit_commands = units;
    if (o.resume_other_build) {
      std::cerr << "aonav safety-cost: --resume-other-build: units' rows made by another aonav build are resumed\n";
      for (Unit& u : unit_commands) u.argv.push_back("--resume-other-build");
    }
    const std::vector<UnitRun> runs = runUnits(unit_commands, scenes, o.jobs, t0);
    json unit_list = json::array();
    for (size_t i = 0; i < units.size(); ++i) {
      json u = {{"scene", scenes[units[i].scene].name}, {"arm", units[i].arm}, {"exit_code", runs[i].exit_code},
                {"signal", runs[i].signal}, {"seconds", runs[i].seconds}, {"log", units[i].log}};
      if (runs[i].exit_code != 0) failed_units.push_back(u);
      unit_list.push_back(std::move(u));
    }
    const json run = {{"units", unit_list},
                      {"machine", {{"cores", std::thread::hardware_concurrency()}, {"cpu", cpuModel()},
                                   {"jobs", o.jobs}, {"started", started}, {"load_start", load_start},
                                   {"load_end", loadAverage()}, {"wall_s", secondsSince(t0)},
                                   {"units_run", units.size()}}}};
    writeTextFileAtomic((fs::path(o.out) / "run.json").string(), dumpAnswer(run) + "\n");
  }
  json summary = summariseSafetyCost(o.out);
  if (o.report_only) summary["report_command"] = thisCommandLine();
  const std::string summary_json = (fs::path(o.out) / "summary.json").string();
  const std::string summary_md = (fs::path(o.out) / "summary.md").string();
  writeTextFileAtomic(summary_json, dumpAnswer(summary) + "\n");
  writeTextFileAtomic(summary_md, summaryMarkdown(summary));
  json files = {{"summary_json", summary_json}, {"summary_md", summary_md},
                {"plan", (fs::path(o.out) / "plan.json").string()}, {"run", (fs::path(o.out) / "run.json").string()}};
  std::cerr << "aonav safety-cost: table in " << summary_md << "\n";
  std::cout << dumpAnswer(json{{"out", o.out}, {"summary", summary}, {"files", files}}) << "\n";
  if (!failed_units.empty()) {
    std::string names;
    for (const json& u : failed_units) {
      names += (names.empty() ? "" : "; ") + u["scene"].get<std::string>() + "/" + u["arm"].get<std::string>() +
               " (exit " + u["exit_code"].dump() + ", log " + u["log"].get<std::string>() + ")";
    }
    throw InvalidArgument(std::to_string(failed_units.size()) + " of " + std::to_string(summary["units"].size()) +
                          " unit(s) failed: " + names + "; the others ran and are in the summary; rerun to resume");
  }
  return 0;
}

}  // namespace aonav::apps
