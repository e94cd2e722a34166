// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/navigation.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <optional>

#include <octomap/OcTree.h>

#include <sstream>
#include <stdexcept>

#include "aonav/common/demand.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/bt/bt_nodes.hpp"
#include "aonav/bt/groot2_log.hpp"

namespace aonav::executive {

using bt::NodeStatus;

namespace {

// A number for an error message: shortest form (std::to_string(1e308) is 309 digits and ".000000").
std::string shortNumber(double value) {
  std::ostringstream s;
  s << value;
  return s.str();
}

}  // namespace

planning::GuardParams guardParamsFor(const AonavConfig& config) {
  planning::GuardParams g;
  g.forward_step = config.control.forward_step;
  g.turn_angle = config.control.turn_angle;
  g.padding = config.guard_padding;
  return g;
}

NavigationContext::NavigationContext(Environment& environment, const AonavConfig& c, Components& p, Components* f,
                                     std::vector<DecisionObserver*> o)
    : env(environment), config(c), primary(p), fallback(f), observers(std::move(o)), map(c.map), controller(c.control) {
  // The live map's validator, with its sub-voxel evidence and depth proof (read when a step or the guard makes one,
  // never during an insertion).
  validators = [this](std::shared_ptr<const octomap::OcTree> live, const planning::ValidatorParams& params) {
    // The oracle arm never runs on the map: only a judge's factory (runEpisode's) may replace this.
    if (config.safety == SafetyMode::kOracle) {
      throwInvalid("safety.mode", "oracle", "the oracle arm needs the scene mesh's judge as its validator");
    }
    return std::unique_ptr<planning::PathValidator>(
        std::make_unique<planning::OctreePathValidator>(std::move(live), params, this->map.evidence(),
                                                        this->map.proof()));
  };
}

void NavigationContext::stepped() {
  if (tree != nullptr) tree->resetTickBudget();
}

StepResult NavigationContext::act(Action action) {
  // A step renews the tree's tick budget while the episode runs; actions after its end do not
  // (a loop that keeps acting on a finished episode ends at the budget).
  if (!done) stepped();
  // An observer that reads the images before the action at onAction gets them before they are gone.
  for (DecisionObserver* o : observers) {
    if (o->readsImagesBeforeAction()) observed();
  }
  const AgentPose before = observation.agent;
  const int step_before = observation.step;
  StepResult r = env.stepDeferred(action);
  // An environment that has ended answers without a step (and adds no trajectory position).
  if (r.observation.step != step_before) {
    trajectory.positions.push_back(r.observation.agent.p_WB);
    ++trajectory.steps;
    trajectory.called_stop = trajectory.called_stop || action == Action::kStop;
    trajectory.collisions += r.collided;
    yaws.push_back(r.observation.agent.yaw);
    collided.push_back(r.collided);
  }
  for (DecisionObserver* o : observers) o->onAction(action, before, r.observation.agent, *this);
  observation = r.observation;
  images_pending = r.images_deferred;
  ++actions;
  if (action == Action::kStop) stopped = true;
  if (r.collided) collision_positions.push_back(observation.agent.p_WB);
  if (r.done || actions >= config.sim.max_steps) done = true;
  return r;
}

const Observation& NavigationContext::observed() {
  if (!images_pending) return observation;
  Observation seen = env.observe();
  AONAV_DEMAND(seen.step == observation.step && seen.agent.p_WB == observation.agent.p_WB &&
                   seen.agent.yaw == observation.agent.yaw,
               "the environment's observe() answers for the step and pose whose images it deferred");
  observation = std::move(seen);
  images_pending = false;
  return observation;
}

namespace {

// Inserts depth views seen from the robot standing at `foot_W`, then clears its footprint.
void insertObservation(NavigationContext& ctx, const std::vector<perception::DepthView>& views,
                       const Eigen::Vector3d& foot_W) {
  ctx.map.insertViews(views);
  if (ctx.config.clear_footprint) {
    const planning::RobotShape& robot = ctx.config.validator.robot;
    ctx.stats.footprint_clears += static_cast<int>(
        ctx.map.clearCylinder(foot_W, robot.checkedRadius(), robot.checkedBottom(), robot.checkedTop()));
  }
}

}  // namespace

void NavigationContext::updateMap() {
  awaitMap();
  if (observation.step == mapped_step) return;  // this observation is already in the map
  const Observation& seen = observed();
  mapped_step = seen.step;
  try {
    insertObservation(*this, perception::depthViewsOf(seen), seen.agent.p_WB);
  } catch (const std::exception& e) {
    map_error = e.what();
    throw;
  }
}

void NavigationContext::startMapUpdate() {
  awaitMap();
  if (observation.step == mapped_step) return;
  const Observation& seen = observed();
  mapped_step = seen.step;
  // The update owns copies of what it reads: the observation may be replaced once it is joined.
  auto views = std::make_shared<const std::vector<perception::DepthView>>(perception::depthViewsOf(seen));
  const Eigen::Vector3d foot_W = seen.agent.p_WB;
  map_update.start([this, views, foot_W] {
    insertObservation(*this, *views, foot_W);
    return map.shared();
  });
}

std::shared_ptr<const octomap::OcTree> NavigationContext::awaitMap() {
  // Fail closed: a failed insertion may have left part of its views in the map (the catch
  // boundary lets the tree go on, e.g. to the fallback Propose); no verdict is given on it.
  if (!map_error.empty()) {
    throw std::runtime_error("the map is incomplete since an insertion failed (" + shortPrefix(map_error, 300) +
                             "): nothing more is judged on it this episode");
  }
  try {
    map_update.wait();
  } catch (const std::exception& e) {
    map_error = e.what();
    throw;
  }
  return map.shared();
}

namespace {

// Literal ports are checked when the tree is built; "{key}" ports when they are read.
bool literal(const bt::NodeConfig& config, const std::string& port) {
  const auto it = config.ports.find(port);
  return it != config.ports.end() && !bt::internal::isBlackboardRef(it->second);
}

// The context while UpdateMap's map update may still run: only UpdateMap and Propose (which
// waits for the map before validating) use it.
NavigationContext& contextDuringMapUpdate(const bt::TreeNode& node) {
  const auto ctx = node.config().blackboard->get<NavigationContext*>("ctx");
  if (!ctx || *ctx == nullptr) throw bt::TreeError("node \"" + node.name() + "\": no navigation context on the blackboard");
  return **ctx;
}

// Every other node sees the map after the started update, whatever the tree (one writer).
NavigationContext& contextOf(const bt::TreeNode& node) {
  NavigationContext& ctx = contextDuringMapUpdate(node);
  ctx.awaitMap();
  return ctx;
}

// The ports on which the proposal and the guard's verdict travel (see registerNavigationNodes).
constexpr const char* kProposalPort = "proposal";
constexpr const char* kGuardPort = "guard";

// The proposal on the node's proposal port: null when none is to be followed (a new decision
// without one yet, or a recovery dropped it). A key no node has written throws: the catch boundary
// fails the node with a message naming node, port and key.
// Only the context's current proposal counts: one an earlier decision left on another key (a tree
// wiring two keys, a recovery in a SubTree scope that cleared only its own) reads as none.
SharedProposal proposalOn(const bt::TreeNode& node, const NavigationContext& ctx) {
  SharedProposal proposal = node.getInput<SharedProposal>(kProposalPort);
  return proposal && proposal.get() == ctx.current_proposal ? proposal : nullptr;
}

// The chosen candidate of the proposal on the node's port, or nullptr.
const ProposalCandidate* chosenOn(const SharedProposal& proposal) { return proposal ? proposal->chosen() : nullptr; }

class EpisodeDone : public bt::ConditionNode {
 public:
  using ConditionNode::ConditionNode;
 protected:
  NodeStatus tick() override {
    return contextOf(*this).done ? NodeStatus::kSuccess : NodeStatus::kFailure;
  }
};

// Starts the map update and succeeds at once: the update runs while Propose asks the low-level
// model, and Propose waits for it before anything reads the map (any other node waits first too).
class UpdateMap : public bt::SyncActionNode {
 public:
  using SyncActionNode::SyncActionNode;
 protected:
  NodeStatus tick() override {
    contextDuringMapUpdate(*this).startMapUpdate();
    return NodeStatus::kSuccess;
  }
};

// provider="primary" (the configured LLMs, the default) or "fallback" (executive.fallback_provider).
// Anything else is an error when the tree is built (a literal) or read (a {key}): a typo must
// never silently run the primary model.
class Propose : public bt::SyncActionNode {
 public:
  explicit Propose(bt::NodeConfig config) : SyncActionNode(std::move(config)) {
    if (literal(this->config(), "provider")) provider();
  }

