// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/run_setup.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <iterator>
#include <optional>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/json_nesting.hpp"
#include "aonav/common/text.hpp"
#include "aonav/llm/http_client.hpp"
#include "aonav/llm/redaction.hpp"
#include "aonav/evaluation/config_redaction.hpp"
#include "aonav/evaluation/run_split.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav_version.h"  // written by evaluation/version.cmake at every build

namespace aonav::evaluation {

using nlohmann::json;

const char* aonavVersion() { return AONAV_VERSION; }

namespace {

bool callsAModel(const std::string& provider) {
  return provider == "openai" || provider == "gemini" || provider == "replay";
}

json proposer(const executive::LlmLevelConfig& level, const std::vector<std::string>& keys) {
  json out = {{"provider", level.provider}};
  if (callsAModel(level.provider)) {
    out["model"] = level.http.model;
    out["base_url"] = llm::redactCredentials(level.http.base_url, keys);  // user:password@ or ?key= in it
    out["temperature"] = level.http.temperature;
    out["max_tokens"] = level.http.max_tokens;
    if (level.provider == "replay") out["replay_as"] = level.replay_as;
  }
  return out;
}

json armSetup(const std::string& arm, const executive::AonavConfig& c, const executive::SecretLookup& secrets) {
  const std::vector<std::string> keys = configuredApiKeys(c, secrets);
  // The prompt keys' values ("builtin" or a file) are in the effective YAML; their texts in the config.
  const YAML::Node prompts = YAML::Load(c.effective_yaml)["llm"]["prompts"];
  const std::vector<std::pair<std::string, const std::string*>> texts = {
      {"low_system", &c.prompts.low_system},   {"low_user", &c.prompts.low_user},
      {"high_system", &c.prompts.high_system}, {"high_user", &c.prompts.high_user},
      {"high_candidate", &c.prompts.high_candidate}, {"retry", &c.prompts.retry}};
  json prompt_json = json::object();
  for (const auto& [key, text] : texts) {
    prompt_json[key] = {{"source", prompts[key] ? prompts[key].as<std::string>() : std::string("builtin")},
                        {"sha256", llm::sha256Hex(*text)}, {"bytes", text->size()}};
  }
  return {{"safety", arm},
          {"config_sha256", llm::sha256Hex(c.effective_yaml)},
          {"prompts", prompt_json},
          {"prompts_sent", {{"low", callsAModel(c.low.provider)}, {"high", callsAModel(c.high.provider)}}},
          {"tree", {{"source", c.tree_source}, {"sha256", llm::sha256Hex(c.tree_xml)}}},
          {"proposers", {{"low", proposer(c.low, keys)}, {"high", proposer(c.high, keys)}, {"fallback", c.fallback_provider}}},
          {"max_decisions", c.max_decisions},
          {"max_steps", c.sim.max_steps},
          {"seeds", {{"run", c.run_seed}, {"proposer", c.proposer.seed}, {"affordance", c.geometric.seed},
                     {"llm_retry", c.low.http.retry.seed}}}};
}

}  // namespace

json runSetup(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
              const sim::EpisodeSet& set, const std::string& episodes_option, const std::string& out,
              const executive::SecretLookup& secrets) {
  const bool generated = episodes_option.empty();
  const std::string episode_file =
      generated ? (std::filesystem::path(out) / "episodes.json.gz").string() : episodes_option;
  json arms_json = json::object();
  std::set<std::string> scene_ids;
  for (const auto& e : set.episodes) scene_ids.insert(e.scene_id);
  std::string scene;
  std::uint64_t max_bytes = sim::kDefaultMaxEpisodeFileBytes;
  for (const auto& [arm, config] : arms) {
    arms_json[arm] = armSetup(arm, *config, secrets);
    scene = config->scene;
    max_bytes = config->max_episode_file_bytes;
  }
  const std::string sha256 = sha256OfFile(episode_file, max_bytes, "sim.max_episode_file_bytes");
  return {{"aonav_version", aonavVersion()},
          {"hash", "sha256"},
          {"episodes", {{"file", episode_file}, {"sha256", sha256}, {"count", set.episodes.size()},
                        {"generated", generated}}},
          {"scenes", {{"sim.scene", scene}, {"scene_ids", scene_ids}}},
          {"arms", arms_json}};
}

std::string setupMarkdown(const json& setup) {
  std::ostringstream md;
  md << "\n## Setup\n\n"
     << "- aonav version: `" << setup["aonav_version"].get<std::string>() << "`\n"
     << "- episodes: `" << setup["episodes"]["file"].get<std::string>() << "` ("
     << setup["episodes"]["count"].get<size_t>() << (setup["episodes"]["generated"].get<bool>() ? ", generated" : "")
     << "), SHA-256 `" << setup["episodes"]["sha256"].get<std::string>() << "`\n"
     << "- scene (sim.scene): `" << setup["scenes"]["sim.scene"].get<std::string>() << "`; episode scene_ids: ";
  bool first = true;
  for (const auto& id : setup["scenes"]["scene_ids"]) {
    md << (first ? "" : ", ") << "`" << id.get<std::string>() << "`";
    first = false;
  }
  md << "\n\n| arm | low level | PathAgent | fallback | config SHA-256 | seeds (run, proposer, affordance, retry) |\n"
     << "|---|---|---|---|---|---|\n";
  auto who = [](const json& p) {
    return p["provider"].get<std::string>() + (p.contains("model") ? " " + p["model"].get<std::string>() : "");
  };
  for (const auto& [arm, a] : setup["arms"].items()) {
    const json& s = a["seeds"];
    md << "| " << arm << " | " << who(a["proposers"]["low"]) << " | " << who(a["proposers"]["high"]) << " | "
       << a["proposers"]["fallback"].get<std::string>() << " | `" << a["config_sha256"].get<std::string>().substr(0, 16)
       << "` | " << s["run"] << ", " << s["proposer"] << ", " << s["affordance"] << ", " << s["llm_retry"] << " |\n";
  }
  md << "\nPrompts (source, first 16 hex digits of the SHA-256 of the text; sent to a model only by a level whose "
        "provider is openai, gemini or replay):\n\n| arm |";
  const std::vector<std::string> keys = {"low_system", "low_user",       "high_system",
                                         "high_user",  "high_candidate", "retry"};
  for (const auto& k : keys) md << " " << k << " |";
  md << "\n|---|";
  for (size_t i = 0; i < keys.size(); ++i) md << "---|";
  md << "\n";
  for (const auto& [arm, a] : setup["arms"].items()) {
    md << "| " << arm << " |";
    for (const auto& k : keys) {
      md << " " << a["prompts"][k]["source"].get<std::string>() << " `"
         << a["prompts"][k]["sha256"].get<std::string>().substr(0, 16) << "` |";
    }
    md << "\n";
  }
  return md.str();
}

std::string sha256OfFile(const std::string& file, std::uint64_t max_bytes, const std::string& limit_name) {
  // Not blocking on a FIFO planted where a file is expected; only a regular file is read.
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw InvalidArgument(file + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InvalidArgument(file + ": not a regular file");
  }
  auto tooLarge = [&]() {
    return InvalidArgument(file + ": larger than " + limit_name + " = " + std::to_string(max_bytes) + " bytes");
  };
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {  // refused before reading; the read stops there too
    ::close(fd);
    throw tooLarge();
  }
  llm::Sha256 hash;
  std::string buffer(1 << 20, '\0');
  std::uint64_t total = 0;
  for (;;) {
    const ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      throw InvalidArgument(file + ": cannot read: " + std::strerror(error));
    }
    if (n == 0) break;
    total += static_cast<std::uint64_t>(n);
    if (total > max_bytes) {  // it grew while read
      ::close(fd);
      throw tooLarge();
    }
    hash.update(buffer.data(), static_cast<size_t>(n));
  }
  ::close(fd);
  return hash.hexDigest();
}

