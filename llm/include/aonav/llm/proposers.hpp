// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/common/markers.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/llm/answer_parser.hpp"
#include "aonav/llm/llm_client.hpp"
#include "aonav/llm/prompt_template.hpp"

namespace aonav::llm {

/// The low-level question about one view.
struct LowLevelQuery {
  const ObservationView* view = nullptr;   ///< depth and pose (heuristic proposer)
  const ViewMarkers* markers = nullptr;
  const GroundMask* mask = nullptr;
  /// The view with numbered markers (PNG, LLM proposer); "" (not encoded) when the proposer does
  /// not read images (LowLevelProposer::readsImages).
  std::string annotated_png;
  std::string instruction;
  /// No model call for this view runs past it (the step deadline); max() = none.
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
};

/// Longest part of a model's answer quoted back to it in a retry prompt (bytes).
inline constexpr size_t kMaxQuotedAnswerChars = 2000;
/// Longest part of a model's answer kept in results (LowLevelResult::raw_text, proposal.json).
inline constexpr size_t kMaxStoredAnswerChars = 16 * 1024;

/// Accounting of the model calls behind one answer.
struct CallAccount {
  int calls = 0;           ///< calls that returned an answer
  int failed_calls = 0;    ///< calls that returned no answer (HTTP, transport, deadline, size)
  std::vector<std::string> errors;  ///< "<tag>: <message>" of each failed call (redacted)
  long input_tokens = 0;
  long output_tokens = 0;
  double latency_s = 0.0;  ///< summed over calls
  double cost = 0.0;       ///< USD (llm.prices) of the calls sent to the provider; a cassette replay costs nothing
  void add(const LlmResponse& r);
  void addFailure(const std::string& tag, const Error& error);
};

struct LowLevelResult {
  Expected<LowLevelAnswer> answer{Error{"pending", ""}};
  CallAccount account;
  std::string raw_text;  ///< the model's last answer, at most kMaxStoredAnswerChars (empty for offline proposers)
};

/// Proposes waypoints and marker paths per view (AO-Planner's low level). A seam.
class LowLevelProposer {
 public:
  virtual ~LowLevelProposer() = default;
  /// One result per query, in order; queries run concurrently where the implementation can.
  virtual std::vector<LowLevelResult> propose(const std::vector<LowLevelQuery>& queries) = 0;
  virtual std::string name() const = 0;
  /// Whether propose() reads LowLevelQuery::annotated_png. The caller may leave it empty (and skip
  /// encoding it) only when this is false; true unless a proposer says otherwise, so a new one is
  /// never sent an empty image.
  virtual bool readsImages() const { return true; }
};

struct LlmProposerParams {
  int max_waypoints = 3;   ///< in [1, 10]
  bool retry_once = true;  ///< on an unusable answer, ask once more stating the error
};

/// Asks a multimodal LLM (all views in one concurrent batch), parses the answers, and asks once
/// more with the error stated for those that fail. Fallback after that: the view contributes no
/// candidates (as AO-Planner).
class LlmLowLevelProposer final : public LowLevelProposer {
 public:
  /// Borrows `client`, which must outlive this object.
  LlmLowLevelProposer(LlmClient& client, PromptSet prompts, const LlmProposerParams& params = {});
  std::vector<LowLevelResult> propose(const std::vector<LowLevelQuery>& queries) override;
  std::string name() const override { return "llm:" + client_.describe(); }

 private:
  LlmClient& client_;
  PromptSet prompts_;
  LlmProposerParams params_;
};

/// The offline low level: uses only what the view shows (markers, mask, depth). Up to three
/// waypoints spread over the left, centre and right of the view, favouring far markers with ground
/// all around; paths as marker chains from the bottom row. A seeded error model reproduces typical
/// LLM mistakes so the safety layer has real work: corner cutting (a path straight from the bottom
/// row to its waypoint, skipping the chain), waypoints hugging walls (markers at the ground's edge),
/// and markers off the floor (a raised marker, e.g. a table top wrongly segmented as ground, is
/// chosen when one exists).
struct HeuristicProposerParams {
  unsigned seed = 1;
  int max_waypoints = 3;
  double corner_cut_rate = 0.3;   ///< per path, in [0, 1]
  double wall_hug_rate = 0.2;     ///< per waypoint, in [0, 1]
  double off_floor_rate = 0.5;    ///< per view with raised markers, in [0, 1]
  void validate() const;
};

class HeuristicLowLevelProposer final : public LowLevelProposer {
 public:
  explicit HeuristicLowLevelProposer(const HeuristicProposerParams& params = {});
  std::vector<LowLevelResult> propose(const std::vector<LowLevelQuery>& queries) override;
  std::string name() const override { return "heuristic"; }
  bool readsImages() const override { return false; }  ///< markers, mask and depth only

