// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/config.hpp"

#include <cmath>
#include <new>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/bt/bt_factory.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/llm/redaction.hpp"
#include "aonav/resources.hpp"
#include "aonav/sim/scene_cache.hpp"
#include "aonav/sim/scene_catalog.hpp"

namespace aonav::executive {

sim::MeshLoadParams sceneLoadFor(const AonavConfig& config, const std::string& scene_id) {
  return sim::sceneLoadParams(scene_id, config.scene_load, config.scene_up_auto);
}

SafetyMode parseSafetyMode(const std::string& name) {
  if (name == "off") return SafetyMode::kOff;
  if (name == "check") return SafetyMode::kCheck;
  if (name == "repair") return SafetyMode::kRepair;
  if (name == "oracle") return SafetyMode::kOracle;
  throwInvalid("safety.mode", name, "expected off, check, repair or oracle (the mesh judge as validator: an upper bound, simulator only)");
}

const char* toString(SafetyMode mode) {
  switch (mode) {
    case SafetyMode::kOff: return "off";
    case SafetyMode::kCheck: return "check";
    case SafetyMode::kRepair: return "repair";
    case SafetyMode::kOracle: return "oracle";
  }
  return "invalid";
}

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
    return readTextFile(file, max_bytes, "the " + what + " size limit (fixed: a limit cannot come from the file it limits)");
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

std::string prompt(const Reader& r, const std::string& key, const std::string& builtin) {
  const std::string value = r.get<std::string>(key);
  if (value == "builtin") return *resources::find(builtin);
  return includedFile(key, value, kMaxPromptFileBytes, "prompt file");
}

void readLevel(const Reader& r, const std::string& prefix, LlmLevelConfig& level) {
  r.read(prefix + ".provider", level.provider);
  r.read(prefix + ".base_url", level.http.base_url);
  r.read(prefix + ".model", level.http.model);
  r.read(prefix + ".api_key_env", level.http.api_key_env);
  // Checked whatever the provider: the value is printed (config --print) and must not be a key.
  llm::validateKeyVariableName(level.http.api_key_env, prefix + ".api_key_env");
  r.read(prefix + ".temperature", level.http.temperature);
  r.read(prefix + ".max_tokens", level.http.max_tokens);
  r.read(prefix + ".json_mode", level.http.json_mode);
  r.read(prefix + ".replay_as", level.replay_as);
  level.http.provider = level.provider == "replay" ? level.replay_as : level.provider;
  const bool high = prefix == "llm.high";
  const std::set<std::string> allowed = high ? std::set<std::string>{"heuristic", "oracle", "openai", "gemini", "replay"}
                                             : std::set<std::string>{"heuristic", "openai", "gemini", "replay"};
  if (!allowed.count(level.provider)) {
    throwInvalid(prefix + ".provider", shortPrefix(level.provider),
                 high ? "expected heuristic, oracle, openai, gemini or replay" : "expected heuristic, openai, gemini or replay");
  }
  if (level.replay_as != "openai" && level.replay_as != "gemini") {
    throwInvalid(prefix + ".replay_as", shortPrefix(level.replay_as), "expected openai or gemini");
  }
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
      std::string text;
      try {
        text = readTextFile(file, kMaxConfigFileBytes,
                            "the config file size limit (fixed: a limit cannot come from the file it limits)");
      } catch (const InvalidArgument& e) {
        throw InvalidArgument(std::string("config file: ") + e.what());
      }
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

  const Reader r(merged);
  AonavConfig c;
  r.read("map.resolution", c.map.resolution);
  r.read("map.max_range", c.map.max_range);
  r.read("map.min_range", c.map.min_range);
  r.read("map.prob_hit", c.map.prob_hit);
  r.read("map.prob_miss", c.map.prob_miss);
  r.read("map.clamping_min", c.map.clamping_min);
  r.read("map.clamping_max", c.map.clamping_max);
  r.read("map.occupancy_threshold", c.map.occupancy_threshold);
  c.map.zero_depth = r.parsed("map.zero_depth", [](const std::string& v) { return perception::parseZeroDepth(v); });
  r.read("map.threads", c.map.threads);
  r.read("map.subvoxel_evidence", c.map.subvoxel_evidence);
  r.read("map.evidence_noise", c.map.evidence_noise);
  c.map.validate();
  r.read("robot.radius", c.validator.robot.radius);
  r.read("robot.height", c.validator.robot.height);
  r.read("robot.ground_clearance", c.validator.robot.ground_clearance);
  r.read("robot.padding", c.validator.robot.padding);
  c.validator.unknown = r.parsed("validator.unknown", [](const std::string& v) { return planning::parseUnknownSpace(v); });
  r.read("validator.max_floor_deviation", c.validator.max_floor_deviation);
  r.read("validator.max_piece_rise", c.validator.max_piece_rise);
  r.read("validator.first_hit_tolerance", c.validator.first_hit_tolerance);
  r.read("validator.floor_band", c.validator.floor_band);
  r.read("validator.floor_check", c.validator.floor_check);
  c.validator.validate();
  r.read("repair.time_budget", c.repair.time_budget);
  r.read("repair.search_margin", c.repair.search_margin);
  r.read("repair.goal_search_radius", c.repair.goal_search_radius);
  r.read("repair.range", c.repair.range);
  c.repair.on_failure = r.parsed("repair.on_failure", [](const std::string& v) { return planning::parseRepairFailurePolicy(v); });
  r.read("repair.detour_clearance", c.repair.detour_clearance);
  r.read("repair.max_iterations", c.repair.max_iterations);
  r.read("repair.prefix_min_length", c.repair.prefix_min_length);
  r.read("repair.approach", c.repair.approach);
  c.repair.validate();
  c.control.mode = r.parsed("control.mode", [](const std::string& v) { return control::parseControllerMode(v); });
  r.read("control.goal_tolerance", c.control.goal_tolerance);
  r.read("control.max_forward_run", c.control.max_forward_run);
  c.control.validate();
  r.read("sim.scene", c.scene);
  const std::string up = r.get<std::string>("sim.up");
  c.scene_up_auto = up == "auto";
  if (!c.scene_up_auto) {
    try {
      c.scene_load.up = sim::parseUpAxis(up);
    } catch (const InvalidArgument&) {
      throwInvalid("sim.up", shortPrefix(up), "expected auto, y or z");
    }
  }
  r.read("sim.scenes_dir", c.scenes_dir);
  r.read("sim.max_cached_scenes", c.max_cached_scenes);
  requireParam(c.max_cached_scenes >= 1 && c.max_cached_scenes <= sim::SceneCache::kMaxScenes, "sim.max_cached_scenes",
               c.max_cached_scenes, "must be in [1, " + std::to_string(sim::SceneCache::kMaxScenes) + "]");
  r.read("sim.scale", c.scene_load.scale);
  r.read("sim.max_mesh_bytes", c.scene_load.max_file_bytes);
  r.read("sim.max_mesh_vertices", c.scene_load.max_vertices);
  r.read("sim.max_mesh_triangles", c.scene_load.max_triangles);
  r.read("sim.max_texture_pixels", c.scene_load.max_texture_pixels);
  c.scene_load.validate();
  r.read("sim.max_episode_file_bytes", c.max_episode_file_bytes);
  requireParam(c.max_episode_file_bytes > 0, "config sim.max_episode_file_bytes", c.max_episode_file_bytes,
               "must be positive");
  r.read("sim.view_size", c.sim.view_size);
  r.read("sim.camera_height", c.sim.camera_height);
  r.read("sim.allow_sliding", c.sim.allow_sliding);
  r.read("sim.max_steps", c.sim.max_steps);
  r.read("sim.floor_cameras", c.sim.floor_cameras);
  double floor_pitch_deg = c.sim.floor_camera_pitch * 180.0 / kPi;
  r.read("sim.floor_camera_pitch_deg", floor_pitch_deg);
  c.sim.floor_camera_pitch = floor_pitch_deg * kPi / 180.0;
  r.read("sim.floor_camera_size", c.sim.floor_camera_size);
  c.sim.validate();
  r.read("affordance.segmenter", c.segmenter);
  if (c.segmenter != "geometric" && c.segmenter != "semantic" && c.segmenter != "http") {
    throwInvalid("affordance.segmenter", shortPrefix(c.segmenter), "expected geometric, semantic or http");
  }
  r.read("affordance.url", c.segmenter_url);
  r.read("affordance.prompt", c.segmenter_prompt);
  r.read("affordance.height_tolerance", c.geometric.height_tolerance);
  r.read("affordance.max_slope_deg", c.geometric.max_slope_deg);
  r.read("affordance.raised_surface_rate", c.geometric.raised_surface_rate);
  r.read("affordance.seed", c.geometric.seed);
  c.geometric.validate();
  r.read("markers.spacing_at_512", c.markers.spacing_at_512);
  r.read("markers.count", c.markers.count);
  r.read("markers.max_markers", c.markers.max_markers);
  c.markers.validate();
  r.read("proposer.seed", c.proposer.seed);
  r.read("proposer.max_waypoints", c.proposer.max_waypoints);
  r.read("proposer.corner_cut_rate", c.proposer.corner_cut_rate);
  r.read("proposer.wall_hug_rate", c.proposer.wall_hug_rate);
  r.read("proposer.off_floor_rate", c.proposer.off_floor_rate);
  c.proposer.validate();
  readLevel(r, "llm.low", c.low);
  readLevel(r, "llm.high", c.high);
  llm::RetryParams retry;
  r.read("llm.retry.max_attempts", retry.max_attempts);
  r.read("llm.retry.initial_backoff_s", retry.initial_backoff_s);
  r.read("llm.retry.max_backoff_s", retry.max_backoff_s);
  r.read("llm.retry.jitter", retry.jitter);
  r.read("llm.retry.timeout_s", retry.timeout_s);
  r.read("llm.retry.connect_timeout_s", retry.connect_timeout_s);
  r.read("llm.retry.max_retry_after_s", retry.max_retry_after_s);
  r.read("llm.retry.max_concurrent", retry.max_concurrent);
  r.read("llm.retry.seed", retry.seed);
  r.read("llm.retry.step_deadline_s", retry.step_deadline_s);
  r.read("llm.max_response_bytes", retry.max_response_bytes);
  retry.validate();
  r.read("llm.budget_usd", c.budget_usd);
  requireParam(c.budget_usd >= 0 && c.budget_usd <= 1e9, "llm.budget_usd", c.budget_usd, "must be in [0, 1e9] USD (0 = no cap)");
  std::map<std::string, llm::ModelPrice> prices;
  for (const auto& kv : r.node("llm.prices")) {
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
  r.read("llm.cassette.mode", c.cassette_mode);
  r.read("llm.cassette.path", c.cassette_path);
  r.read("llm.cassette.max_file_bytes", c.cassette_limits.max_file_bytes);
  r.read("llm.cassette.max_line_bytes", c.cassette_limits.max_line_bytes);
  c.cassette_limits.validate();
  if (c.cassette_mode != "off" && c.cassette_mode != "record" && c.cassette_mode != "replay" &&
      c.cassette_mode != "replay_or_record") {
    throwInvalid("llm.cassette.mode", shortPrefix(c.cassette_mode), "expected off, record, replay or replay_or_record");
  }
  c.prompts.low_system = prompt(r, "llm.prompts.low_system", "prompts/low_level_system.txt");
  c.prompts.low_user = prompt(r, "llm.prompts.low_user", "prompts/low_level_user.txt");
  c.prompts.high_system = prompt(r, "llm.prompts.high_system", "prompts/high_level_system.txt");
  c.prompts.high_user = prompt(r, "llm.prompts.high_user", "prompts/high_level_user.txt");
  c.prompts.high_candidate = prompt(r, "llm.prompts.high_candidate", "prompts/high_level_candidate.txt");
  c.prompts.retry = prompt(r, "llm.prompts.retry", "prompts/retry.txt");
  c.prompts.protocol = r.parsed("llm.protocol", [](const std::string& v) { return llm::parseProtocol(v); });
  c.safety = r.parsed("safety.mode", [](const std::string& v) { return parseSafetyMode(v); });
  c.tree_source = r.get<std::string>("executive.tree");
  if (c.tree_source == "builtin") {
    c.tree_xml = *resources::find("trees/navigate.xml");
  } else {
    c.tree_xml = includedFile("executive.tree", c.tree_source, bt::BehaviorTreeFactory::kMaxTreeFileBytes,
                              "behaviour tree file");
  }
  r.read("executive.max_decisions", c.max_decisions);
  requireParam(c.max_decisions >= 1 && c.max_decisions <= 1000, "executive.max_decisions", c.max_decisions, "must be in [1, 1000]");
  r.read("executive.guard_forward", c.guard_forward);
  r.read("executive.guard_padding", c.guard_padding);
  requireParam(c.guard_padding >= 0 && c.guard_padding <= 0.5, "executive.guard_padding", c.guard_padding, "must be in [0, 0.5] m");
  r.read("executive.clear_footprint", c.clear_footprint);
  r.read("executive.fallback_provider", c.fallback_provider);
  if (c.fallback_provider != "heuristic" && c.fallback_provider != "none") {
    throwInvalid("executive.fallback_provider", shortPrefix(c.fallback_provider), "expected heuristic or none");
  }
  long long max_ticks = 0, max_nodes = 0, max_log = 0;
  r.read("executive.max_ticks_per_step", max_ticks);
  requireParam(max_ticks >= 1 && max_ticks <= 1000000000LL, "executive.max_ticks_per_step", max_ticks, "must be in [1, 1e9]");
  c.max_ticks_per_step = static_cast<std::uint64_t>(max_ticks);
  r.read("executive.max_tree_nodes", max_nodes);
  requireParam(max_nodes >= 1 && max_nodes <= 10000000LL, "executive.max_tree_nodes", max_nodes, "must be in [1, 1e7]");
  c.max_tree_nodes = static_cast<size_t>(max_nodes);
  r.read("executive.max_transition_log_bytes", max_log);
  requireParam(max_log >= 0 && max_log <= (1LL << 40), "executive.max_transition_log_bytes", max_log,
               "must be in [0, 2^40] bytes");
  c.max_transition_log_bytes = static_cast<std::uint64_t>(max_log);
  r.read("run.episodes", c.run_episodes);
  requireParam(c.run_episodes >= 1 && c.run_episodes <= 100000, "run.episodes", c.run_episodes, "must be in [1, 100000]");
  r.read("run.seed", c.run_seed);
  r.read("run.min_geodesic", c.run_min_geodesic);
  r.read("run.max_geodesic", c.run_max_geodesic);
  r.read("run.goal_radius", c.run_goal_radius);
  requireParam(std::isfinite(c.run_goal_radius) && c.run_goal_radius > 0, "run.goal_radius", c.run_goal_radius,
               "must be > 0 m and finite");
  // The tree is built once now, so that a bad tree is refused before any episode starts.
  checkNavigationTree(c);
  YAML::Emitter out;
  out << merged;
  c.effective_yaml = out.c_str();
  return c;
}

}  // namespace

}  // namespace aonav::executive