namespace {

using nlohmann::json;

// A YAML scalar as the JSON value it stands for: numbers as doubles (1 and 1.0 are one value),
// true / false as booleans, anything else as its text.
json scalarValue(const std::string& text) {
  if (text == "true" || text == "false") return text == "true";
  if (!text.empty()) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (end == text.c_str() + text.size() && std::isfinite(value) && text.find_first_of("xXnN") == std::string::npos) {
      return value;
    }
  }
  return text;
}

json nodeValue(const YAML::Node& node) {
  if (node.IsScalar()) return scalarValue(node.Scalar());
  if (node.IsSequence()) {
    json list = json::array();
    for (const YAML::Node& item : node) list.push_back(nodeValue(item));
    return list;
  }
  if (node.IsMap()) {
    json object = json::object();
    for (const auto& item : node) object[item.first.as<std::string>()] = nodeValue(item.second);
    return object;
  }
  return nullptr;
}

// Keys that cannot change what a row contains, left out of its setup (so changing them never
// refuses a resume):
// - resource limits, which only refuse (a load, a response, a record) and never change what is
//   made: a cassette past its file limit would otherwise make its run impossible to resume, as
//   raising the limit was refused;
// - paths whose contents the setup holds otherwise: the prompt and tree files (their texts are
//   hashed as "text of K"), the scene and the scene dataset (each row holds its scene file's
//   SHA-256; a dataset moved elsewhere is the same scene), the cassette (compare makes its path
//   absolute, so moving a folder must not refuse it; its answers are a cache);
// - llm.prices.* (what a call costs in the budget, not what it answers), and, as before,
//   safety.mode (each row names its arm), run.* (they make generated episodes, and each row's
//   setup holds its episode) and llm.budget_usd (a cap of one invocation: a rerun may raise it).
const std::set<std::string>& keysNotMadeByTheRow() {
  static const std::set<std::string> keys = {
      "safety.mode", "llm.budget_usd",
      // resource limits
      "sim.max_cached_scenes", "sim.max_mesh_bytes", "sim.max_mesh_vertices", "sim.max_mesh_triangles",
      "sim.max_texture_pixels", "sim.max_episode_file_bytes", "llm.max_response_bytes",
      "llm.cassette.max_line_bytes", "llm.cassette.max_file_bytes", "executive.max_transition_log_bytes",
      "executive.max_tree_nodes",
      // paths whose contents are hashed (or, for the cassette, a cache)
      "executive.tree", "sim.scene", "sim.scenes_dir", "llm.cassette.path"};
  return keys;
}