 private:
  std::unique_ptr<ProposalStep> step_;  ///< built on the first tick, for these parts and configuration
  const Components* step_parts_ = nullptr;
  const AonavConfig* step_config_ = nullptr;

 protected:
  std::string provider() const {
    const std::string value = getOptionalInput<std::string>("provider").value_or("primary");
    if (value != "primary" && value != "fallback") {
      throw bt::TreeError("node \"" + name() + "\" (" + id() + ") port provider = \"" + shortPrefix(value) +
                          "\": unknown provider; expected one of: primary, fallback");
    }
    return value;
  }
  NodeStatus tick() override {
    NavigationContext& ctx = contextDuringMapUpdate(*this);
    // Whatever this tick returns or throws, an earlier decision's proposal is never followed after
    // it (a tree may ignore the FAILURE, e.g. under ForceSuccess; the proposal is written last).
    ctx.current_proposal = nullptr;
    setOutput<SharedProposal>(kProposalPort, nullptr);
    const std::string provider = this->provider();
    // No model calls once the episode is over, nor past the decision cap (a tree without
    // DecisionLimitReached is cut there: the episode ends).
    if (ctx.done) {
      ctx.awaitMap();
      return NodeStatus::kFailure;
    }
    if (ctx.stats.decisions > ctx.config.max_decisions) {
      ctx.awaitMap();
      ctx.done = true;
      return NodeStatus::kFailure;
    }
    Components* parts = provider == "fallback" ? ctx.fallback : &ctx.primary;
    if (parts == nullptr) {
      ctx.awaitMap();
      return NodeStatus::kFailure;
    }
    // One step per node and parts, reused across decisions (its thread pool is started once).
    if (!step_ || step_parts_ != parts || step_config_ != &ctx.config) {
      step_ = std::make_unique<ProposalStep>(*parts->segmenter, ctx.config.markers, *parts->low, *parts->high,
                                             ctx.config.validator, ctx.config.repair, ctx.config.safety,
                                             ctx.config.low.http.retry.step_deadline_s, ctx.validators,
                                             ctx.config.provisional);
      step_parts_ = parts;
      step_config_ = &ctx.config;
    }
    // The live map is shared, not copied: the step waits for UpdateMap's insertion (which runs
    // during the low-level calls) before it reads the map, and nothing inserts while it runs.
    StepProposal proposal = step_->run(ctx.observed(), MapSource([&ctx] { return ctx.awaitMap(); }), ctx.instruction,
                                       ctx.history, ctx.stats.decisions);
    // An LLM that failed on every view (and offered no STOP) is a failure: retry, then fall back.
    bool any_answer = false;
    for (const auto& v : proposal.views) {
      ctx.stats.llm.calls += v.low.account.calls;
      ctx.stats.llm.input_tokens += v.low.account.input_tokens;
      ctx.stats.llm.output_tokens += v.low.account.output_tokens;
      ctx.stats.llm.latency_s += v.low.account.latency_s;
      ctx.stats.llm.cost += v.low.account.cost;
      any_answer = any_answer || static_cast<bool>(v.low.answer) || v.markers.skipped;
    }
    ctx.stats.llm.calls += proposal.choice.account.calls;
    ctx.stats.llm.input_tokens += proposal.choice.account.input_tokens;
    ctx.stats.llm.output_tokens += proposal.choice.account.output_tokens;
    ctx.stats.llm.latency_s += proposal.choice.account.latency_s;
    ctx.stats.llm.cost += proposal.choice.account.cost;
    ctx.stats.step_overhead_s += proposal.seconds - proposal.llm_seconds;
    ctx.stats.llm_wait_s += proposal.llm_seconds;
    if (proposal.llm_failed) {
      ++ctx.stats.llm_failed_steps;
      ctx.stats.llm_error = proposal.llm_errors.empty() ? "" : proposal.llm_errors.back();
    }
    if (!any_answer && provider != "fallback") return NodeStatus::kFailure;
    if (provider == "fallback") ++ctx.stats.fallback_proposals;
    const int decision = ctx.stats.decisions++;
    ctx.stepped();
    ctx.decision_positions.push_back(ctx.observation.agent.p_WB);
    DecisionRecord record;
    record.decision = decision + 1;
    record.step = ctx.observation.step;
    record.agent = ctx.observation.agent;
    record.provider = provider;
    record.candidates = proposal.candidates;
    record.choice = proposal.choice.candidate;
    record.thought = proposal.choice.thought;
    ctx.decisions.push_back(std::move(record));
    const int usable_before = ctx.stats.usable_candidates;
    for (const ProposalCandidate& c : proposal.candidates) {
      ++ctx.stats.candidates;
      ctx.stats.usable_candidates += c.usable;
      if (c.repair.status == planning::RepairStatus::kRepaired) {
        ++ctx.stats.repairs;
        ctx.stats.added_length_m += c.repair.added_length_m;
      }
    }
    // A decision left with nothing to follow (no candidate at all included).
    ctx.stats.decisions_without_usable += ctx.stats.usable_candidates == usable_before;
    // The history names a candidate by the number the PathAgent saw, never by its id (whose gaps
    // would tell the arms apart).
    std::string summary = "decision " + std::to_string(decision + 1) + ": ";
    const ProposalCandidate* chosen = proposal.chosen();
    summary += proposal.choice.candidate == -1 ? "stop"
               : chosen == nullptr             ? "no safe candidate"
                                               : "candidate " + std::to_string(chosen->shown);
    if (!proposal.choice.thought.empty()) summary += " (" + proposal.choice.thought + ")";
    ctx.history.push_back(summary);
    for (DecisionObserver* o : ctx.observers) o->onDecision(proposal, ctx);
    auto shared = std::make_shared<const StepProposal>(std::move(proposal));
    ctx.current_proposal = shared.get();
    setOutput<SharedProposal>(kProposalPort, std::move(shared));
    return NodeStatus::kSuccess;
  }
};

class StopChosen : public bt::ConditionNode {
 public:
  using ConditionNode::ConditionNode;
 protected:
  NodeStatus tick() override {
    const SharedProposal proposal = proposalOn(*this, contextOf(*this));
    return proposal && proposal->choice.candidate == -1 ? NodeStatus::kSuccess : NodeStatus::kFailure;
  }
};

class CallStop : public bt::SyncActionNode {
 public:
  using SyncActionNode::SyncActionNode;
 protected:
  NodeStatus tick() override {
    contextOf(*this).act(Action::kStop);
    return NodeStatus::kSuccess;
  }
};

class HasSafeCandidate : public bt::ConditionNode {
 public:
  using ConditionNode::ConditionNode;
 protected:
  NodeStatus tick() override {
    const SharedProposal proposal = proposalOn(*this, contextOf(*this));
    const ProposalCandidate* chosen = chosenOn(proposal);
    return chosen != nullptr && chosen->usable ? NodeStatus::kSuccess : NodeStatus::kFailure;
  }
};

// Executes the chosen path with the rotate-then-forward controller, one action per tick. Every
// action is first proven by the execution guard against the latest map, from the pose the robot
// really stands at (each FORWARD's sweep to the pose it reaches, each TURN in place): the first one
// it cannot prove stops the path, and the node FAILS so that the tree re-observes and decides
// again — except on a provisional path (safety.provisional) the robot advanced along: there the
// stop is the path's horizon and the node SUCCEEDS (the tree decides again without a recovery). A
// move the environment reports as collided fails too.
// Whether FollowPath proves each action first (the off arm executes raw LLM paths as AO-Planner does).
bool guarded(const NavigationContext& ctx) {
  return ctx.config.guard_forward && ctx.config.safety != SafetyMode::kOff;
}

class FollowPath : public bt::StatefulActionNode {
 public:
  using StatefulActionNode::StatefulActionNode;
  NodeStatus onStart() override {
    NavigationContext& ctx = contextOf(*this);
    const SharedProposal proposal = proposalOn(*this, ctx);
    // The guard's output never shows an earlier run's verdict: unproven (STOP, blocked) until the
    // guard judges this run's first action.
    if (guarded(ctx)) setOutput<planning::GuardedAction>(kGuardPort, planning::GuardedAction{});
    const ProposalCandidate* chosen = chosenOn(proposal);
    if (chosen == nullptr) return NodeStatus::kFailure;
    // Whatever tree runs this node: a candidate the safety layer dropped is never followed.
    if (!chosen->usable) return NodeStatus::kFailure;
    provisional_ = chosen->provisional;  // usable here: offered as proposed
    // A provisional path is proven only as the guard goes: never followed without it (the
    // configuration refuses safety.provisional without executive.guard_forward; fail closed here too).
    if (provisional_ && !guarded(ctx)) return NodeStatus::kFailure;
    for (DecisionObserver* o : ctx.observers) o->onFollow(*chosen, ctx);
    const control::ControlPlan plan = ctx.controller.plan(chosen->path, ctx.observation.agent);
    queue_.assign(plan.actions.begin(), plan.actions.end());
    executed_ = advanced_ = 0;
    // The record of the decision being followed (the last one: its proposal is the current one),
    // by index and number: decisions are only appended between follows.
    record_index_ = ctx.decisions.empty() ? -1 : static_cast<long>(ctx.decisions.size()) - 1;
    record_decision_ = ctx.decisions.empty() ? 0 : ctx.decisions.back().decision;
    if (queue_.empty()) return finish(ctx, "completed", NodeStatus::kSuccess);
    return onRunning();
  }
  NodeStatus onRunning() override {
    NavigationContext& ctx = contextOf(*this);
    if (queue_.empty()) return finish(ctx, "completed", NodeStatus::kSuccess);
    if (ctx.done) return finish(ctx, "episode_end", NodeStatus::kSuccess);
    const Action a = queue_.front();
    queue_.pop_front();
    // The off arm executes raw LLM paths as AO-Planner does: no guard either.
    if (a != Action::kStop && guarded(ctx)) {
      // The blind region's cameras are the observation's (its cameras, whether or not its images
      // were rendered).
      const std::unique_ptr<planning::PathValidator> validator =
          ctx.validators(ctx.map.shared(), validatorParamsFor(ctx.config.validator, ctx.observation));
      const planning::ExecutionGuard guard(*validator, guardParamsFor(ctx.config));
      ++ctx.stats.guarded_steps;
      planning::GuardedAction verdict = guard.check(ctx.observation.agent, a);
      if (!verdict.proven()) {
        // A step the latest map cannot prove (a newly seen obstacle, the controller's deviation):
        // stop before it; the tree re-observes and decides again from this pose.
        ++ctx.stats.guard_stops;
        queue_.clear();
        setOutput<planning::GuardedAction>(kGuardPort, std::move(verdict));
        // A provisional path ends where the guard can no longer prove it (safety.provisional): after
        // at least one FORWARD that is the horizon reached, and the tree decides again from here;
        // before any, the path gave nothing, as any other stop.
        const bool horizon = provisional_ && advanced_ > 0;
        if (horizon) ++ctx.stats.provisional_horizons;
        return finish(ctx, "guard_stop", horizon ? NodeStatus::kSuccess : NodeStatus::kFailure);
      }
      setOutput<planning::GuardedAction>(kGuardPort, std::move(verdict));
    }
    const StepResult r = ctx.act(a);
    ++executed_;
    if (a == Action::kForward) ++advanced_;
    if (a == Action::kForward) ctx.updateMap();
    if (r.collided) {
      queue_.clear();
      return finish(ctx, "collided", NodeStatus::kFailure);
    }
    if (queue_.empty()) return finish(ctx, "completed", NodeStatus::kSuccess);
    if (ctx.done) return finish(ctx, "episode_end", NodeStatus::kSuccess);
    return NodeStatus::kRunning;
  }
  void onHalted() override {
    queue_.clear();
    record_index_ = -1;
  }

