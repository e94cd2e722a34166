// SPDX-License-Identifier: Apache-2.0
// The parts of `aonav safety-cost` (evaluation/src/safety_cost*.cpp): its plan, its units as child
// processes, its summary.md. Not API.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/evaluation/safety_cost.hpp"

namespace aonav::evaluation::internal {

inline constexpr const char* kPairedMetrics[] = {"sr", "spl", "osr", "ne", "ndtw", "collisions"};

inline std::string armLabel(const std::string& arm) { return arm == "oracle" ? kOracleArmLabel : arm; }

// A rate of `a` that is not measured (null) when its denominator is 0: summariseArm says 0 there.
nlohmann::json measured(const nlohmann::json& a, const char* rate, const char* denominator);

// One scene of the benchmark: a generated apartment or the user's mesh.
struct PlannedScene {
  std::string name;    // folder under out/scenes
  std::string source;  // sim.scene
  double scale = 0;    // sim.scale, 0 = not set (builtin scenes ignore it)
  int seed = 1;        // run.seed of its episodes
  int episodes = 0;    // planned (after generation: generated)
};

// One work unit: a scene's episodes under one arm, as a child `aonav run`.
struct Unit {
  size_t scene = 0;
  std::string arm;
  double cost = 0;  // relative, for the order (longest first)
  std::vector<std::string> argv;
  std::string out, log;
};

struct UnitRun {
  int exit_code = -1;
  int signal = 0;
  double seconds = 0;
};

// The plan (safety_cost_plan.cpp).
std::vector<std::string> parseArms(const std::string& text);
std::vector<PlannedScene> planScenes(const SafetyCostOptions& o);
// Every option checked before anything is written; the message names the option and its value.
void validate(const SafetyCostOptions& o);
// The --set values of a scene's units: the demo's proposers, the scene's seed, the user's sets
// (which override both), then the scene.
std::vector<std::string> sceneSets(const SafetyCostOptions& o, const PlannedScene& s);
std::filesystem::path sceneFolder(const std::string& out, const std::string& name);
std::vector<Unit> planUnits(const SafetyCostOptions& o, const std::vector<PlannedScene>& scenes,
                            const std::vector<std::string>& arms);
nlohmann::json planJson(const SafetyCostOptions& o, const std::vector<PlannedScene>& scenes,
                        const std::vector<std::string>& arms, const std::vector<Unit>& units);
// Each scene's episodes, generated once (saved as out/scenes/NAME/episodes.json.gz with its _gt file)
// or read back on a rerun; the plan gets the number really there.
void prepareEpisodes(const SafetyCostOptions& o, std::vector<PlannedScene>& scenes);
// A folder that already holds units run with other settings would be resumed into them: its rows
// would mix two configurations. Refused before anything is written (exit 2), naming the first unit
// whose command differs.
void refuseOtherSettings(const std::string& out, const std::vector<Unit>& units,
                         const std::vector<PlannedScene>& scenes);
// The same units' commands can still run under another setup (a --config file or a --home mesh
// whose contents changed): each unit's folder is checked as its aonav run checks it, before
// plan.json is written, so the refusal names the keys that differ and nothing is started.
void refuseOtherSetups(const SafetyCostOptions& o, const executive::SecretLookup& secrets,
                       const std::vector<Unit>& units, const std::vector<PlannedScene>& scenes);

// The units and the machine (safety_cost_units.cpp).
std::string commandText(const std::vector<std::string>& argv);
// This process's command line, as typed (argv from /proc/self/cmdline).
std::string thisCommandLine();
nlohmann::json loadAverage();
std::string cpuModel();
std::string utcNow();
double secondsSince(std::chrono::steady_clock::time_point t0);
// Runs the units, at most `jobs` at once, in order; progress on stderr.
std::vector<UnitRun> runUnits(const std::vector<Unit>& units, const std::vector<PlannedScene>& scenes, int jobs,
                              std::chrono::steady_clock::time_point t0);

// summary.md of a summariseSafetyCost() document (safety_cost_markdown.cpp).
std::string summaryMarkdown(const nlohmann::json& summary);

}  // namespace aonav::evaluation::internal