bool madeByTheRow(const std::string& key) {
  for (const char* prefix : {"run.", "llm.prices.", "llm.prompts."}) {
    if (key.rfind(prefix, 0) == 0) return false;
  }
  return keysNotMadeByTheRow().count(key) == 0;
}

void flatten(const YAML::Node& node, const std::string& prefix, json& out) {
  if (node.IsMap()) {
    for (const auto& item : node) {
      const std::string key = item.first.as<std::string>();
      flatten(item.second, prefix.empty() ? key : prefix + "." + key, out);
    }
    return;
  }
  if (madeByTheRow(prefix)) out[prefix] = nodeValue(node);
}

std::string valueText(const json& value) {
  if (value.is_null()) return "(none)";
  return shortPrefix(value.dump(-1, ' ', false, json::error_handler_t::replace), 80);
}

// The SHA-256 of an episode's record as read: every field aonav keeps, in a fixed order.
std::string episodeSha256(const sim::Episode& e) {
  json goals = json::array();
  for (const sim::EpisodeGoal& g : e.goals) goals.push_back({g.position.x(), g.position.y(), g.position.z(), g.radius});
  json path = json::array();
  for (const auto& p : e.reference_path) path.push_back({p.x(), p.y(), p.z()});
  const json record = {{"episode_id", e.episode_id}, {"trajectory_id", e.trajectory_id}, {"scene_id", e.scene_id},
                       {"start", {e.start.p_WB.x(), e.start.p_WB.y(), e.start.p_WB.z(), e.start.yaw}},
                       {"goals", goals}, {"reference_path", path}, {"instruction", e.instruction},
                       {"instruction_tokens", e.instruction_tokens}, {"language", e.language},
                       {"geodesic_distance", e.geodesic_distance}, {"extra", e.extra_json}};
  return llm::sha256Hex(record.dump(-1, ' ', false, json::error_handler_t::replace));
}