 private:
  NodeStatus finish(NavigationContext& ctx, const char* how, NodeStatus status) {
    if (record_index_ >= 0 && record_index_ < static_cast<long>(ctx.decisions.size()) &&
        ctx.decisions[static_cast<size_t>(record_index_)].decision == record_decision_) {
      DecisionRecord& record = ctx.decisions[static_cast<size_t>(record_index_)];
      record.follow = how;
      record.followed = executed_;
    }
    record_index_ = -1;
    for (DecisionObserver* o : ctx.observers) o->onFollowEnd(how, executed_, ctx);
    return status;
  }
  std::deque<Action> queue_;
  bool provisional_ = false;
  int executed_ = 0;  // actions of this follow
  int advanced_ = 0;  // of which FORWARDs
  long record_index_ = -1;  // the followed decision's record in ctx.decisions, -1 when none
  int record_decision_ = 0;
};

// Fails when the last `window` decisions moved the robot less than `min_distance` in total
// (oscillation or no progress), so the recovery branch runs.
class CheckProgress : public bt::ConditionNode {
 public:
  explicit CheckProgress(bt::NodeConfig config) : ConditionNode(std::move(config)) {
    if (literal(this->config(), "window")) window();
    if (literal(this->config(), "min_distance")) minDistance();
  }

