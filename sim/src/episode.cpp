// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/episode.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>
#include <zlib.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::sim {

using nlohmann::json;

std::string readMaybeGzip(const std::string& filename, std::uint64_t max_bytes, const std::string& limit_name) {
  // A FIFO or device (/dev/zero, /dev/stdin) would never end; a directory is no file.
  if (!std::filesystem::is_regular_file(filename)) throw InvalidArgument(filename + ": no such file");
  gzFile file = gzopen(filename.c_str(), "rb");  // reads plain files transparently
  if (file == nullptr) throw InvalidArgument(filename + ": cannot open");
  gzbuffer(file, 1 << 17);
  std::string text;
  std::vector<char> buffer(1 << 16);
  for (;;) {
    const int n = gzread(file, buffer.data(), static_cast<unsigned>(buffer.size()));
    if (n < 0) {
      int code = 0;
      const std::string why = gzerror(file, &code);
      gzclose(file);
      throw InvalidArgument(filename + ": corrupt gzip data (" + why + ")");
    }
    if (n == 0) {
      int code = Z_OK;
      const std::string why = gzerror(file, &code);
      if (code != Z_OK) {  // e.g. a truncated stream: "unexpected end of file"
        gzclose(file);
        throw InvalidArgument(filename + ": corrupt gzip data (" + why + ")");
      }
      break;
    }
    if (text.size() + static_cast<size_t>(n) > max_bytes) {
      gzclose(file);
      throw InvalidArgument(filename + ": more than " + limit_name + " = " + std::to_string(max_bytes) +
                            " bytes (after gunzip; stopped inflating there)");
    }
    text.append(buffer.data(), static_cast<size_t>(n));
  }
  gzclose(file);
  return text;
}

void writeMaybeGzip(const std::string& text, const std::string& filename) {
  const bool gz = filename.size() > 3 && filename.compare(filename.size() - 3, 3, ".gz") == 0;
  if (!gz) {
    writeFileAtomic(filename, text);
    return;
  }
  // Compressed in memory (zlib's gzip wrapper: window bits 15 + 16), then written atomically, so a
  // full disk is a named error and never a truncated .gz.
  z_stream stream{};
  if (deflateInit2(&stream, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    throw InvalidArgument(filename + ": cannot start gzip compression");
  }
  std::string compressed;
  char buffer[1 << 16];
  size_t offset = 0;
  int status = Z_OK;
  do {
    const size_t chunk = std::min<size_t>(text.size() - offset, 1u << 30);
    stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(text.data() + offset));
    stream.avail_in = static_cast<uInt>(chunk);
    offset += chunk;
    const int flush = offset == text.size() ? Z_FINISH : Z_NO_FLUSH;
    do {
      stream.next_out = reinterpret_cast<Bytef*>(buffer);
      stream.avail_out = sizeof(buffer);
      status = deflate(&stream, flush);
      if (status == Z_STREAM_ERROR) {
        deflateEnd(&stream);
        throw InvalidArgument(filename + ": gzip compression failed");
      }
      compressed.append(buffer, sizeof(buffer) - stream.avail_out);
    } while (stream.avail_out == 0);
  } while (status != Z_STREAM_END);
  deflateEnd(&stream);
  writeFileAtomic(filename, compressed);
}

double habitatRotationToYaw(const Eigen::Vector4d& q) {
  const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
  const Eigen::Vector3d forward_h = rotation.normalized() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d forward_w = yUpToZUp(forward_h);
  return std::atan2(forward_w.y(), forward_w.x());
}

Eigen::Vector4d yawToHabitatRotation(double yaw) {
  const double theta = wrapToPi(yaw - kPi / 2);  // Habitat heading about +y
  return {0.0, std::sin(theta / 2), 0.0, std::cos(theta / 2)};
}

const Episode* EpisodeSet::find(const std::string& episode_id) const {
  for (const Episode& e : episodes) {
    if (e.episode_id == episode_id) return &e;
  }
  return nullptr;
}

