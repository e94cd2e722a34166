// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aonav/bt/bt_factory.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/planning/execution_guard.hpp"
#include "aonav/common/environment.hpp"
#include "aonav/common/trajectory.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::executive {

/// The execution guard's parameters of a configuration: the controller's steps
/// (control.forward_step, control.turn_angle) and executive.guard_padding.
planning::GuardParams guardParamsFor(const AonavConfig& config);

/// The runtime's counters of one episode, beyond the VLN-CE metrics: what the robot itself did and
/// can know (a judge's ground-truth counts are evaluation::JudgeStats).
struct EpisodeStats {
  int decisions = 0;
  int candidates = 0;
  int usable_candidates = 0;
  int repairs = 0;
  double added_length_m = 0.0;
  int decisions_without_usable = 0;  ///< decisions at which no candidate was usable (none at all included)
  int guarded_steps = 0;    ///< actions the execution guard judged before they ran (FollowPath)
  int guard_stops = 0;      ///< paths stopped by the guard before an action it could not prove
  /// of which provisional paths stopped after at least one action (safety.provisional): the
  /// horizon reached, FollowPath succeeded and the tree decided again
  int provisional_horizons = 0;
  int recoveries = 0;
  int give_ups = 0;         ///< episodes ended by GiveUp (decision cap or recoveries exhausted)
  int fallback_proposals = 0;
  int footprint_clears = 0;  ///< occupied voxels cleared where the robot stood (executive.clear_footprint)
  llm::CallAccount llm;
  double step_overhead_s = 0.0;  ///< proposal steps' wall time minus model time
  double llm_wait_s = 0.0;
  int llm_failed_steps = 0;  ///< proposal steps whose model calls all failed (StepProposal::llm_failed)
  std::string llm_error;     ///< the last failed call of such a step (redacted), empty when none
};

/// The PathAgent's view of one decision: the usable candidates drawn on the chosen one's view.
struct ChoiceImage {
  int decision = 0;   ///< 1-based
  int candidate = 0;  ///< the chosen candidate's id
  ViewDirection view = ViewDirection::kFront;
  RgbImage image;
};

/// One decision as it was taken: where the robot stood, every candidate (raw and after the
/// safety layer, with the validator's and the repairer's verdicts) and the choice.
struct DecisionRecord {
  int decision = 0;      ///< 1-based
  int step = 0;          ///< actions taken before the decision
  AgentPose agent;       ///< the robot's pose when it decided (W)
  std::string provider;  ///< "primary" or "fallback"
  std::vector<ProposalCandidate> candidates;
  int choice = -1;       ///< the chosen candidate's id; -1 = STOP, llm::kNoSafeCandidate = none usable
  std::string thought;   ///< the PathAgent's reasoning, as it answered
  /// How FollowPath's following of the choice ended: "completed", "guard_stop" (after `followed`
  /// actions), "collided", "episode_end" (the episode ended on the way: the step cap); "" when it
  /// was not followed (STOP, nothing usable, halted).
  std::string follow;
  int followed = 0;      ///< actions FollowPath executed of the choice
};

/// The step's proposal as it travels between the navigation nodes: Propose writes it on its
/// `proposal` output port, StopChosen, HasSafeCandidate and FollowPath read it on theirs (the
/// blackboard key "proposal" unless the tree remaps them). Immutable once written; null from the
/// start of a decision until it has a proposal, and after a recovery (TurnAndReobserve) dropped it.
using SharedProposal = std::shared_ptr<const StepProposal>;

struct NavigationContext;

/// The hook through which what judges and records a run (evaluation/) sees an episode: the
/// navigation nodes call it; the runtime needs none. An observer keeps what it finds itself (the
/// mesh judge its evaluation::EpisodeJudgement) and may add to the context's choice images; what
/// the robot does never depends on it.
class DecisionObserver {
 public:
  /// `images_before_action`: whether onAction reads the images of ctx.observation (the observation
  /// before the action). Only then are they rendered before the step when the environment deferred
  /// them; without it onAction sees the pose, step and cameras of that observation, images possibly
  /// empty (never another pose's).
  explicit DecisionObserver(bool images_before_action = false) : images_before_action_(images_before_action) {}
  virtual ~DecisionObserver() = default;
  bool readsImagesBeforeAction() const { return images_before_action_; }
  /// After each decision's proposal step, once the decision is counted (ctx.stats.decisions),
  /// recorded (ctx.decisions.back()) and in the history, before the tree acts on it.
  virtual void onDecision(const StepProposal& proposal, NavigationContext& ctx) = 0;
  /// When FollowPath starts following `chosen` (the usable chosen candidate of the proposal on its
  /// port), before its first action: the path every action until the next call belongs to.
  virtual void onFollow(const ProposalCandidate& /*chosen*/, NavigationContext& /*ctx*/) {}
  /// After each executed action, before the context takes the new observation (ctx.actions and
  /// ctx.observation are still those before it): the robot's pose before and after the step.
  virtual void onAction(Action /*action*/, const AgentPose& /*before*/, const AgentPose& /*after*/,
                        NavigationContext& /*ctx*/) {}
  /// When FollowPath's following of the chosen candidate (the one onFollow saw) ends: `how` is
  /// "completed", "guard_stop", "collided" or "episode_end", after `actions` executed actions. Not
  /// called when the node is halted.
  virtual void onFollowEnd(const std::string& /*how*/, int /*actions*/, NavigationContext& /*ctx*/) {}

