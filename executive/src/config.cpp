// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/config.hpp"

#include <cmath>
#include <initializer_list>
#include <map>
#include <new>
#include <set>
#include <sstream>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "aonav/common/enum_names.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/fixed_limit_file.hpp"
#include "aonav/common/text.hpp"
#include "aonav/bt/bt_factory.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/llm/redaction.hpp"
#include "aonav/resources.hpp"

namespace aonav::executive {

MeshLoadParams sceneLoadFor(const AonavConfig& config, const std::string& scene_id) {
  return sceneLoadParams(scene_id, config.scene_load, config.scene_up_auto);
}

namespace {
constexpr EnumName<SafetyMode> kSafetyModeNames[] = {{SafetyMode::kOff, "off"},
                                                     {SafetyMode::kCheck, "check"},
                                                     {SafetyMode::kRepair, "repair"},
                                                     {SafetyMode::kOracle, "oracle"}};
}  // namespace

SafetyMode parseSafetyMode(const std::string& name) {
  return parseName(kSafetyModeNames, name, "safety.mode",
                   "expected off, check, repair or oracle (the mesh judge as validator: an upper bound, simulator only)");
}

const char* toString(SafetyMode mode) { return nameOf(kSafetyModeNames, mode); }

namespace {

bool openMap(const std::string& key) { return key == "llm.prices"; }

// A value for an error message: a short prefix of text, the size of a list or a mapping; never the
// whole of a hostile value.
std::string describe(const YAML::Node& node) {
  if (node.IsScalar()) return shortPrefix(node.Scalar());
  if (node.IsSequence()) return "(a list of " + std::to_string(node.size()) + " items)";
  if (node.IsMap()) return "(a mapping of " + std::to_string(node.size()) + " keys)";
  return "(nothing)";
}

// `message` with every occurrence of a long `value` cut to a short prefix (for errors of parsers
// that quote the value they were given).
std::string withShortValue(std::string message, const std::string& value) {
  if (value.size() <= 80) return message;
  const std::string cut = shortPrefix(value);
  for (size_t at = message.find(value); at != std::string::npos; at = message.find(value, at + cut.size())) {
    message.replace(at, value.size(), cut);
  }
  return message;
}

// Every failure while loading becomes an InvalidArgument naming `source` (yaml-cpp exceptions, an
// allocation a hostile value made fail, filesystem errors), with any long text cut.
template <typename F>
AonavConfig guarded(const std::string& source, F load) {
  try {
    return load();
  } catch (const InvalidArgument&) {
    throw;
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(source + ": " + shortPrefix(e.what(), 300));
  } catch (const std::bad_alloc&) {
    throw InvalidArgument(source + ": out of memory while loading the configuration (a hostile value?)");
  } catch (const std::exception& e) {
    throw InvalidArgument(source + ": " + shortPrefix(e.what(), 300));
  }
}

// A file the config names, read under a fixed size limit; errors name the key.
std::string includedFile(const std::string& key, const std::string& file, std::uint64_t max_bytes, const std::string& what) {
  try {
    return readTextFile(file, max_bytes, fixedLimitName(what));
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("config " + key + ": " + withShortValue(e.what(), file));
  }
}

// A mapping key as text; a key that is itself a list or a mapping is a named error, not a crash.
std::string keyText(const YAML::Node& key, const std::string& where) {
  if (!key.IsScalar()) throw InvalidArgument(where + ": a key must be plain text, not a list or a mapping");
  return key.as<std::string>();
}

// Checks that every key of `user` exists in `schema`, naming the first that does not.
void checkKeys(const YAML::Node& user, const YAML::Node& schema, const std::string& prefix, const std::string& source) {
  if (!user.IsMap()) return;
  for (const auto& kv : user) {
    const std::string key = keyText(kv.first, source + (prefix.empty() ? "" : ": " + prefix));
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    if (openMap(prefix)) continue;
    if (!schema.IsMap() || !schema[key]) {
      throw InvalidArgument(source + ": unknown key \"" + shortPrefix(path) + "\" (see aonav config --print for every key)");
    }
    if (kv.second.IsMap() && !openMap(path)) {
      if (!schema[key].IsMap()) throw InvalidArgument(source + ": \"" + path + "\" takes a value, not a section");
      checkKeys(kv.second, schema[key], path, source);
    } else if (schema[key].IsMap() && !openMap(path)) {
      throw InvalidArgument(source + ": \"" + path + "\" is a section, not a value");
    } else if (schema[key].IsScalar() && kv.second.IsSequence()) {
      // Refused before it is merged (copied): a hostile list under a scalar key.
      throw InvalidArgument(source + ": " + path + " = " + describe(kv.second) + ": takes a single value, not a list");
    }
  }
}

void merge(YAML::Node target, const YAML::Node& source) {
  for (const auto& kv : source) {
    const std::string key = keyText(kv.first, "config");
    if (kv.second.IsMap() && target[key] && target[key].IsMap()) {
      merge(target[key], kv.second);
    } else {
      target[key] = YAML::Clone(kv.second);
    }
  }
}

class Reader {
 public:
  explicit Reader(YAML::Node root) : root_(std::move(root)) {}