namespace {

std::string idText(const json& j) { return j.is_string() ? j.get<std::string>() : j.dump(); }

json idJson(const std::string& id) {
  if (!id.empty() && id.find_first_not_of("0123456789") == std::string::npos && id.size() < 18) {
    return std::stoll(id);
  }
  return id;
}

Eigen::Vector3d vec3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw InvalidArgument(where + " = " + j.dump() + ": expected [x, y, z]");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    if (!j[k].is_number()) throw InvalidArgument(where + " = " + j.dump() + ": not a number");
    v[k] = j[k].get<double>();
  }
  return yUpToZUp(v);
}

json toJson(const Eigen::Vector3d& w) {
  const Eigen::Vector3d h = zUpToYUp(w);
  return {h.x(), h.y(), h.z()};
}

// nlohmann's get<int> casts any number, and a float out of int's range is undefined behaviour.
int intValue(const json& j, const std::string& where) {
  if (!j.is_number_integer() || j.get<std::int64_t>() < std::numeric_limits<int>::min() ||
      (j.is_number_unsigned() ? j.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<int>::max())
                              : j.get<std::int64_t>() > std::numeric_limits<int>::max())) {
    throw InvalidArgument(where + " = " + shortPrefix(j.dump()) + ": expected an integer in int's range");
  }
  return j.get<int>();
}

std::vector<int> intList(const json& j, const std::string& where) {
  if (!j.is_array()) throw InvalidArgument(where + ": expected a list of integers");
  std::vector<int> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) out.push_back(intValue(j[i], where + "[" + std::to_string(i) + "]"));
  return out;
}

json parseDocument(const std::string& filename, std::uint64_t max_bytes) {
  const std::string text = readMaybeGzip(filename, max_bytes);
  requireJsonNesting(text, filename);
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse errors and numbers out of range
    throw InvalidArgument(filename + ": not valid JSON: " + e.what());
  }
}

const json& field(const json& o, const char* name, const std::string& where) {
  if (!o.contains(name)) throw InvalidArgument(where + ": missing field \"" + name + "\"");
  return o.at(name);
}

}  // namespace

