// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/common/scene_loading.hpp"

namespace aonav::sim {

struct EpisodeGoal {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< in W (z up)
  double radius = 3.0;                                 ///< success radius (m)
};

/// An R2R-CE episode, converted to W (z up) at the file boundary: Habitat's y-up positions via
/// yUpToZUp, and its rotation (yaw 0 facing -z, counter-clockwise) to our yaw about +z.
struct Episode {
  std::string episode_id;          ///< as text; numeric ids are written back as numbers
  std::string trajectory_id;
  std::string scene_id;            ///< "mp3d/{scan}/{scan}.glb", a mesh path, or "builtin:K"
  AgentPose start;
  std::vector<EpisodeGoal> goals;
  Path3 reference_path;
  std::string instruction;
  std::vector<int> instruction_tokens;  ///< R2R-CE's; RxR-CE files have none
  std::string language;            ///< RxR-CE's instruction.language ("en-US", "hi-IN"...); empty for R2R-CE
  double geodesic_distance = 0.0;  ///< info.geodesic_distance (m)
  std::string extra_json;          ///< other fields of the episode object, kept verbatim
};

struct EpisodeSet {
  std::vector<Episode> episodes;
  std::string extra_json;  ///< other top-level fields (e.g. instruction_vocab, scene_load), kept verbatim
  const Episode* find(const std::string& episode_id) const;
};

/// How a scene was loaded when episodes were made on it: their positions are metres of W only for
/// a scene loaded the same way.
struct SceneFrame {
  double scale = 1.0;    ///< file units to metres (sim.scale), in (0, 1000]; 1 for builtin scenes
  std::string up = "z";  ///< "y" or "z", the file's up axis as loaded (sim.up resolved); "z" for builtin scenes
  bool operator==(const SceneFrame& other) const { return scale == other.scale && up == other.up; }
};
/// The top-level `scene_load` of an episode file aonav wrote, {scene_id: {"scale", "up"}} (VLN-CE's
/// loader reads only `episodes` and `instruction_vocab`); empty for files without it (R2R-CE,
/// RxR-CE). readEpisodes checks it. @throws InvalidArgument naming `where`, the field and the value.
std::map<std::string, SceneFrame> sceneFrames(const EpisodeSet& set, const std::string& where);
/// Records in the set's `scene_load` how `scene_id` was loaded (written by writeEpisodes).
/// @throws InvalidArgument naming the field when `frame` is out of range.
void setSceneFrame(EpisodeSet& set, const std::string& scene_id, const SceneFrame& frame);

/// Default limit on an episode or ground-truth file's bytes after gunzip (config
/// sim.max_episode_file_bytes; common's, which the runtime's configuration uses).
using aonav::kDefaultMaxEpisodeFileBytes;

/// Reads an R2R-CE or RxR-CE episode file (.json or .json.gz) of at most `max_bytes` after gunzip,
/// JSON nested at most kMaxJsonNesting deep. RxR-CE's instruction has `language` and no
/// `instruction_tokens`, and its `info` no `geodesic_distance` (left 0). @throws InvalidArgument naming the file, the episode index
/// and the field, or the limit (sim.max_episode_file_bytes).
EpisodeSet readEpisodes(const std::string& filename, std::uint64_t max_bytes = kDefaultMaxEpisodeFileBytes);
/// Writes .json, or gzip when the name ends in .gz. @throws InvalidArgument when it cannot.
void writeEpisodes(const EpisodeSet& set, const std::string& filename);

/// One entry of a `{split}_gt.json.gz` file (R2R-CE) or `{split}_{role}_gt.json.gz` (RxR-CE: the
/// same keys).
struct GroundTruth {
  Path3 locations;          ///< dense ground-truth trajectory, W
  std::vector<int> actions; ///< Habitat action ids
  int forward_steps = 0;
};

/// Reads a ground-truth file, checked and limited as readEpisodes. @throws InvalidArgument.
std::map<std::string, GroundTruth> readGroundTruth(const std::string& filename,
                                                   std::uint64_t max_bytes = kDefaultMaxEpisodeFileBytes);
void writeGroundTruth(const std::map<std::string, GroundTruth>& gt, const std::string& filename);

/// VLN-CE's instruction tokenizer (habitat's VocabDict.tokenize, which made R2R-CE's tokens): lower
/// case, " 's" split off, ',' and '?' removed, then split at every run of characters that are neither
/// word characters ([A-Za-z0-9_], and bytes >= 0x80 as Python's \w takes letters) nor '-'; the runs
/// themselves are tokens once stripped of blanks ("rug. Wait" gives "rug", ".", "wait").
std::vector<std::string> tokenizeInstruction(const std::string& text);

/// R2R-CE's `instruction_vocab`: the word list, with each word's index its position. Unknown words
/// map to the index of "<unk>", as in habitat's VocabDict.tokenize_and_index.
class InstructionVocabulary {
 public:
  /// @throws InvalidArgument naming `where` when a word repeats or "<pad>" or "<unk>" is missing.
  explicit InstructionVocabulary(std::vector<std::string> word_list, const std::string& where = "instruction_vocab");
  /// "<pad>" 0, "<unk>" 1, "<s>" 2, "</s>" 3 (R2R-CE's first four), then every token of the
  /// instructions once, sorted by byte (Python's order for UTF-8 text).
  static InstructionVocabulary fromInstructions(const std::vector<std::string>& instructions);
  /// The file's vocabulary (`instruction_vocab.word_list` of an EpisodeSet's extra_json), if it has one.
  /// @throws InvalidArgument naming `where` when the field is there but not a list of words.
  static std::optional<InstructionVocabulary> fromSetJson(const std::string& extra_json, const std::string& where);

  const std::vector<std::string>& words() const { return words_; }
  int index(const std::string& word) const;
  int unknownIndex() const { return unknown_; }
  int padIndex() const { return pad_; }
  /// tokenizeInstruction(text) as indices: R2R-CE's `instruction_tokens` (not padded; VLN-CE pads
  /// when it builds the observation).
  std::vector<int> tokens(const std::string& text) const;
  /// The JSON object R2R-CE writes: word_list, word2idx_dict, itos, stoi, num_vocab, UNK_INDEX, PAD_INDEX.
  std::string toJson() const;

 private:
  std::vector<std::string> words_;
  std::map<std::string, int> index_;
  int unknown_ = 1;
  int pad_ = 0;
};

/// Habitat quaternion [x, y, z, w] (y up) to our yaw about +z, and back (pure yaw).
double habitatRotationToYaw(const Eigen::Vector4d& xyzw);
Eigen::Vector4d yawToHabitatRotation(double yaw);

/// Reads a whole regular file, gunzipping when it is gzip, and stops inflating past `max_bytes`.
/// @throws InvalidArgument naming the file, or `limit_name` and the limit when it is larger.
std::string readMaybeGzip(const std::string& filename, std::uint64_t max_bytes = kDefaultMaxEpisodeFileBytes,
                          const std::string& limit_name = "sim.max_episode_file_bytes");
/// Writes text, gzip-compressed when the name ends in .gz.
void writeMaybeGzip(const std::string& text, const std::string& filename);

}  // namespace aonav::sim
