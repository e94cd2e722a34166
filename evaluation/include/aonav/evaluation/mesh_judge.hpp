// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "aonav/evaluation/judge_stats.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/navigation.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/scene.hpp"

namespace aonav::evaluation {

/// The ground-truth judge of a run: the navigation nodes call it through executive's
/// DecisionObserver hook; the runtime itself needs no scene and knows nothing of what the judge
/// finds. Every candidate of every decision is judged against the scene mesh (CandidateJudgement,
/// the validator's true/false positives and negatives, repaired paths that truly collide; a miss or
/// colliding repair that only the unknown-space policy allowed counts as unobserved; a truly free
/// one the validator refused is a false alarm, counted under its reason, JudgeStats::FalseAlarms,
/// with the reason in CandidateJudgement::refusal), and every executed FORWARD by the
/// displacement that happened (contact_collisions, bare robot). With a capture folder, every
/// decision where a raw proposal truly collided, the validator missed or a repair failed, and every
/// executed move that truly collided, is written there as a regression case (see regression.hpp).
/// What it finds accumulates in judged() (one judge per episode).
class MeshJudge final : public executive::DecisionObserver {
 public:
  /// `config` must outlive the judge. `capture_dir` "" = no capture.
  MeshJudge(std::shared_ptr<const sim::Scene> scene, const executive::AonavConfig& config, std::string capture_dir = "");

  void onDecision(const executive::StepProposal& proposal, executive::NavigationContext& ctx) override;
  void onFollow(const executive::ProposalCandidate& chosen, executive::NavigationContext& ctx) override;
  void onAction(Action action, const AgentPose& before, const AgentPose& after,
                executive::NavigationContext& ctx) override;
  void onFollowEnd(const std::string& how, int actions, executive::NavigationContext& ctx) override;

  /// What the judge found so far: its counters, the candidates' ground truth, the contacts.
  const EpisodeJudgement& judged() const { return judged_; }

 private:
  void capture(executive::NavigationContext& ctx, const std::string& suffix, const std::string& description,
               std::vector<std::string> tags, std::vector<evaluation::CaseProposal> proposals);

  std::shared_ptr<const sim::Scene> scene_;
  const executive::AonavConfig& config_;
  std::string capture_dir_;
  /// The candidate FollowPath follows (onFollow), for a captured move; nullopt from each decision
  /// until FollowPath starts on its choice.
  std::optional<executive::ProposalCandidate> followed_;
  /// Whether followed_ is a provisional candidate that is truly free (counted at its end).
  bool followed_provisional_free_ = false;
  EpisodeJudgement judged_;
};

/// The PathAgent's view of each decision's choice: the usable candidates drawn on the chosen one's
/// view, with the chosen path highlighted. The first decision's goes into the context's
/// first_choice_image, and with `keep_all` every decision's into its choice_images.
class ChoiceImages final : public executive::DecisionObserver {
 public:
  explicit ChoiceImages(bool keep_all) : keep_all_(keep_all) {}
  void onDecision(const executive::StepProposal& proposal, executive::NavigationContext& ctx) override;

 private:
  bool keep_all_;
};

/// runEpisode with the scene's MeshJudge (capturing into `capture_dir` when not empty) and
/// ChoiceImages observing it: the episode as `aonav run` records it, with what the judge found in
/// EpisodeOutcome::judged (its Groot2 replay file in `btlog` when not empty, see
/// executive::EpisodeHooks).
EpisodeOutcome runJudgedEpisode(const sim::Episode& episode, std::shared_ptr<const sim::Scene> scene,
                                const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                                const std::string& transition_log, const std::string& capture_dir = "",
                                bool keep_choice_images = false, const std::string& btlog = "");

}  // namespace aonav::evaluation