constexpr const char* kSetupFile = "setup.json";
constexpr std::uint64_t kMaxSetupFileBytes = 256ull << 20;

// The folder's setup.json, or an empty document when there is none or it is not one aonav wrote.
json readSetupFile(const std::string& file) {
  std::error_code error;
  if (!std::filesystem::exists(file, error)) return {{"configs", json::object()}, {"rows", json::object()}};
  const std::string text = readTextFile(file, kMaxSetupFileBytes, "the size of a run folder's setup.json");
  json doc = jsonNestingExceeded(text) ? json() : json::parse(text, nullptr, false);
  if (!doc.is_object() || !doc.contains("configs") || !doc["configs"].is_object() || !doc.contains("rows") ||
      !doc["rows"].is_object()) {
    std::cerr << "aonav: " << file << ": not a setup file aonav wrote; its rows' setups are not known\n";
    return {{"configs", json::object()}, {"rows", json::object()}};
  }
  return doc;
}

json withoutTextKeys(json config) {
  for (auto it = config.begin(); it != config.end();) {
    it = it.key().rfind("text of ", 0) == 0 ? config.erase(it) : std::next(it);
  }
  return config;
}

}  // namespace

json configSetup(const executive::AonavConfig& config, const executive::SecretLookup& secrets) {
  json flat = configSetupOfYaml(redactedConfigYaml(config, secrets), "the effective configuration");
  const std::vector<std::pair<std::string, const std::string*>> texts = {
      {"llm.prompts.low_system", &config.prompts.low_system},   {"llm.prompts.low_user", &config.prompts.low_user},
      {"llm.prompts.high_system", &config.prompts.high_system}, {"llm.prompts.high_user", &config.prompts.high_user},
      {"llm.prompts.high_candidate", &config.prompts.high_candidate}, {"llm.prompts.retry", &config.prompts.retry},
      {"executive.tree", &config.tree_xml}};
  for (const auto& [key, text] : texts) flat["text of " + key] = llm::sha256Hex(*text);
  return flat;
}

json configSetupOfYaml(const std::string& yaml, const std::string& where) {
  json flat = json::object();
  try {
    flatten(YAML::Load(yaml), "", flat);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(where + ": not a configuration: " + e.what());
  }
  return flat;
}

std::vector<std::string> setupDifferences(const json& before, const json& now, std::set<std::string>* one_sided) {
  std::set<std::string> keys;
  for (const auto& item : before.items()) keys.insert(item.key());
  for (const auto& item : now.items()) keys.insert(item.key());
  std::vector<std::string> out;
  for (const std::string& key : keys) {
    if (!before.contains(key) || !now.contains(key)) {
      if (one_sided != nullptr) one_sided->insert(key);
      continue;
    }
    const json a = before.value(key, json());
    const json b = now.value(key, json());
    if (a != b) out.push_back(key + ": " + valueText(a) + " then, " + valueText(b) + " now");
  }
  return out;
}