 protected:
  int window() const {
    const int value = getOptionalInput<int>("window").value_or(4);
    if (value < 1 || value > 1000) {
      throw bt::TreeError("node \"" + name() + "\" (CheckProgress) port window = " + std::to_string(value) +
                          ": expected 1 to 1000 decisions");
    }
    return value;
  }
  double minDistance() const {
    const double value = getOptionalInput<double>("min_distance").value_or(0.5);
    if (!(value >= 0.0 && value <= 1000.0)) {
      throw bt::TreeError("node \"" + name() + "\" (CheckProgress) port min_distance = " + shortNumber(value) +
                          ": expected 0 to 1000 m");
    }
    return value;
  }
  NodeStatus tick() override {
    const NavigationContext& ctx = contextOf(*this);
    const int window = this->window();
    const double min_distance = minDistance();
    // Only decisions since the last recovery count: a recovery starts a fresh window.
    const std::vector<Eigen::Vector3d> p(ctx.decision_positions.begin() + static_cast<long>(ctx.progress_window_start),
                                         ctx.decision_positions.end());
    if (static_cast<int>(p.size()) < window) return NodeStatus::kSuccess;
    const Eigen::Vector3d here = ctx.observation.agent.p_WB;
    double spread = 0.0;
    for (size_t i = p.size() - static_cast<size_t>(window); i < p.size(); ++i) spread = std::max(spread, (p[i] - here).norm());
    return spread >= min_distance ? NodeStatus::kSuccess : NodeStatus::kFailure;
  }
};

class TurnAndReobserve : public bt::SyncActionNode {
 public:
  explicit TurnAndReobserve(bt::NodeConfig config) : SyncActionNode(std::move(config)) {
    if (literal(this->config(), "degrees")) degrees();
  }