EpisodeSet readEpisodes(const std::string& filename, std::uint64_t max_bytes) {
  const json doc = parseDocument(filename, max_bytes);
  if (!doc.is_object() || !doc.contains("episodes") || !doc["episodes"].is_array()) {
    throw InvalidArgument(filename + ": expected an object with an \"episodes\" array");
  }
  EpisodeSet set;
  json rest = doc;
  rest.erase("episodes");
  if (!rest.empty()) set.extra_json = rest.dump();
  sceneFrames(set, filename);  // a bad scene_load is refused now, naming the file
  const json& episodes = doc["episodes"];
  set.episodes.reserve(episodes.size());
  // Episode ids key predictions, results and --episode-ids: a second episode of the same id would be
  // scored with the first one's prediction.
  std::map<std::string, size_t> first_index;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const std::string where = filename + ": episodes[" + std::to_string(i) + "]";
    const json& e = episodes[i];
    if (!e.is_object()) throw InvalidArgument(where + ": not an object");
    try {
      Episode ep;
      ep.episode_id = idText(field(e, "episode_id", where));
      // Ids name output folders (choices/episode_ID, case folders): only characters that cannot
      // leave a folder or break a line (R2R-CE and RxR-CE ids are integers).
      if (ep.episode_id.empty() || ep.episode_id.size() > 128 ||
          ep.episode_id.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") !=
              std::string::npos ||
          ep.episode_id.find_first_not_of('.') == std::string::npos) {
        throw InvalidArgument(where + ".episode_id = " + shortPrefix(ep.episode_id, 40) +
                              ": expected 1-128 letters, digits, '_', '.' or '-' (not only dots)");
      }
      if (e.contains("trajectory_id")) ep.trajectory_id = idText(e["trajectory_id"]);
      ep.scene_id = field(e, "scene_id", where).get<std::string>();
      ep.start.p_WB = vec3(field(e, "start_position", where), where + ".start_position");
      const json& rot = field(e, "start_rotation", where);
      if (!rot.is_array() || rot.size() != 4) {
        throw InvalidArgument(where + ".start_rotation = " + rot.dump() + ": expected [x, y, z, w]");
      }
      ep.start.yaw = habitatRotationToYaw({rot[0].get<double>(), rot[1].get<double>(),
                                           rot[2].get<double>(), rot[3].get<double>()});
      if (e.contains("goals")) {
        for (size_t g = 0; g < e["goals"].size(); ++g) {
          const json& goal = e["goals"][g];
          EpisodeGoal eg;
          eg.position = vec3(field(goal, "position", where), where + ".goals[" + std::to_string(g) + "].position");
          if (goal.contains("radius") && goal["radius"].is_number()) eg.radius = goal["radius"].get<double>();
          ep.goals.push_back(eg);
        }
      }
      if (e.contains("reference_path")) {
        for (size_t p = 0; p < e["reference_path"].size(); ++p) {
          ep.reference_path.push_back(vec3(e["reference_path"][p], where + ".reference_path[" + std::to_string(p) + "]"));
        }
      }
      if (e.contains("instruction")) {
        const json& ins = e["instruction"];
        if (ins.contains("instruction_text")) ep.instruction = ins["instruction_text"].get<std::string>();
        if (ins.contains("instruction_tokens")) {
          ep.instruction_tokens = intList(ins["instruction_tokens"], where + ".instruction.instruction_tokens");
        }
        if (ins.contains("language")) {
          if (!ins["language"].is_string()) {
            throw InvalidArgument(where + ".instruction.language = " + shortPrefix(ins["language"].dump()) +
                                  ": expected a string such as \"en-US\"");
          }
          ep.language = ins["language"].get<std::string>();
        }
      }
      if (e.contains("info") && e["info"].contains("geodesic_distance")) {
        ep.geodesic_distance = e["info"]["geodesic_distance"].get<double>();
      }
      json extra = e;
      for (const char* k : {"episode_id", "trajectory_id", "scene_id", "start_position", "start_rotation",
                            "goals", "reference_path", "instruction", "info"}) {
        extra.erase(k);
      }
      if (!extra.empty()) ep.extra_json = extra.dump();
      const auto [seen, added] = first_index.emplace(ep.episode_id, i);
      if (!added) {
        throw InvalidArgument(where + ".episode_id = " + ep.episode_id + ": also the id of episodes[" +
                              std::to_string(seen->second) + "] (ids must be unique)");
      }
      set.episodes.push_back(std::move(ep));
    } catch (const json::exception& ex) {
      throw InvalidArgument(where + ": " + ex.what());
    }
  }
  return set;
}

namespace {

constexpr const char* kSceneLoadKey = "scene_load";

SceneFrame checkedFrame(const json& entry, const std::string& where) {
  if (!entry.is_object() || !entry.contains("scale") || !entry.contains("up")) {
    throw InvalidArgument(where + " = " + shortPrefix(entry.dump()) + ": expected {\"scale\": S, \"up\": \"y\" or \"z\"}");
  }
  const json& scale = entry["scale"];
  const json& up = entry["up"];
  if (!scale.is_number() || !(scale.get<double>() > 0.0 && scale.get<double>() <= 1000.0)) {
    throw InvalidArgument(where + ".scale = " + shortPrefix(scale.dump()) + ": expected a number in (0, 1000]");
  }
  if (!up.is_string() || (up.get<std::string>() != "y" && up.get<std::string>() != "z")) {
    throw InvalidArgument(where + ".up = " + shortPrefix(up.dump()) + ": expected \"y\" or \"z\"");
  }
  return {scale.get<double>(), up.get<std::string>()};
}

}  // namespace

std::map<std::string, SceneFrame> sceneFrames(const EpisodeSet& set, const std::string& where) {
  std::map<std::string, SceneFrame> frames;
  if (set.extra_json.empty()) return frames;
  const json rest = json::parse(set.extra_json, nullptr, false);
  if (!rest.is_object() || !rest.contains(kSceneLoadKey)) return frames;
  const json& load = rest[kSceneLoadKey];
  if (!load.is_object()) {
    throw InvalidArgument(where + ": scene_load = " + shortPrefix(load.dump()) +
                          ": expected {scene_id: {\"scale\", \"up\"}}");
  }
  for (const auto& [scene_id, entry] : load.items()) {
    frames[scene_id] = checkedFrame(entry, where + ": scene_load[\"" + shortPrefix(scene_id) + "\"]");
  }
  return frames;
}