 private:
  bool images_before_action_;
};

/// The services the navigation tree's nodes share during one episode (environment, configuration,
/// components, map, controller, observers) and its accounting (stats, records). What one node
/// produces for another (the proposal, the guard's verdict) travels on their ports, not here.
struct NavigationContext {
  NavigationContext(Environment& environment, const AonavConfig& config, Components& primary,
                    Components* fallback, std::vector<DecisionObserver*> observers = {});

  Environment& env;
  const AonavConfig& config;
  Components& primary;
  Components* fallback;
  std::vector<DecisionObserver*> observers;  ///< called in order (not owned)
  /// Makes the validator of every proposal step and of the execution guard: the octree validator
  /// of the live map with the map's sub-voxel evidence (the mesh judge in the oracle arm).
  ValidatorFactory validators;
  perception::OccupancyMapBuilder map;
  control::RotateThenForwardController controller;
  /// The current observation: its pose, step and cameras always; its images only when
  /// images_pending is false. Whatever reads images reads them through observed().
  Observation observation;
  /// The environment deferred the current observation's images (Environment::stepDeferred):
  /// observed() asks for them. A TURN followed by another action is never rendered.
  bool images_pending = false;
  std::string instruction;
  std::vector<std::string> history;
  std::vector<Eigen::Vector3d> decision_positions;
  std::vector<DecisionRecord> decisions;
  /// What the robot did, as the environment answered: the position after reset (set by
  /// runEpisode) and after each action that was a step, the steps, STOP, the collided moves.
  Trajectory trajectory;
  std::vector<double> yaws;      ///< the robot's yaw (rad, W) at each trajectory position
  std::vector<bool> collided;    ///< whether the move to each trajectory position collided (navmesh)
  EpisodeStats stats;
  Path3 collision_positions;     ///< where the environment reported a collided move
  std::optional<RgbImage> first_choice_image;  ///< the PathAgent's view of the first decision's choice (an observer's)
  std::vector<ChoiceImage> choice_images;      ///< every decision's (an observer's, when it keeps them)
  int actions = 0;
  std::string episode_id;
  int mapped_step = -1;
  /// Set when a map insertion failed: the map may hold part of that observation (and not its
  /// footprint clearing), so every later awaitMap() refuses it and nothing is judged on it again.
  std::string map_error;
  size_t progress_window_start = 0;  ///< CheckProgress looks at decisions from here (reset by recoveries)
  bool done = false;
  bool stopped = false;
  bt::Tree* tree = nullptr;      ///< the running tree, whose tick budget each step renews (may be null)
  /// The one proposal the nodes may act on, by identity (never dereferenced): the last Propose's,
  /// until the next Propose tick or a recovery. A reader takes the proposal on its port only when it
  /// is this one, so whatever keys and scopes a tree wires its ports to, a proposal an earlier
  /// decision left on another key is never followed (fail closed).
  const StepProposal* current_proposal = nullptr;

  /// Sends one action to the environment and records what happened. The environment may defer the
  /// new observation's images (the result's images_deferred, images_pending): read them through
  /// observed().
  StepResult act(Action action);
  /// The current observation with its images, asked of the environment when it deferred them.
  /// Fail closed: aborts when the environment's answer is not for the observation's step and pose
  /// (the robot has moved since: those images are gone, never replaced by another pose's).
  const Observation& observed();
  /// A step of the robot (an action or a decision): renews the tree's tick budget.
  void stepped();
  /// Inserts the current observation into the map (waits for a started update first).
  void updateMap();
  /// Starts inserting the current observation into the map on its own thread (the UpdateMap
  /// node), so that it runs while the step's low-level model calls are in flight; nothing may
  /// read `map` until awaitMap() returned. Does nothing when the observation is already mapped.
  void startMapUpdate();
  /// Waits for a started map update and returns the live map; rethrows the update's error, and
  /// throws once any insertion of the episode failed (map_error: the map is incomplete).
  std::shared_ptr<const octomap::OcTree> awaitMap();