RunFolderSetup::RowSetup RunFolderSetup::setupOf(const sim::Episode& e, const std::string& scene_file,
                                                 const std::string& scene_sha256, const sim::SceneFrame& frame) const {
  RowSetup row;
  row.parts = {{"aonav_version", aonavVersion()}, {"config_sha256", config_sha256_}, {"episode_id", e.episode_id},
               {"episode_sha256", episodeSha256(e)}, {"scene_id", e.scene_id}, {"scene_file", scene_file},
               {"scene_sha256", scene_sha256}, {"scale", frame.scale}, {"up", frame.up}};
  // The file's path is not part of the setup (a dataset moved elsewhere is the same scene); its bytes
  // are. The build is: another build may behave otherwise under the same keys (a key it adds at a
  // new default, a change without any key).
  const json hashed = {{"aonav_version", aonavVersion()}, {"config_sha256", config_sha256_},
                       {"episode_sha256", row.parts["episode_sha256"]}, {"scene_sha256", scene_sha256},
                       {"scale", frame.scale}, {"up", frame.up}};
  row.hash = llm::sha256Hex(hashed.dump());
  return row;
}

RunFolderSetup::RowSetup RunFolderSetup::setupNow(const sim::Episode& e, const executive::AonavConfig& config,
                                                  std::map<std::string, std::string>& file_sha256) const {
  const SceneSource source = sceneSourceFor(e.scene_id, config);
  std::string sha256 = source.source;  // builtin:K: generated, no file
  if (!sim::parseBuiltinScene(source.source)) {
    auto it = file_sha256.find(source.source);
    if (it == file_sha256.end()) {
      std::string value;
      try {
        value = sha256OfFile(source.source, source.load.max_file_bytes, "sim.max_mesh_bytes");
      } catch (const InvalidArgument& x) {
        value = std::string("unreadable: ") + x.what();
      }
      it = file_sha256.emplace(source.source, value).first;
    }
    sha256 = it->second;
  }
  return setupOf(e, source.source, sha256, sim::sceneFrameOf(source.source, source.load));
}

// The comparison of a folder's rows with the setups they would have now: each row's differences,
// the builds they were made by, and at the end the notes on stderr and the refusal.
class RunFolderSetup::RowComparison {
 public:
  RowComparison(const RunFolderSetup& now, const executive::AonavConfig& config,
                std::map<std::string, std::string>& file_sha256, bool resume_other_build)
      : now_(now),
        config_(config),
        file_sha256_(file_sha256),
        resume_other_build_(resume_other_build),
        setup_file_((std::filesystem::path(now.out_) / kSetupFile).string()),
        config_file_((std::filesystem::path(now.out_) / "config.yaml").string()),
        this_build_(aonavVersion()) {}

  void compare(const json& row, const sim::Episode& e) {
    const std::string id = row["episode_id"].get<std::string>();
    std::vector<std::string> found =
        row.contains("setup_sha256") ? differencesOfRow(row, e, id) : differencesOfRowBeforeSetups();
    if (found.empty()) return;
    differences_.insert(found.begin(), found.end());
    differing_rows_.push_back("episode " + id + " arm " + row["arm"].get<std::string>());
  }

  // The notes on stderr (rows of other builds accepted, rows unchecked, one-sided keys), then the
  // refusal when a row differs.
  void finish() const {
    const std::string& out = now_.out_;
    if (other_build_rows_ > 0 && resume_other_build_) {
      std::string builds;
      for (const std::string& b : other_builds_) builds += (builds.empty() ? "" : ", ") + b;
      std::cerr << "aonav: " << out << ": " << other_build_rows_ << " result row(s) were made by another aonav build ("
                << shortPrefix(builds, 300) << ") than this one (" << this_build_
                << "); resumed as --resume-other-build asks: a behaviour change without a configuration key is not "
                   "detected\n";
    }
    if (unchecked_rows_ > 0 && resume_other_build_) {
      std::cerr << "aonav: " << out << ": " << unchecked_rows_ << " result row(s) have no setup_sha256 and there is no "
                << config_file_ << ": their configuration is not checked (--resume-other-build)\n";
    }
    if (!one_sided_.empty()) {
      std::string keys;
      for (const std::string& k : one_sided_) keys += (keys.empty() ? "" : ", ") + k;
      std::cerr << "aonav: " << out << ": configuration keys of only the rows' setup or only this run's (another aonav "
                << "build's, at their defaults; not compared): " << shortPrefix(keys, 400) << "\n";
    }
    if (!differing_rows_.empty()) throwDiffering();
  }