  YAML::Node node(const std::string& key) const {
    // yaml-cpp's Node::operator= writes through to the referenced node: walk with reset().
    YAML::Node n;
    n.reset(root_);
    std::stringstream parts(key);
    std::string part;
    while (std::getline(parts, part, '.')) {
      const YAML::Node& current = n;
      const YAML::Node next = current[part];
      if (!current.IsMap() || !next) throw InvalidArgument("config: missing key \"" + key + "\"");
      n.reset(next);
    }
    return n;
  }
  template <typename T>
  T get(const std::string& key) const {
    const YAML::Node n = node(key);
    T value{};
    try {
      if (!n.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "not a scalar");
      value = n.as<T>();
    } catch (const YAML::Exception&) {
      throw InvalidArgument("config " + key + " = " + describe(n) + ": expected " + kind<T>());
    }
    if constexpr (std::is_same_v<T, std::string>) {
      if (value.size() > kMaxConfigTextBytes) {
        throw InvalidArgument("config " + key + " = " + shortPrefix(value) + ": longer than " +
                              std::to_string(kMaxConfigTextBytes) + " bytes (the fixed limit of a text value)");
      }
    }
    return value;
  }
  // A text value turned into an enumeration by `parse`, whose error quotes at most a prefix of it.
  template <typename F>
  auto parsed(const std::string& key, F parse) const {
    const std::string value = get<std::string>(key);
    try {
      return parse(value);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(withShortValue(e.what(), value));
    }
  }
  template <typename T>
  void read(const std::string& key, T& out) const {
    out = get<T>(key);
  }

 private:
  template <typename T>
  static std::string kind() {
    if constexpr (std::is_same_v<T, bool>) return "true or false";
    if constexpr (std::is_integral_v<T>) return "an integer";
    if constexpr (std::is_floating_point_v<T>) return "a number";
    return "text";
  }
  YAML::Node root_;
};

// One section of the configuration as its reader sees it: keys are named within the section
// ("resolution" in "map" reads map.resolution); every message names the whole key.
class Section {
 public:
  Section(const Reader& r, std::string prefix) : r_(r), prefix_(std::move(prefix)) {}

  std::string key(const std::string& name) const { return prefix_ + "." + name; }
  Section sub(const std::string& name) const { return Section(r_, key(name)); }
  YAML::Node node(const std::string& name) const { return r_.node(key(name)); }
  template <typename T>
  T get(const std::string& name) const {
    return r_.get<T>(key(name));
  }
  template <typename T>
  void read(const std::string& name, T& out) const {
    r_.read(key(name), out);
  }
  template <typename F>
  auto parsed(const std::string& name, F parse) const {
    return r_.parsed(key(name), parse);
  }
  // The repeated read-then-check: a value that must lie in [lo, hi], `rule` saying so.
  template <typename T>
  void readInRange(const std::string& name, T& out, T lo, T hi, const std::string& rule) const {
    read(name, out);
    requireParam(out >= lo && out <= hi, key(name), out, rule);
  }
  // A text value that must be one of `allowed`; `expected` lists them.
  void requireOneOf(const std::string& name, const std::string& value, std::initializer_list<const char*> allowed,
                    const std::string& expected) const {
    for (const char* choice : allowed) {
      if (value == choice) return;
    }
    throwInvalid(key(name), shortPrefix(value), expected);
  }

