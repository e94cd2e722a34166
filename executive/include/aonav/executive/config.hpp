// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "aonav/common/agent_params.hpp"
#include "aonav/common/scene_loading.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/llm/cassette.hpp"
#include "aonav/llm/llm_client.hpp"
#include "aonav/llm/prompt_template.hpp"
#include "aonav/llm/proposers.hpp"
#include "aonav/perception/ground_segmenters.hpp"
#include "aonav/perception/markers.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::executive {

/// How proposals are made safe (the arms of `aonav compare`).
enum class SafetyMode {
  kOff,     ///< raw LLM paths are executed, as AO-Planner does
  kCheck,   ///< colliding candidates are dropped
  kRepair,  ///< failing segments are repaired by OMPL, unrepairable candidates dropped
  /// The upper bound, simulator only: the repair arm with the scene mesh's exact judge in place of
  /// the validator (and as the repairer's validity checker and the execution guard's). What a
  /// perfect safety layer would cost; never a result of the safety layer. Runs only where a judge
  /// supplies that validator (evaluation::runJudgedEpisode with a scene).
  kOracle,
};
SafetyMode parseSafetyMode(const std::string& name);
const char* toString(SafetyMode mode);

/// One LLM call level (llm.low or llm.high).
struct LlmLevelConfig {
  std::string provider = "heuristic";  ///< heuristic | oracle (high only) | openai | gemini | replay
  llm::ProviderConfig http;            ///< base_url, model, api_key_env, sampling, retry, prices
  std::string replay_as = "openai";    ///< the provider a replayed cassette was recorded with
};

/// The effective configuration of every component.
struct AonavConfig {
  perception::OccupancyMapParams map;
  planning::ValidatorParams validator;
  planning::RepairParams repair;
  control::ControllerParams control;
  std::string scene = "builtin:1";
  MeshLoadParams scene_load;       ///< sim.up (z under auto), sim.scale and the mesh limits
  /// sim.up = auto: y-up for Habitat dataset scene ids (mp3d/, hm3d/, gibson/), else z; false when
  /// the user gave y or z, which then holds for every scene.
  bool scene_up_auto = true;
  std::string scenes_dir;          ///< sim.scenes_dir: episodes' scene_id resolved under it ("" = off)
  int max_cached_scenes = 2;       ///< sim.max_cached_scenes: scenes held at once by a run, in [1, 64]
  std::uint64_t max_episode_file_bytes = kDefaultMaxEpisodeFileBytes;  ///< sim.max_episode_file_bytes
  AgentParams sim;  ///< the cameras and the action space (section sim; sim::SimParams is this type)
  std::string segmenter = "geometric";
  std::string segmenter_url;
  std::string segmenter_prompt = "ground";
  perception::GeometricGroundParams geometric;
  perception::MarkerGridParams markers;
  llm::HeuristicProposerParams proposer;
  LlmLevelConfig low;
  LlmLevelConfig high;
  std::string cassette_mode = "off";
  std::string cassette_path = "cassette.jsonl";
  llm::CassetteLimits cassette_limits;  ///< llm.cassette.max_file_bytes, max_line_bytes
  double budget_usd = 0.0;              ///< llm.budget_usd: spending cap of one run (USD), 0 = none
  llm::PromptSet prompts;
  SafetyMode safety = SafetyMode::kRepair;
  bool provisional = false;      ///< safety.provisional (ProposalCandidate::provisional)
  std::string tree_xml;          ///< the navigation tree (v4 XML text)
  std::string tree_source;       ///< "builtin" or the file it came from
  int max_decisions = 15;
  bool guard_forward = true;     ///< the execution guard in FollowPath (every action, not only FORWARD; name kept)
  double guard_padding = 0.0;
  bool clear_footprint = true;   ///< occupied voxels wholly inside the robot's own cylinder lowered after each map update
  std::string fallback_provider = "heuristic";
  std::uint64_t max_ticks_per_step = 10000;   ///< node ticks between two steps of the robot (executive.max_ticks_per_step)
  size_t max_tree_nodes = 10000;              ///< nodes of the tree, SubTrees expanded (executive.max_tree_nodes)
  std::uint64_t max_transition_log_bytes = 16u << 20;  ///< per episode (executive.max_transition_log_bytes)
  int run_episodes = 6;
  unsigned run_seed = 1;
  double run_min_geodesic = 4.0;
  double run_max_geodesic = 10.0;
  double run_goal_radius = 3.0;  ///< success radius of generated episodes (m), > 0 (run.goal_radius)
  std::string effective_yaml;  ///< the merged configuration, for `aonav config --print` and snapshots
};

/// The largest config file, and the largest file it names (prompts, the tree), read: fixed limits,
/// since a limit cannot come from the file it limits. The shipped default is 8 KB; yaml-cpp needs
/// about 1 KB of memory per list item, so a 256 KiB file of list items costs ~250 MB and ~2 s.
inline constexpr std::uint64_t kMaxConfigFileBytes = 256u << 10;
inline constexpr std::uint64_t kMaxPromptFileBytes = 1u << 20;
/// The longest text value of a key (a path, a URL, a model name), in bytes (PATH_MAX).
inline constexpr size_t kMaxConfigTextBytes = 4096;

/// Loads the built-in config/default.yaml, merges `file` (if not empty) and applies `sets`
/// ("key.path=value", value parsed as YAML). Every key must exist in the default (except model
/// names under llm.prices); every value is validated. Errors quote at most a short prefix of a
/// bad value.
/// @throws InvalidArgument naming the file, the key and the value, for every failure while loading
/// (a file over its size limit or not a regular file, YAML errors, an out-of-memory value).
AonavConfig loadConfig(const std::string& file, const std::vector<std::string>& sets);

/// Like loadConfig for YAML text (e.g. the `config:` section of a regression case): keys are
/// checked against the default, errors name `source`.
AonavConfig configFromYaml(const std::string& text, const std::string& source);

/// The load parameters of an episode's scene: config.scene_load, with y up for a Habitat dataset
/// scene id (isHabitatDatasetSceneId) when sim.up is auto.
MeshLoadParams sceneLoadFor(const AonavConfig& config, const std::string& scene_id);

}  // namespace aonav::executive