 private:
  const std::vector<std::string>& configYamlDifferences() {
    if (!config_yaml_differences_) {
      std::error_code error;
      config_yaml_differences_.emplace();
      if (std::filesystem::exists(config_file_, error)) {
        *config_yaml_differences_ = setupDifferences(
            configSetupOfYaml(readTextFile(config_file_, 1 << 20, "the size of a configuration"), config_file_),
            withoutTextKeys(now_.config_), &one_sided_);
      } else {
        config_yaml_missing_ = true;
      }
    }
    return *config_yaml_differences_;
  }

  // Rows of another build: a difference unless --resume-other-build accepts them (then named on
  // stderr). A build is "(before setups)" for a row without setup_sha256 or a setup without it.
  void otherBuild(const std::string& build, std::vector<std::string>& found) {
    if (build == this_build_) return;
    ++other_build_rows_;
    other_builds_.insert(build);
    if (!resume_other_build_) {
      found.push_back("aonav build: " + build + " then, " + this_build_ +
                      " now (behaviour may differ under the same keys; --resume-other-build accepts it)");
    }
  }

  // A row from before setups: only its configuration is known.
  std::vector<std::string> differencesOfRowBeforeSetups() {
    std::vector<std::string> found = configYamlDifferences();
    otherBuild("(before setups)", found);
    if (config_yaml_missing_) {
      ++unchecked_rows_;
      if (!resume_other_build_) {
        found.push_back("the row's configuration: it has no setup_sha256 and there is no " + config_file_ +
                        " to compare it with (--resume-other-build accepts it unchecked)");
      }
    }
    return found;
  }

  std::vector<std::string> differencesOfRow(const json& row, const sim::Episode& e, const std::string& id) {
    // The setup the row would have now. A scene that no longer resolves (its mesh removed after
    // its episodes ran) leaves the row's scene part unknown: the rest is still compared.
    std::optional<RowSetup> now;
    if (const auto it = now_.by_episode_.find(id); it != now_.by_episode_.end()) {
      now = it->second;
    } else {
      try {
        now = now_.setupNow(e, config_, file_sha256_);
      } catch (const InvalidArgument&) {
        now.reset();
      }
    }
    const std::string hash = row["setup_sha256"].get<std::string>();
    if (now && hash == now->hash) return {};
    if (saved_.is_null()) saved_ = readSetupFile(setup_file_);
    const json before = saved_["rows"].value(hash, json());
    std::vector<std::string> found;
    if (!before.is_object()) {
      found = configYamlDifferences();
      found.push_back("setup_sha256 " + hash.substr(0, 16) + "... of the row is not in " + setup_file_);
      return found;
    }
    const json before_config = saved_["configs"].value(before.value("config_sha256", ""), json());
    found = before_config.is_object() ? setupDifferences(before_config, now_.config_, &one_sided_)
                                      : configYamlDifferences();
    otherBuild(before.contains("aonav_version") && before["aonav_version"].is_string()
                   ? before["aonav_version"].get<std::string>()
                   : std::string("(before setups)"),
               found);
    const std::string scene = "scene " + shortPrefix(e.scene_id, 120);
    const std::string episode = "episode " + id + " (its record in the episode file)";
    json a = {{episode, before.value("episode_sha256", json())}};
    json b = {{episode, episodeSha256(e)}};
    if (now) {
      a[scene + " (its file's SHA-256)"] = before.value("scene_sha256", json());
      a[scene + " scale"] = before.value("scale", json());
      a[scene + " up"] = before.value("up", json());
      b[scene + " (its file's SHA-256)"] = now->parts["scene_sha256"];
      b[scene + " scale"] = now->parts["scale"];
      b[scene + " up"] = now->parts["up"];
    }
    for (std::string& d : setupDifferences(a, b)) found.push_back(std::move(d));
    return found;
  }