 protected:
  double degrees() const {
    const double value = getOptionalInput<double>("degrees").value_or(90.0);
    if (!(value > 0.0 && value <= 360.0)) {
      throw bt::TreeError("node \"" + name() + "\" (TurnAndReobserve) port degrees = " + shortNumber(value) +
                          ": expected more than 0 and at most 360 (deg, turning left)");
    }
    return value;
  }
  NodeStatus tick() override {
    NavigationContext& ctx = contextOf(*this);
    const double degrees = this->degrees();
    const int turns = static_cast<int>(std::lround(degrees / (ctx.config.sim.turn_angle * 180.0 / kPi)));
    ++ctx.stats.recoveries;
    for (int i = 0; i < turns && !ctx.done; ++i) ctx.act(Action::kTurnLeft);
    ctx.updateMap();
    ctx.current_proposal = nullptr;
    setOutput<SharedProposal>(kProposalPort, nullptr);
    ctx.progress_window_start = ctx.decision_positions.size();
    return NodeStatus::kSuccess;
  }
};

class DecisionLimitReached : public bt::ConditionNode {
 public:
  using ConditionNode::ConditionNode;
 protected:
  NodeStatus tick() override {
    const NavigationContext& ctx = contextOf(*this);
    return ctx.stats.decisions >= ctx.config.max_decisions ? NodeStatus::kSuccess : NodeStatus::kFailure;
  }
};

// Ends the episode with STOP where the robot is (the safe way to give up: the decision cap is
// reached or the recoveries are exhausted).
class GiveUp : public bt::SyncActionNode {
 public:
  using SyncActionNode::SyncActionNode;
 protected:
  NodeStatus tick() override {
    NavigationContext& ctx = contextOf(*this);
    ++ctx.stats.give_ups;
    ctx.act(Action::kStop);
    return NodeStatus::kSuccess;
  }
};

bt::NodeModel nodeModel(const char* id, bt::NodeKind kind, std::vector<bt::PortInfo> ports,
                        const char* description) {
  bt::NodeModel m;
  m.id = id;
  m.kind = kind;
  m.ports = std::move(ports);
  m.description = description;
  return m;
}

const char* const kProposalType = "std::shared_ptr<const aonav::executive::StepProposal>";
const char* const kProposalKey = "{proposal}";

// The input port on which a node reads the step's proposal.
bt::PortInfo proposalInput() {
  return bt::inputPort(kProposalPort, kProposalType, kProposalKey,
                       "the step's proposal (Propose's output)");
}

}  // namespace

void registerNavigationNodes(bt::BehaviorTreeFactory& factory) {
  using bt::NodeKind;
  // Fail closed at the catch boundary: a Propose whose tick throws (and so fails) leaves no
  // proposal behind (its port is cleared first), so that no later node follows the path of an
  // earlier decision.
  factory.registerNodeType<EpisodeDone>(nodeModel("EpisodeDone", NodeKind::kCondition, {},
                         "SUCCESS once the episode has ended (STOP or the step limit)"));
  factory.registerNodeType<UpdateMap>(nodeModel("UpdateMap", NodeKind::kAction, {},
                         "inserts the latest observation's depth views into the map"));
  factory.registerNodeType<Propose>(nodeModel("Propose", NodeKind::kAction,
                {bt::inputPort(
                     "provider", "std::string", "primary",
                     "primary (the configured models) or fallback (executive.fallback_provider)"),
                 bt::outputPort(kProposalPort, kProposalType, kProposalKey,
                                "the step's proposal (candidates, verdicts, the choice); null "
                                "from the start of the tick until it has one")},
                "one AO-Planner step: candidates from the low level, validation, repair, the "
                "PathAgent's choice; FAILURE when every model call failed"));
  factory.registerNodeType<StopChosen>(nodeModel("StopChosen", NodeKind::kCondition, {proposalInput()},
                         "SUCCESS when the last proposal chose STOP"));
  factory.registerNodeType<CallStop>(nodeModel("CallStop", NodeKind::kAction, {}, "ends the episode with STOP"));
  factory.registerNodeType<HasSafeCandidate>(nodeModel("HasSafeCandidate", NodeKind::kCondition, {proposalInput()},
                         "SUCCESS when the chosen candidate of the last proposal is usable"));
  factory.registerNodeType<FollowPath>(nodeModel("FollowPath", NodeKind::kAction,
                         {proposalInput(),
                          bt::outputPort(kGuardPort, "aonav::planning::GuardedAction", "{guard}",
                                         "the execution guard's verdict on the last action it "
                                         "judged: proven (status free), or the action it stopped "
                                         "before and why (status, first hit); not written "
                                         "without a guard (safety.mode off, "
                                         "executive.guard_forward false)")},
                         "follows the chosen path one action per tick, every action proven by the "
                         "execution guard against the latest map first (FORWARD: the sweep from "
                         "the real pose; TURN: in place); FAILURE when the guard stops the path or "
                         "a move collides (SUCCESS when it stops a provisional path the robot "
                         "advanced along: safety.provisional). No shipped node reads `guard`: it is for a user's tree "
                         "(a node after FollowPath) or a tool reading the blackboard"));
  factory.registerNodeType<CheckProgress>(nodeModel(
          "CheckProgress", NodeKind::kCondition,
          {bt::inputPort("window", "int", "4", "decisions looked back over (1 to 1000)"),
           bt::inputPort("min_distance", "double", "0.5",
                         "least distance the robot must have moved in the window (m, 0 to 1000)")},
          "FAILURE when the last `window` decisions moved the robot less than `min_distance`"));
  factory.registerNodeType<TurnAndReobserve>(nodeModel("TurnAndReobserve", NodeKind::kAction,
                {bt::inputPort("degrees", "double", "90",
                               "how far to turn left (deg, more than 0 and at most 360)"),
                 bt::outputPort(kProposalPort, kProposalType, kProposalKey,
                                "cleared (null): the last proposal is dropped")},
                "a recovery: turns left in place, updates the map and drops the last proposal"));
  factory.registerNodeType<DecisionLimitReached>(nodeModel("DecisionLimitReached", NodeKind::kCondition, {},
                         "SUCCESS once executive.max_decisions decisions were made"));
  factory.registerNodeType<GiveUp>(nodeModel("GiveUp", NodeKind::kAction, {},
                                                      "gives up safely: STOP where the robot is"));
}

namespace {

// The navigation nodes, the configured bounds and the configured tree document.
bt::BehaviorTreeFactory navigationFactory(const AonavConfig& config) {
  bt::BehaviorTreeFactory factory;
  registerNavigationNodes(factory);
  bt::TreeLimits limits;
  limits.max_nodes = config.max_tree_nodes;
  limits.max_nodes_name = "executive.max_tree_nodes";
  limits.ticks.max_ticks = config.max_ticks_per_step;
  limits.ticks.limit_name = "executive.max_ticks_per_step, node ticks between two steps of the robot";
  limits.ticks.reset_each_tick = false;  // renewed by each action and decision (NavigationContext::stepped)
  factory.setLimits(limits);
  factory.registerTreesFromText(config.tree_xml, config.tree_source);
  return factory;
}

}  // namespace

void checkNavigationTree(const AonavConfig& config) {
  const bt::BehaviorTreeFactory factory = navigationFactory(config);
  factory.createTree(factory.mainTree());
}

NavigationOutcome runEpisode(Environment& environment, const EpisodeStart& start, const std::string& instruction,
                             const AonavConfig& config, const SecretLookup& secrets, const EpisodeHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  if (config.safety == SafetyMode::kOracle && !hooks.validators) {
    throwInvalid("safety.mode", "oracle",
                 "the oracle arm needs the scene mesh's judge as its validator (aonav run / compare judge episodes "
                 "with the scene's mesh); it is an upper bound, not a safety layer");
  }
  std::optional<Eigen::Vector3d> goal;
  if (!start.goals.empty()) goal = start.goals.front();
  Components primary = makeComponents(config, secrets, hooks.scene, goal);
  std::unique_ptr<Components> fallback;
  if (config.fallback_provider == "heuristic") {
    AonavConfig offline = config;
    offline.low.provider = "heuristic";
    offline.high.provider = "heuristic";
    offline.segmenter = config.segmenter == "http" ? "geometric" : config.segmenter;
    fallback = std::make_unique<Components>(makeComponents(offline, secrets, hooks.scene, goal));
  }
  NavigationContext ctx(environment, config, primary, fallback.get(), hooks.observers);
  if (hooks.validators) ctx.validators = hooks.validators;
  ctx.instruction = instruction;
  ctx.episode_id = start.episode_id;
  ctx.observation = environment.reset(start);
  ctx.trajectory.positions.push_back(ctx.observation.agent.p_WB);
  ctx.yaws.push_back(ctx.observation.agent.yaw);
  ctx.collided.push_back(false);

  const bt::BehaviorTreeFactory factory = navigationFactory(config);
  auto blackboard = bt::Blackboard::create();
  blackboard->set<NavigationContext*>("ctx", &ctx);
  bt::TransitionObserver observer;
  // Markers around each episode's transitions, so that one run's log can be cut into episodes.
  const std::string& transition_log = hooks.transition_log;
  const std::string marker = "=== episode " + start.episode_id + " arm " + toString(config.safety);
  auto mark = [&](const std::string& line) {
    if (transition_log.empty()) return;
    try {
      appendFileDurably(transition_log, line + "\n");
    } catch (const InvalidArgument& e) {
      throw bt::TransitionLogError(transition_log + ": cannot write the transition log: " + e.what());
    }
  };
  if (!transition_log.empty()) {
    const std::string begins = marker + " begins ===";
    mark(begins);
    // The markers count against the episode's log limit (the end marker's words after the arm
    // take at most 80 bytes).
    const std::uint64_t reserve = begins.size() + 1 + marker.size() + 80;
    const std::uint64_t limit = config.max_transition_log_bytes > reserve ? config.max_transition_log_bytes - reserve : 0;
    observer = bt::fileTransitionLog(transition_log, limit, "executive.max_transition_log_bytes");
  }
  std::optional<bt::Groot2Log> groot2;
  if (!hooks.btlog.empty()) {
    groot2.emplace(hooks.btlog, config.max_transition_log_bytes);
    observer = groot2->observer(std::move(observer));
  }
  bt::Tree tree = factory.createTree(factory.mainTree(), blackboard, observer);
  if (groot2) groot2->start(tree, factory);
  ctx.tree = &tree;
  NodeStatus status = NodeStatus::kRunning;
  // Every step of the robot (an action while the episode runs, or a decision up to the cap) renews
  // the tick budget; steps are bounded by sim.max_steps and executive.max_decisions, so the loop
  // ends. A tree that spends the budget without a step (a loop inside a tick, or a RUNNING root
  // that never acts) ends the episode with an error naming executive.max_ticks_per_step.
  try {
    for (;;) {
      status = tree.tickOnce();
      if (tree.error()) {
        const std::string error = *tree.error();
        ctx.tree = nullptr;
        throw bt::TreeError("behaviour tree " + config.tree_source + ", episode " + start.episode_id + ": " + error);
      }
      if (ctx.done || status == NodeStatus::kFailure) break;
      // The tree gives up at the decision cap (DecisionLimitReached); a tree without that check is
      // cut one decision later.
      if (status == NodeStatus::kSuccess && ctx.stats.decisions > config.max_decisions && !ctx.done) break;
    }
  } catch (const std::exception&) {
    ctx.tree = nullptr;
    if (!transition_log.empty()) {
      try {
        appendFileDurably(transition_log, marker + " ends: error ===\n");
      } catch (const InvalidArgument&) {  // the error being thrown says more than a full disk
      }
    }
    throw;
  }
  ctx.tree = nullptr;
  tree.haltTree();
  mark(marker + " ends: " + bt::toString(status) + ", " + std::to_string(ctx.trajectory.steps) + " steps, " +
       std::to_string(ctx.stats.decisions) + " decisions" + (ctx.trajectory.called_stop ? ", STOP" : "") + " ===");
  NavigationOutcome out;
  out.trajectory = std::move(ctx.trajectory);
  out.stats = ctx.stats;
  out.decisions = std::move(ctx.decisions);
  AONAV_DEMAND(ctx.yaws.size() == out.trajectory.positions.size(), "one yaw per trajectory position");
  out.yaws = std::move(ctx.yaws);
  out.collided = std::move(ctx.collided);
  out.tree_status = bt::toString(status);
  out.collision_positions = ctx.collision_positions;
  ctx.awaitMap();  // an update the tree started and nobody waited for (one writer)
  out.map = ctx.map.snapshot();
  out.first_choice_image = ctx.first_choice_image;
  out.choice_images = std::move(ctx.choice_images);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace aonav::executive