void setSceneFrame(EpisodeSet& set, const std::string& scene_id, const SceneFrame& frame) {
  const json entry = {{"scale", frame.scale}, {"up", frame.up}};
  checkedFrame(entry, "scene_load[\"" + shortPrefix(scene_id) + "\"]");
  json rest = set.extra_json.empty() ? json::object() : json::parse(set.extra_json);
  rest[kSceneLoadKey][scene_id] = entry;
  set.extra_json = rest.dump();
}

void writeEpisodes(const EpisodeSet& set, const std::string& filename) {
  json doc = set.extra_json.empty() ? json::object() : json::parse(set.extra_json);
  json episodes = json::array();
  for (const Episode& ep : set.episodes) {
    json e = ep.extra_json.empty() ? json::object() : json::parse(ep.extra_json);
    e["episode_id"] = idJson(ep.episode_id);
    if (!ep.trajectory_id.empty()) e["trajectory_id"] = idJson(ep.trajectory_id);
    e["scene_id"] = ep.scene_id;
    e["start_position"] = toJson(ep.start.p_WB);
    const Eigen::Vector4d q = yawToHabitatRotation(ep.start.yaw);
    e["start_rotation"] = {q[0], q[1], q[2], q[3]};
    e["info"] = {{"geodesic_distance", ep.geodesic_distance}};
    json goals = json::array();
    for (const EpisodeGoal& g : ep.goals) goals.push_back({{"position", toJson(g.position)}, {"radius", g.radius}});
    e["goals"] = goals;
    json path = json::array();
    for (const auto& p : ep.reference_path) path.push_back(toJson(p));
    e["reference_path"] = path;
    e["instruction"] = {{"instruction_text", ep.instruction}, {"instruction_tokens", ep.instruction_tokens}};
    episodes.push_back(e);
  }
  doc["episodes"] = episodes;
  writeMaybeGzip(doc.dump(), filename);
}

std::map<std::string, GroundTruth> readGroundTruth(const std::string& filename, std::uint64_t max_bytes) {
  const json doc = parseDocument(filename, max_bytes);
  if (!doc.is_object()) throw InvalidArgument(filename + ": expected {episode_id: {...}}");
  std::map<std::string, GroundTruth> out;
  for (const auto& [id, entry] : doc.items()) {
    const std::string where = filename + ": \"" + id + "\"";
    GroundTruth gt;
    try {
      for (size_t i = 0; i < field(entry, "locations", where).size(); ++i) {
        gt.locations.push_back(vec3(entry["locations"][i], where + ".locations[" + std::to_string(i) + "]"));
      }
      if (entry.contains("actions")) gt.actions = intList(entry["actions"], where + ".actions");
      if (entry.contains("forward_steps")) gt.forward_steps = intValue(entry["forward_steps"], where + ".forward_steps");
    } catch (const json::exception& ex) {
      throw InvalidArgument(where + ": " + ex.what());
    }
    out[id] = std::move(gt);
  }
  return out;
}

void writeGroundTruth(const std::map<std::string, GroundTruth>& gt, const std::string& filename) {
  json doc = json::object();
  for (const auto& [id, entry] : gt) {
    json locations = json::array();
    for (const auto& p : entry.locations) locations.push_back(toJson(p));
    doc[id] = {{"locations", locations}, {"actions", entry.actions}, {"forward_steps", entry.forward_steps}};
  }
  writeMaybeGzip(doc.dump(), filename);
}