  [[noreturn]] void throwDiffering() const {
    std::string named;
    size_t k = 0;
    for (const std::string& d : differences_) {
      if (k++ == 12) {
        named += "; and " + std::to_string(differences_.size() - 12) + " more";
        break;
      }
      named += (named.empty() ? "" : "; ") + d;
    }
    std::string which;
    for (size_t i = 0; i < differing_rows_.size() && i < 3; ++i) which += (i ? ", " : "") + differing_rows_[i];
    if (differing_rows_.size() > 3) which += ", ...";
    throw InvalidArgument(now_.out_ + ": " + std::to_string(differing_rows_.size()) + " of its result rows (" + which +
                          ") were made with another setup than this run's: " + named +
                          ". A resume keeps the setup its rows were made with: rerun with that setup (" + config_file_ +
                          ", " + setup_file_ + "), or give another --out for the new one; nothing was written");
  }

  const RunFolderSetup& now_;
  const executive::AonavConfig& config_;
  std::map<std::string, std::string>& file_sha256_;
  const bool resume_other_build_;
  const std::string setup_file_;
  const std::string config_file_;
  const std::string this_build_;
  json saved_;                      // setup.json, read when a row needs it
  std::set<std::string> one_sided_;  // keys of one side only: another aonav build's, not differences
  std::optional<std::vector<std::string>> config_yaml_differences_;
  bool config_yaml_missing_ = false;
  std::set<std::string> other_builds_;
  size_t other_build_rows_ = 0;
  size_t unchecked_rows_ = 0;  // rows whose configuration nothing in the folder describes
  std::set<std::string> differences_;
  std::vector<std::string> differing_rows_;
};

RunFolderSetup::RunFolderSetup(const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                               const sim::EpisodeSet& set, const std::vector<const sim::Episode*>& mine,
                               const std::string& out, const std::vector<json>& rows, bool resume_other_build)
    : out_(out), config_(configSetup(config, secrets)), config_sha256_(llm::sha256Hex(config_.dump())) {
  // The scene part of an episode's setup, each scene file hashed once. A file that cannot be hashed
  // gets its reason instead: its episodes fail to load it and get error rows, as before.
  std::map<std::string, std::string> file_sha256;
  for (const sim::Episode* e : mine) by_episode_.emplace(e->episode_id, setupNow(*e, config, file_sha256));
  RowComparison comparison(*this, config, file_sha256, resume_other_build);
  for (const json& row : rows) {
    const sim::Episode* e = set.find(row["episode_id"].get<std::string>());
    if (e == nullptr) continue;  // another episode set's row: named and left out of the summary
    comparison.compare(row, *e);
  }
  comparison.finish();
}

const std::string& RunFolderSetup::hashOf(const sim::Episode& episode) const {
  const auto it = by_episode_.find(episode.episode_id);
  if (it == by_episode_.end()) throw InvalidArgument("episode " + episode.episode_id + ": no setup computed for it");
  return it->second.hash;
}