  /// The update startMapUpdate() started (last member: destroyed, so waited for, first).
  AsyncMapUpdate map_update;
};

/// Registers the navigation nodes (EpisodeDone, UpdateMap, Propose, StopChosen, CallStop,
/// HasSafeCandidate, FollowPath, CheckProgress, TurnAndReobserve, DecisionLimitReached, GiveUp) and
/// declares their ports (Propose: provider = primary | fallback; CheckProgress: window in [1, 1000],
/// min_distance in [0, 1000] m; TurnAndReobserve: degrees in (0, 360]). Data travels on ports with
/// a default key, which a tree may remap: Propose's output `proposal` (a SharedProposal, default
/// "{proposal}") is the input `proposal` of StopChosen, HasSafeCandidate and FollowPath and the
/// output TurnAndReobserve clears; FollowPath's output `guard` (a planning::GuardedAction, default
/// "{guard}") is the execution guard's verdict on the last action it judged. A read of a key no
/// node has written fails the node, naming node, port and key. The services come from the
/// context on the blackboard key "ctx".
void registerNavigationNodes(bt::BehaviorTreeFactory& factory);

/// Builds the configured tree once with the navigation nodes and the configured bounds (as
/// runEpisode will), so that a bad tree is refused when the configuration is loaded.
/// @throws bt::TreeError naming the file, line, node and value.
void checkNavigationTree(const AonavConfig& config);

/// What the runtime did in one episode, on any Environment (evaluation::EpisodeOutcome adds the
/// simulated episode and its metrics).
struct NavigationOutcome {
  /// As the environment answered (NavigationContext::trajectory): the start position first.
  Trajectory trajectory;
  EpisodeStats stats;
  std::vector<DecisionRecord> decisions;  ///< every decision, in order
  /// The robot's yaw (rad, about +z in W) at each of trajectory.positions (the start pose first).
  std::vector<double> yaws;
  /// Whether the move that reached each of trajectory.positions collided (Habitat's rule); false
  /// for the start.
  std::vector<bool> collided;
  std::string tree_status;  ///< the tree's last status ("SUCCESS" when the episode ended normally)
  Path3 collision_positions;
  std::shared_ptr<const octomap::OcTree> map;   ///< the episode's final OctoMap
  std::optional<RgbImage> first_choice_image;
  std::vector<ChoiceImage> choice_images;  ///< every chosen step's annotated view (when asked for)
  double seconds = 0.0;
};

/// What an episode's caller may plug in besides the environment (every one optional).
struct EpisodeHooks {
  /// Appended the BT transition log when not empty, between a line `=== episode ID arm ARM begins
  /// ===` and a line `=== episode ID arm ARM ends: STATUS, N steps, K decisions[, STOP] ===` (STATUS
  /// the tree's, or `error` when it threw); an episode writes at most
  /// executive.max_transition_log_bytes, markers included.
  std::string transition_log;
  /// See every decision and action (evaluation::runJudgedEpisode adds the mesh judge, case capture
  /// and choice images); without them the outcome has no choice images.
  std::vector<DecisionObserver*> observers;
  /// Replaces the octree validator of the live map for judging, repairing and guarding
  /// (evaluation::runJudgedEpisode passes the mesh judge in the oracle arm); empty = the map's.
  ValidatorFactory validators;
  /// When not empty, the tree's run is also written to that file (created or emptied) as Groot2's
  /// replay file (bt::Groot2Log), at most executive.max_transition_log_bytes of it.
  std::string btlog;
  /// The scene's ground truth for the components that need it (not kept past makeComponents);
  /// null on a robot.
  const SceneKnowledge* scene = nullptr;
};

/// Runs one episode with the configured tree and components on `environment`: reset from `start`
/// (its first goal is the oracle PathAgent's target), `instruction` given to the models, then the
/// tree ticked until the episode ends (STOP, sim.max_steps actions, executive.max_decisions) or the
/// tree fails. evaluation::runEpisode runs it in the simulator.
/// @throws bt::TreeError naming the tree file, the node and the key for a tree over
/// executive.max_tree_nodes, a bad port, or a tree that spends executive.max_ticks_per_step node
/// ticks without a step of the robot (it is halted first), and naming the log file when a write
/// to it fails.
/// @throws InvalidArgument for safety.mode = oracle without `hooks.validators`, and what
/// makeComponents and the environment's reset throw; bt::TransitionLogError naming `hooks.btlog`
/// when it cannot be written.
NavigationOutcome runEpisode(Environment& environment, const EpisodeStart& start, const std::string& instruction,
                             const AonavConfig& config, const SecretLookup& secrets, const EpisodeHooks& hooks = {});

}  // namespace aonav::executive