 private:
  const Reader& r_;
  std::string prefix_;
};

void readMap(const Section& s, AonavConfig& c) {
  s.read("resolution", c.map.resolution);
  s.read("max_range", c.map.max_range);
  s.read("min_range", c.map.min_range);
  s.read("prob_hit", c.map.prob_hit);
  s.read("prob_miss", c.map.prob_miss);
  s.read("clamping_min", c.map.clamping_min);
  s.read("clamping_max", c.map.clamping_max);
  s.read("occupancy_threshold", c.map.occupancy_threshold);
  c.map.zero_depth = s.parsed("zero_depth", [](const std::string& v) { return perception::parseZeroDepth(v); });
  s.read("threads", c.map.threads);
  s.read("subvoxel_evidence", c.map.subvoxel_evidence);
  s.read("evidence_noise", c.map.evidence_noise);
  s.read("depth_proof", c.map.depth_proof);
  s.read("depth_proof_mb", c.map.depth_proof_mb);
  c.map.validate();
}

// The robot's shape, validated with the validator's section (it is part of ValidatorParams).
void readRobot(const Section& s, AonavConfig& c) {
  s.read("radius", c.validator.robot.radius);
  s.read("height", c.validator.robot.height);
  s.read("ground_clearance", c.validator.robot.ground_clearance);
  s.read("padding", c.validator.robot.padding);
}

void readValidator(const Section& s, AonavConfig& c) {
  c.validator.unknown = s.parsed("unknown", [](const std::string& v) { return planning::parseUnknownSpace(v); });
  s.read("max_floor_deviation", c.validator.max_floor_deviation);
  s.read("max_piece_rise", c.validator.max_piece_rise);
  s.read("first_hit_tolerance", c.validator.first_hit_tolerance);
  s.read("floor_band", c.validator.floor_band);
  s.read("floor_check", c.validator.floor_check);
  c.validator.validate();
}

void readRepair(const Section& s, AonavConfig& c) {
  s.read("time_budget", c.repair.time_budget);
  s.read("search_margin", c.repair.search_margin);
  s.read("goal_search_radius", c.repair.goal_search_radius);
  s.read("range", c.repair.range);
  c.repair.on_failure =
      s.parsed("on_failure", [](const std::string& v) { return planning::parseRepairFailurePolicy(v); });
  s.read("detour_clearance", c.repair.detour_clearance);
  s.read("max_iterations", c.repair.max_iterations);
  s.read("prefix_min_length", c.repair.prefix_min_length);
  s.read("approach", c.repair.approach);
  c.repair.validate();
}

void readControl(const Section& s, AonavConfig& c) {
  c.control.mode = s.parsed("mode", [](const std::string& v) { return control::parseControllerMode(v); });
  s.read("goal_tolerance", c.control.goal_tolerance);
  s.read("max_forward_run", c.control.max_forward_run);
  c.control.validate();
}

// The scene, the limits on what a scene file may take, and the simulated cameras.
void readSim(const Section& s, AonavConfig& c) {
  s.read("scene", c.scene);
  const std::string up = s.get<std::string>("up");
  c.scene_up_auto = up == "auto";
  if (!c.scene_up_auto) {
    try {
      c.scene_load.up = parseUpAxis(up);
    } catch (const InvalidArgument&) {
      throwInvalid("sim.up", shortPrefix(up), "expected auto, y or z");
    }
  }
  s.read("scenes_dir", c.scenes_dir);
  s.readInRange("max_cached_scenes", c.max_cached_scenes, 1, kMaxCachedScenes,
                "must be in [1, " + std::to_string(kMaxCachedScenes) + "]");
  s.read("scale", c.scene_load.scale);
  s.read("max_mesh_bytes", c.scene_load.max_file_bytes);
  s.read("max_mesh_vertices", c.scene_load.max_vertices);
  s.read("max_mesh_triangles", c.scene_load.max_triangles);
  s.read("max_texture_pixels", c.scene_load.max_texture_pixels);
  c.scene_load.validate();
  s.read("max_episode_file_bytes", c.max_episode_file_bytes);
  requireParam(c.max_episode_file_bytes > 0, "config sim.max_episode_file_bytes", c.max_episode_file_bytes,
               "must be positive");
  s.read("view_size", c.sim.view_size);
  s.read("camera_height", c.sim.camera_height);
  s.read("allow_sliding", c.sim.allow_sliding);
  s.read("max_steps", c.sim.max_steps);
  s.read("floor_cameras", c.sim.floor_cameras);
  double floor_pitch_deg = c.sim.floor_camera_pitch * 180.0 / kPi;
  s.read("floor_camera_pitch_deg", floor_pitch_deg);
  c.sim.floor_camera_pitch = floor_pitch_deg * kPi / 180.0;
  s.read("floor_camera_size", c.sim.floor_camera_size);
  c.sim.validate();
}

void readAffordance(const Section& s, AonavConfig& c) {
  s.read("segmenter", c.segmenter);
  s.requireOneOf("segmenter", c.segmenter, {"geometric", "semantic", "http"}, "expected geometric, semantic or http");
  s.read("url", c.segmenter_url);
  s.read("prompt", c.segmenter_prompt);
  s.read("height_tolerance", c.geometric.height_tolerance);
  s.read("max_slope_deg", c.geometric.max_slope_deg);
  s.read("raised_surface_rate", c.geometric.raised_surface_rate);
  s.read("seed", c.geometric.seed);
  c.geometric.validate();
}

void readMarkers(const Section& s, AonavConfig& c) {
  s.read("spacing_at_512", c.markers.spacing_at_512);
  s.read("count", c.markers.count);
  s.read("max_markers", c.markers.max_markers);
  c.markers.validate();
}

void readProposer(const Section& s, AonavConfig& c) {
  s.read("seed", c.proposer.seed);
  s.read("max_waypoints", c.proposer.max_waypoints);
  s.read("corner_cut_rate", c.proposer.corner_cut_rate);
  s.read("wall_hug_rate", c.proposer.wall_hug_rate);
  s.read("off_floor_rate", c.proposer.off_floor_rate);
  c.proposer.validate();
}

// One model level, llm.low or llm.high (`s` is that section).
void readLevel(const Section& s, bool high, LlmLevelConfig& level) {
  s.read("provider", level.provider);
  s.read("base_url", level.http.base_url);
  s.read("model", level.http.model);
  s.read("api_key_env", level.http.api_key_env);
  // Checked whatever the provider: the value is printed (config --print) and must not be a key.
  llm::validateKeyVariableName(level.http.api_key_env, s.key("api_key_env"));
  s.read("temperature", level.http.temperature);
  s.read("max_tokens", level.http.max_tokens);
  s.read("json_mode", level.http.json_mode);
  s.read("replay_as", level.replay_as);
  level.http.provider = level.provider == "replay" ? level.replay_as : level.provider;
  if (high) {
    s.requireOneOf("provider", level.provider, {"heuristic", "oracle", "openai", "gemini", "replay"},
                   "expected heuristic, oracle, openai, gemini or replay");
  } else {
    s.requireOneOf("provider", level.provider, {"heuristic", "openai", "gemini", "replay"},
                   "expected heuristic, openai, gemini or replay");
  }
  s.requireOneOf("replay_as", level.replay_as, {"openai", "gemini"}, "expected openai or gemini");
}

llm::RetryParams readRetry(const Section& llm_section) {
  const Section s = llm_section.sub("retry");
  llm::RetryParams retry;
  s.read("max_attempts", retry.max_attempts);
  s.read("initial_backoff_s", retry.initial_backoff_s);
  s.read("max_backoff_s", retry.max_backoff_s);
  s.read("jitter", retry.jitter);
  s.read("timeout_s", retry.timeout_s);
  s.read("connect_timeout_s", retry.connect_timeout_s);
  s.read("max_retry_after_s", retry.max_retry_after_s);
  s.read("max_concurrent", retry.max_concurrent);
  s.read("seed", retry.seed);
  s.read("step_deadline_s", retry.step_deadline_s);
  llm_section.read("max_response_bytes", retry.max_response_bytes);
  retry.validate();
  return retry;
}

std::map<std::string, llm::ModelPrice> readPrices(const Section& s) {
  std::map<std::string, llm::ModelPrice> prices;
  for (const auto& kv : s.node("prices")) {
    const std::string model = keyText(kv.first, "config llm.prices");
    // Model names contain dots ("gemini-1.5-pro"): read the entry directly.
    const std::string where = "llm.prices[\"" + model + "\"]";
    if (!kv.second.IsMap() || !kv.second["input_per_mtok"] || !kv.second["output_per_mtok"]) {
      throw InvalidArgument("config " + where + ": expected {input_per_mtok: x, output_per_mtok: y}");
    }
    llm::ModelPrice p;
    try {
      p.input_per_mtok = kv.second["input_per_mtok"].as<double>();
      p.output_per_mtok = kv.second["output_per_mtok"].as<double>();
    } catch (const YAML::Exception&) {
      throw InvalidArgument("config " + where + ": prices must be numbers");
    }
    p.validate(where);  // every price, used by a level or not (issue 27 item 3)
    prices[model] = p;
  }
  return prices;
}

// The model levels, their retries and the prices they are accounted with.
void readLlm(const Section& s, AonavConfig& c) {
  readLevel(s.sub("low"), false, c.low);
  readLevel(s.sub("high"), true, c.high);
  const llm::RetryParams retry = readRetry(s);
  s.readInRange("budget_usd", c.budget_usd, 0.0, 1e9, "must be in [0, 1e9] USD (0 = no cap)");
  const std::map<std::string, llm::ModelPrice> prices = readPrices(s);
  for (LlmLevelConfig* level : {&c.low, &c.high}) {
    level->http.retry = retry;
    level->http.prices = prices;
    if (level->provider == "openai" || level->provider == "gemini" || level->provider == "replay") {
      level->http.validate(level == &c.low ? "llm.low" : "llm.high");
    }
    // A cap on spending needs a price for every model that is paid: an unpriced call costs 0 in the
    // accounts, and the cap would never stop the run.
    if (c.budget_usd > 0 && (level->provider == "openai" || level->provider == "gemini") &&
        !prices.count(level->http.model)) {
      throw InvalidArgument(std::string("config llm.budget_usd = ") + shortPrefix(std::to_string(c.budget_usd)) +
                            " needs a price for " + (level == &c.low ? "llm.low" : "llm.high") + ".model \"" +
                            shortPrefix(level->http.model) + "\": add llm.prices[\"" + shortPrefix(level->http.model) +
                            "\"] = {input_per_mtok, output_per_mtok} (USD per million tokens)");
    }
  }
}

void readCassette(const Section& s, AonavConfig& c) {
  s.read("mode", c.cassette_mode);
  s.read("path", c.cassette_path);
  s.read("max_file_bytes", c.cassette_limits.max_file_bytes);
  s.read("max_line_bytes", c.cassette_limits.max_line_bytes);
  c.cassette_limits.validate();
  s.requireOneOf("mode", c.cassette_mode, {"off", "record", "replay", "replay_or_record"},
                 "expected off, record, replay or replay_or_record");
}

std::string prompt(const Section& s, const std::string& name, const std::string& builtin) {
  const std::string value = s.get<std::string>(name);
  if (value == "builtin") return *resources::find(builtin);
  return includedFile(s.key(name), value, kMaxPromptFileBytes, "prompt file");
}

// What the model calls say: the prompts (built in, or files read under a fixed limit) and the
// PathAgent request's layout.
void readPrompts(const Section& s, AonavConfig& c) {
  c.prompts.low_system = prompt(s, "prompts.low_system", "prompts/low_level_system.txt");
  c.prompts.low_user = prompt(s, "prompts.low_user", "prompts/low_level_user.txt");
  c.prompts.high_system = prompt(s, "prompts.high_system", "prompts/high_level_system.txt");
  c.prompts.high_user = prompt(s, "prompts.high_user", "prompts/high_level_user.txt");
  c.prompts.high_candidate = prompt(s, "prompts.high_candidate", "prompts/high_level_candidate.txt");
  c.prompts.retry = prompt(s, "prompts.retry", "prompts/retry.txt");
  c.prompts.protocol = s.parsed("protocol", [](const std::string& v) { return llm::parseProtocol(v); });
}

void readSafety(const Section& s, AonavConfig& c) {
  c.safety = s.parsed("mode", [](const std::string& v) { return parseSafetyMode(v); });
  s.read("provisional", c.provisional);
}

// Settings that are valid alone but not together.
void checkCombinations(const AonavConfig& c) {
  // A provisional path is proven only action by action, by the execution guard.
  if (c.provisional && !c.guard_forward) {
    throwInvalid("safety.provisional", "true",
                 "needs executive.guard_forward: true (a provisional path is proven only by the execution guard, "
                 "action by action)");
  }
}

// The behaviour tree and the bounds the executive runs it under.
void readExecutive(const Section& s, AonavConfig& c) {
  c.tree_source = s.get<std::string>("tree");
  if (c.tree_source == "builtin") {
    c.tree_xml = *resources::find("trees/navigate.xml");
  } else {
    c.tree_xml = includedFile("executive.tree", c.tree_source, bt::BehaviorTreeFactory::kMaxTreeFileBytes,
                              "behaviour tree file");
  }
  s.readInRange("max_decisions", c.max_decisions, 1, 1000, "must be in [1, 1000]");
  s.read("guard_forward", c.guard_forward);
  s.readInRange("guard_padding", c.guard_padding, 0.0, 0.5, "must be in [0, 0.5] m");
  s.read("clear_footprint", c.clear_footprint);
  s.read("fallback_provider", c.fallback_provider);
  s.requireOneOf("fallback_provider", c.fallback_provider, {"heuristic", "none"}, "expected heuristic or none");
  long long max_ticks = 0, max_nodes = 0, max_log = 0;
  s.readInRange("max_ticks_per_step", max_ticks, 1LL, 1000000000LL, "must be in [1, 1e9]");
  c.max_ticks_per_step = static_cast<std::uint64_t>(max_ticks);
  s.readInRange("max_tree_nodes", max_nodes, 1LL, 10000000LL, "must be in [1, 1e7]");
  c.max_tree_nodes = static_cast<size_t>(max_nodes);
  s.readInRange("max_transition_log_bytes", max_log, 0LL, 1LL << 40, "must be in [0, 2^40] bytes");
  c.max_transition_log_bytes = static_cast<std::uint64_t>(max_log);
}

void readRun(const Section& s, AonavConfig& c) {
  s.readInRange("episodes", c.run_episodes, 1, 100000, "must be in [1, 100000]");
  s.read("seed", c.run_seed);
  s.read("min_geodesic", c.run_min_geodesic);
  s.read("max_geodesic", c.run_max_geodesic);
  s.read("goal_radius", c.run_goal_radius);
  requireParam(std::isfinite(c.run_goal_radius) && c.run_goal_radius > 0, "run.goal_radius", c.run_goal_radius,
               "must be > 0 m and finite");
}

// The section readers, in the order the configuration is read (and its first error reported).
using SectionReader = void (*)(const Section&, AonavConfig&);
const std::pair<const char*, SectionReader> kSections[] = {
    {"map", readMap},
    {"robot", readRobot},
    {"validator", readValidator},
    {"repair", readRepair},
    {"control", readControl},
    {"sim", readSim},
    {"affordance", readAffordance},
    {"markers", readMarkers},
    {"proposer", readProposer},
    {"llm", readLlm},
    {"llm.cassette", readCassette},
    {"llm", readPrompts},
    {"safety", readSafety},
    {"executive", readExecutive},
    {"run", readRun},
};

// The built-in schema with the user's file and each --set merged in, each checked against the
// schema first (no new keys, values where values go).
YAML::Node mergedConfig(const YAML::Node& user, const std::string& source, const std::vector<std::string>& sets) {
  const YAML::Node schema = YAML::Load(*resources::find("default.yaml"));
  YAML::Node merged = YAML::Clone(schema);
  if (user && !user.IsNull()) {
    if (!user.IsMap()) throw InvalidArgument(source + ": expected a mapping of sections");
    checkKeys(user, schema, "", source);
    merge(merged, user);
  }
  for (const std::string& set : sets) {
    const auto eq = set.find('=');
    if (eq == std::string::npos || eq == 0) {
      // A key pasted where key=value belongs is never echoed.
      const std::string shown = llm::looksLikeKey(set)
                                    ? "(" + std::to_string(set.size()) + " characters that look like a key, not printed)"
                                    : shortPrefix(set);
      throwInvalid("--set", shown, "expected key.path=value");
    }
    const std::string key = set.substr(0, eq);
    YAML::Node value;
    try {
      value = YAML::Load(set.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      throwInvalid("--set " + shortPrefix(key), shortPrefix(set.substr(eq + 1)),
                   std::string("not a YAML value: ") + shortPrefix(e.what(), 300));
    }
    // Build {a: {b: {c: value}}} and check it like a file.
    YAML::Node patch;
    patch.reset(value);
    std::vector<std::string> parts;
    std::stringstream ss(key);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
      YAML::Node wrapper;
      wrapper[*it] = patch;
      patch.reset(wrapper);
    }
    // Named by its key only: a value pasted under a misspelt key may be a credential.
    checkKeys(patch, schema, "", "--set " + shortPrefix(key));
    merge(merged, patch);
  }
  return merged;
}

}  // namespace

namespace {

AonavConfig buildConfig(const YAML::Node& user, const std::string& source, const std::vector<std::string>& sets);

}  // namespace

namespace {

AonavConfig loadConfigUnscrubbed(const std::string& file, const std::vector<std::string>& sets);

// An error about a --set whose value looks like a credential (a key pasted as a value) names the
// key but never the value.
[[noreturn]] void rethrowWithoutPastedKeys(const InvalidArgument& error, const std::vector<std::string>& sets) {
  std::string message = error.what();
  for (const std::string& set : sets) {
    const auto eq = set.find('=');
    if (eq == std::string::npos) continue;
    std::string value = set.substr(eq + 1);
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') && value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    if (value.size() < 8 || !llm::looksLikeKey(value)) continue;
    const std::string hidden = "(" + std::to_string(value.size()) + " characters that look like a key, not printed)";
    for (const std::string& form : {value, shortPrefix(value)}) {
      for (size_t at = message.find(form); at != std::string::npos; at = message.find(form, at + hidden.size())) {
        message.replace(at, form.size(), hidden);
      }
    }
  }
  throw InvalidArgument(message);
}

}  // namespace

AonavConfig loadConfig(const std::string& file, const std::vector<std::string>& sets) {
  try {
    return loadConfigUnscrubbed(file, sets);
  } catch (const InvalidArgument& e) {
    rethrowWithoutPastedKeys(e, sets);
  }
}

namespace {

AonavConfig loadConfigUnscrubbed(const std::string& file, const std::vector<std::string>& sets) {
  return guarded(file.empty() ? std::string("config") : file, [&] {
    YAML::Node user;
    if (!file.empty()) {
      // Bounded before parsing: yaml-cpp holds a node per list item (a 50 MB list took 5 GiB).
      const std::string text = readFixedLimitFile(file, kMaxConfigFileBytes, "config file");
      try {
        user = YAML::Load(text);
      } catch (const YAML::Exception& e) {
        throw InvalidArgument(file + ": not valid YAML: " + shortPrefix(e.what(), 300));
      }
    }
    return buildConfig(user, file, sets);
  });
}

}  // namespace

AonavConfig configFromYaml(const std::string& text, const std::string& source) {
  return guarded(source, [&] {
    YAML::Node user;
    try {
      user = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw InvalidArgument(source + ": not valid YAML: " + shortPrefix(e.what(), 300));
    }
    return buildConfig(user, source, {});
  });
}

namespace {

AonavConfig buildConfig(const YAML::Node& user, const std::string& source, const std::vector<std::string>& sets) {
  const YAML::Node merged = mergedConfig(user, source, sets);
  const Reader r(merged);
  AonavConfig c;
  for (const auto& [prefix, read] : kSections) read(Section(r, prefix), c);
  checkCombinations(c);
  // The tree is built once now, so that a bad tree is refused before any episode starts.
  checkNavigationTree(c);
  YAML::Emitter out;
  out << merged;
  c.effective_yaml = out.c_str();
  return c;
}

}  // namespace

}  // namespace aonav::executive