json mergedSetup(const std::vector<ShardRows>& shards, bool resume_other_build) {
  json merged = {{"configs", json::object()}, {"rows", json::object()}};
  // arm -> (config_sha256, first shard) in the shards' order, so an error names them as given
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> configs_of_arm;
  std::map<std::string, std::map<std::string, std::string>> builds_of_arm;   // arm -> build -> first shard
  std::vector<std::string> unknown;  // "shard (arm A, N rows)" whose setups are not in its setup.json
  for (const ShardRows& shard : shards) {
    const json doc = readSetupFile((std::filesystem::path(shard.folder) / kSetupFile).string());
    for (const auto& [hash, config] : doc["configs"].items()) merged["configs"][hash] = config;
    std::map<std::string, size_t> unknown_of_arm;
    for (const auto& [arm, hash] : shard.rows) {
      if (hash.empty() || !doc["rows"].contains(hash) || !doc["rows"][hash].is_object()) {
        ++unknown_of_arm[arm];
        continue;
      }
      const json& entry = doc["rows"][hash];
      merged["rows"][hash] = entry;
      auto& configs = configs_of_arm[arm];
      const std::string sha = entry.value("config_sha256", "");
      if (std::none_of(configs.begin(), configs.end(), [&](const auto& c) { return c.first == sha; })) {
        configs.emplace_back(sha, shard.folder);
      }
      builds_of_arm[arm].emplace(entry.contains("aonav_version") && entry["aonav_version"].is_string()
                                     ? entry["aonav_version"].get<std::string>()
                                     : std::string("(before setups)"),
                                 shard.folder);
    }
    for (const auto& [arm, n] : unknown_of_arm) {
      unknown.push_back(shard.folder + " (arm " + arm + ", " + std::to_string(n) + " row(s))");
    }
  }
  for (const auto& [arm, configs] : configs_of_arm) {
    if (configs.size() < 2) continue;
    const auto first = configs.begin();
    const auto second = std::next(first);  // the first shard whose configuration differs
    std::string named;
    for (const std::string& d : setupDifferences(merged["configs"].value(first->first, json::object()),
                                                 merged["configs"].value(second->first, json::object()))) {
      named += (named.empty() ? "" : "; ") + d;
    }
    throw InvalidArgument("merge: shards " + first->second + " and " + second->second + " ran arm " + arm +
                          " with different configurations (" + shortPrefix(named.empty() ? "see their setup.json" : named, 600) +
                          "); a merge joins shards of one run; nothing was written");
  }
  for (const auto& [arm, builds] : builds_of_arm) {
    if (builds.size() < 2) continue;
    std::string named;
    for (const auto& [build, folder] : builds) named += (named.empty() ? "" : ", ") + build + " (" + folder + ")";
    if (!resume_other_build) {
      throw InvalidArgument("merge: arm " + arm + " was run by different aonav builds: " + shortPrefix(named, 600) +
                            "; give --resume-other-build to join them; nothing was written");
    }
    std::cerr << "aonav merge: arm " << arm << " was run by different aonav builds: " << shortPrefix(named, 600)
              << "; joined as --resume-other-build asks\n";
  }
  if (!unknown.empty()) {
    std::string named;
    for (const std::string& u : unknown) named += (named.empty() ? "" : ", ") + u;
    // Not refused: a merge changes no row, and such rows (made before setups) have nothing to compare.
    std::cerr << "aonav merge: rows whose setup their folder's setup.json does not hold (made before setups, or "
              << "setup.json missing), joined with their setups unchecked: " << shortPrefix(named, 600) << "\n";
  }
  return merged;
}

void writeSetupFile(const json& doc, const std::string& out) {
  json written = doc;
  written["hash"] = "sha256";
  written["about"] = "each result row's setup_sha256 is the SHA-256 of {aonav_version, config_sha256, episode_sha256, "
                     "scene_sha256, scale, up} of its entry in rows; configs holds each configuration by its SHA-256";
  writeTextFileAtomic((std::filesystem::path(out) / kSetupFile).string(),
                      written.dump(1, ' ', false, json::error_handler_t::replace) + "\n");
}

void RunFolderSetup::write() const {
  const std::string file = (std::filesystem::path(out_) / kSetupFile).string();
  json doc = readSetupFile(file);  // earlier setups stay: rows of other episode sets keep their description
  doc["configs"][config_sha256_] = config_;
  for (const auto& [id, row] : by_episode_) doc["rows"][row.hash] = row.parts;
  writeSetupFile(doc, out_);
}

}  // namespace aonav::evaluation