std::vector<std::string> tokenizeInstruction(const std::string& text) {
  std::string sentence;
  sentence.reserve(text.size() + 8);
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(text[i])));
    // habitat first puts a blank before every "'s" (after lowering the case), then drops ',' and '?'.
    if (c == '\'' && i + 1 < text.size() && std::tolower(static_cast<unsigned char>(text[i + 1])) == 's') {
      sentence += ' ';
    }
    if (c != ',' && c != '?') sentence += c;
  }
  auto word = [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 0x80 || std::isalnum(u) || c == '_' || c == '-';
  };
  auto blank = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  std::vector<std::string> tokens;
  size_t i = 0;
  while (i < sentence.size()) {
    const bool in_word = word(sentence[i]);
    size_t j = i;
    while (j < sentence.size() && word(sentence[j]) == in_word) ++j;
    // A run is stripped of its blanks at both ends (Python's str.strip), and dropped when nothing is left.
    size_t a = i, b = j;
    while (a < b && blank(sentence[a])) ++a;
    while (b > a && blank(sentence[b - 1])) --b;
    if (a < b) tokens.push_back(sentence.substr(a, b - a));
    i = j;
  }
  return tokens;
}

InstructionVocabulary::InstructionVocabulary(std::vector<std::string> word_list, const std::string& where)
    : words_(std::move(word_list)) {
  for (size_t i = 0; i < words_.size(); ++i) {
    if (!index_.emplace(words_[i], static_cast<int>(i)).second) {
      throw InvalidArgument(where + ".word_list[" + std::to_string(i) + "] = \"" + shortPrefix(words_[i], 40) +
                            "\": repeats an earlier word");
    }
  }
  for (const char* special : {"<pad>", "<unk>"}) {
    if (index_.count(special) == 0) throw InvalidArgument(where + ".word_list: no \"" + special + "\"");
  }
  pad_ = index_.at("<pad>");
  unknown_ = index_.at("<unk>");
}

InstructionVocabulary InstructionVocabulary::fromInstructions(const std::vector<std::string>& instructions) {
  std::vector<std::string> words = {"<pad>", "<unk>", "<s>", "</s>"};
  std::vector<std::string> seen;
  for (const std::string& text : instructions) {
    for (std::string& token : tokenizeInstruction(text)) seen.push_back(std::move(token));
  }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (std::string& w : seen) {
    if (std::find(words.begin(), words.end(), w) == words.end()) words.push_back(std::move(w));
  }
  return InstructionVocabulary(std::move(words));
}

std::optional<InstructionVocabulary> InstructionVocabulary::fromSetJson(const std::string& extra_json,
                                                                        const std::string& where) {
  if (extra_json.empty()) return std::nullopt;
  const json doc = json::parse(extra_json);
  if (!doc.is_object() || !doc.contains("instruction_vocab")) return std::nullopt;
  const json& vocab = doc["instruction_vocab"];
  const std::string name = where + ": instruction_vocab";
  if (!vocab.is_object() || !vocab.contains("word_list") || !vocab["word_list"].is_array()) {
    throw InvalidArgument(name + ": expected an object with a \"word_list\" list");
  }
  std::vector<std::string> words;
  for (size_t i = 0; i < vocab["word_list"].size(); ++i) {
    const json& w = vocab["word_list"][i];
    if (!w.is_string()) {
      throw InvalidArgument(name + ".word_list[" + std::to_string(i) + "] = " + shortPrefix(w.dump(), 40) +
                            ": expected a string");
    }
    words.push_back(w.get<std::string>());
  }
  return InstructionVocabulary(std::move(words), name);
}

int InstructionVocabulary::index(const std::string& word) const {
  const auto it = index_.find(word);
  return it == index_.end() ? unknown_ : it->second;
}

std::vector<int> InstructionVocabulary::tokens(const std::string& text) const {
  std::vector<int> out;
  for (const std::string& token : tokenizeInstruction(text)) out.push_back(index(token));
  return out;
}

std::string InstructionVocabulary::toJson() const {
  json stoi = json::object();
  for (size_t i = 0; i < words_.size(); ++i) stoi[words_[i]] = static_cast<int>(i);
  const json doc = {{"word_list", words_},         {"word2idx_dict", stoi}, {"itos", words_},
                    {"stoi", stoi},                {"num_vocab", words_.size()},
                    {"UNK_INDEX", unknown_},       {"PAD_INDEX", pad_}};
  return doc.dump();
}

}  // namespace aonav::sim