 private:
  HeuristicProposerParams params_;
  unsigned calls_ = 0;
};

/// A candidate path for the PathAgent.
struct Candidate {
  int id = 0;
  ViewDirection view = ViewDirection::kFront;
  Path3 path;                 ///< foot points the robot would follow (W)
  std::string safety;         ///< "free", "repaired", "proven prefix", "provisional", "unchecked"
};

struct PathAgentQuery {
  std::string instruction;
  std::vector<std::string> history;   ///< earlier decisions, oldest first
  /// What the PathAgent may choose, in a fixed order. A model sees candidates[i] as number
  /// first_number + i (consecutive, no gaps), in the prompt and on `images`, whatever the ids: the
  /// ids are the caller's (the executive numbers every proposal of a step, dropped or not), and
  /// their gaps would tell the safety arms apart. PathChoice::candidate is always an id.
  std::vector<Candidate> candidates;
  /// The number candidates[0] is shown as, >= 1: 1 with llm.protocol aonav; with ao-planner the
  /// numbers continue across the episode's decisions (ProposalStep).
  int first_number = 1;
  AgentPose agent;
  /// The views with candidates drawn (PNG, numbered as shown), for LLMs; each "" (not encoded) when
  /// the PathAgent does not read images (PathAgent::readsImages).
  std::vector<std::string> images;
  /// The view of each image (labels under llm.protocol ao-planner); empty = unknown.
  std::vector<ViewDirection> image_views;
  /// The "New Planning" of the episode's earlier answered decisions, oldest first ("" = that answer
  /// had none); llm.protocol ao-planner shows the last one as "Previous Planning".
  std::vector<std::string> plans;
  int decision = 0;                   ///< index of this decision in the episode
  /// No model call runs past it (what is left of the step deadline); max() = none.
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
};

/// PathChoice::candidate when there is nothing safe to choose and stopping would be wrong: the
/// executive recovers (turns and re-observes) instead of stopping.
constexpr int kNoSafeCandidate = -2;

struct PathChoice {
  int candidate = -1;           ///< chosen candidate id, -1 = STOP, kNoSafeCandidate = recover
  std::string thought;          ///< the agent's reasoning; oracle outputs always say "oracle"
  /// The model's "New Planning" when it gave a usable answer ("" = none in it); unset when no
  /// usable answer came (not asked, call failed, unparsable) and for offline agents.
  std::optional<std::string> new_planning;
  CallAccount account;
  std::vector<std::string> notes;  ///< fallbacks taken, parser repairs
};

/// Chooses one candidate or STOP (AO-Planner's high level). A seam.
class PathAgent {
 public:
  virtual ~PathAgent() = default;
  virtual PathChoice choose(const PathAgentQuery& query) = 0;
  virtual std::string name() const = 0;
  /// The request layout it sends (llm.protocol); offline agents send none: kAonav.
  virtual Protocol protocol() const { return Protocol::kAonav; }
  /// Whether choose() reads PathAgentQuery::images. The caller may leave them "" (and skip
  /// encoding them) only when this is false; true unless an agent says otherwise, so a new one is
  /// never sent empty images.
  virtual bool readsImages() const { return true; }
};

/// The LLM PathAgent. The model sees the candidates numbered consecutively from
/// PathAgentQuery::first_number; its answer's number is mapped back to the candidate's id.
/// Unusable answer: one retry with the error stated; then an unknown number takes the first
/// candidate and an unparsable answer stops (AO-Planner's rules). The request's layout is
/// PromptSet::protocol's (llm.protocol).
class LlmPathAgent final : public PathAgent {
 public:
  LlmPathAgent(LlmClient& client, PromptSet prompts);
  PathChoice choose(const PathAgentQuery& query) override;
  std::string name() const override { return "llm:" + client_.describe(); }
  Protocol protocol() const override { return prompts_.protocol; }

 private:
  LlmClient& client_;
  PromptSet prompts_;
};

/// Distance along the walkable surface; +inf when unreachable.
using GeodesicFunction = std::function<double(const Eigen::Vector3d&, const Eigen::Vector3d&)>;

/// Privileged: among the candidates whose end is at least `min_progress` closer to the goal
/// (geodesic), picks the one leaving the least distance plus its length beyond the straight line
/// (a detour costs path length); stops within `stop_distance` of the goal; answers
/// kNoSafeCandidate when no candidate gets closer by `min_progress` (stopping there would be wrong).
class OraclePathAgent final : public PathAgent {
 public:
  OraclePathAgent(GeodesicFunction geodesic, Eigen::Vector3d goal, double stop_distance = 1.0,
                  double min_progress = 0.25);
  PathChoice choose(const PathAgentQuery& query) override;
  std::string name() const override { return "oracle"; }
  bool readsImages() const override { return false; }  ///< the candidates' paths and the geodesic only
  void setGoal(const Eigen::Vector3d& goal) { goal_ = goal; }

 private:
  GeodesicFunction geodesic_;
  Eigen::Vector3d goal_;
  double stop_distance_;
  double min_progress_;
};

/// No privileged information: follows the instruction's direction words in order ("left",
/// "right", "straight", "back"), preferring the longest candidate in the matching view (front
/// when nothing matches), and stops after one decision per instruction clause.
class HeuristicPathAgent final : public PathAgent {
 public:
  PathChoice choose(const PathAgentQuery& query) override;
  std::string name() const override { return "heuristic"; }
  bool readsImages() const override { return false; }  ///< the instruction and the candidates only
};

}  // namespace aonav::llm
