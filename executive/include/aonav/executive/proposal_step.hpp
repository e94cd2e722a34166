// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aonav/common/affordance_segmenter.hpp"
#include "aonav/common/markers.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/common/thread_pool.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/llm/proposers.hpp"
#include "aonav/perception/markers.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::executive {

/// One candidate path of a step, raw and after the safety layer.
struct ProposalCandidate {
  int id = 0;                            ///< the step's id (1..n over all views, dropped ones too): records use it
  /// The number the PathAgent's model sees, in the prompt and on the images: 1..k over the usable
  /// candidates in this order, so it has no gaps in any arm; with llm.protocol ao-planner the same
  /// count continued from the episode's previous decision (its last shown number + 1 .. + k);
  /// 0 = not shown (unusable).
  int shown = 0;
  ViewDirection view = ViewDirection::kFront;
  std::vector<int> markers;              ///< the model's marker chain, 0 (the foot point) first
  std::vector<Eigen::Vector2d> pixels;   ///< its pixels on the view
  Path3 raw;                             ///< foot point, then each marker's ground point (W)
  planning::PathVerdict raw_verdict;
  planning::RepairResult repair;         ///< always computed, for reporting
  Path3 path;                            ///< what the robot would follow under the safety mode
  bool usable = false;                   ///< offered to the PathAgent
  /// "free", "repaired", "proven prefix", "provisional", "unchecked", "dropped: ..."
  std::string safety;
  /// safety.provisional: the validator refused the raw path only where no view has yet looked
  /// closely enough (under the bound planning::ValidatorParams::provable_bound with unknown space
  /// free, the raw path is free: no return lies in the robot's volume), and its proven prefix
  /// (free up to the first hit) is at least repair.prefix_min_length. The check and repair arms
  /// then offer the raw path as proposed ("provisional"): FollowPath follows it while the execution
  /// guard proves each action on the map as re-observed after every step.
  bool provisional = false;
  /// The raw path's length the validator passes: up to its first hit less first_hit_tolerance (all
  /// of it when free; up to the blocked segment's start when it is unsupported; 0 when judging
  /// failed).
  double proven_prefix_m = 0.0;
  /// Set when judging the candidate threw: it is then unusable in the check and repair arms.
  std::string error;
};

/// What happened on one view.
struct ViewProposal {
  ViewDirection view = ViewDirection::kFront;
  GroundMask mask;
  ViewMarkers markers;
  RgbImage annotated;                    ///< numbered markers (what the low-level model sees)
  RgbImage candidates_image;             ///< usable candidates drawn (what the PathAgent sees)
  llm::LowLevelResult low;
  std::string segmenter_error;
};

/// When each stage of a step ended (steady clock), for profiling and for checking what overlaps.
struct StepTimeline {
  using TimePoint = std::chrono::steady_clock::time_point;
  TimePoint started;       ///< run() entered
  TimePoint views_ready;   ///< masks, markers and annotated images of every view done
  TimePoint low_started;   ///< the low-level batch was sent
  TimePoint low_finished;  ///< the low-level batch returned
  TimePoint map_ready;     ///< the map source returned (the map update of this step is complete)
  TimePoint judged;        ///< every candidate validated and repaired
  TimePoint drawn;         ///< the PathAgent's images drawn (and encoded when it reads them)
  TimePoint finished;      ///< the PathAgent answered; run() returns
};

struct StepProposal {
  std::vector<ViewProposal> views;
  /// The validator's parameters as used for this step (policy, viewpoint and camera geometry).
  planning::ValidatorParams validator;
  std::vector<ProposalCandidate> candidates;
  llm::PathChoice choice;
  const ProposalCandidate* chosen() const;
  double seconds = 0.0;       ///< wall time of the step
  double llm_seconds = 0.0;   ///< of which waiting for models (low level batch + PathAgent)
  /// Every model call of the step that returned no answer, "<tag>: <message>" (redacted).
  std::vector<std::string> llm_errors;
  /// The step asked models and not one call answered (HTTP, transport, deadline, size): it failed.
  bool llm_failed = false;
  StepTimeline timeline;
};

/// Where a step gets its map: called once per step, after the low-level model calls returned and
/// before anything reads the map; it blocks until the map holds the step's observation and may
/// throw (the step then throws that error without judging any candidate).
using MapSource = std::function<std::shared_ptr<const octomap::OcTree>()>;

/// A map update on its own thread, so that it runs while the step's low-level model calls are in
/// flight (they need only the images, masks and markers, never the map). One writer: while an
/// update is pending nothing may read or write the map; `wait()` is the only way to the result.
/// The destructor waits for a pending update (its error is then dropped). Not thread-safe itself.
class AsyncMapUpdate {
 public:
  using Update = std::function<std::shared_ptr<const octomap::OcTree>()>;
  AsyncMapUpdate() = default;
  ~AsyncMapUpdate();
  AsyncMapUpdate(const AsyncMapUpdate&) = delete;
  AsyncMapUpdate& operator=(const AsyncMapUpdate&) = delete;

  /// Runs `update` on a new thread; it returns the map as it stands afterwards. Waits for a
  /// pending update first (and rethrows its error).
  void start(Update update);
  bool pending() const { return future_.valid(); }
  /// Waits for the pending update and returns its map, or rethrows what it threw. Without a
  /// pending update, returns the map of the last update that succeeded (null before the first).
  std::shared_ptr<const octomap::OcTree> wait();
  /// When the last update's thread began and ended its work (steady clock); read them after wait().
  std::chrono::steady_clock::time_point lastStarted() const { return started_; }
  std::chrono::steady_clock::time_point lastFinished() const { return finished_; }

 private:
  std::future<std::shared_ptr<const octomap::OcTree>> future_;
  std::shared_ptr<const octomap::OcTree> map_;
  std::chrono::steady_clock::time_point started_, finished_;
};

/// Makes the validator a step judges its candidates with (and the repairer plans with), and the
/// execution guard proves each action with: the octree validator of `map` by default
/// (octreeValidatorFactory); the oracle arm's judge (evaluation::MeshPathValidator) otherwise.
using ValidatorFactory = std::function<std::unique_ptr<planning::PathValidator>(
    std::shared_ptr<const octomap::OcTree> map, const planning::ValidatorParams& params)>;

/// planning::OctreePathValidator of the map with the parameters.
ValidatorFactory octreeValidatorFactory();

/// The validator's parameters for one observation: the blind region of its cameras (height and
/// vertical field of view read from the first view, heading from the agent) at the agent's pose;
/// with map views (floor cameras) also camera_steepest_deg, the steepest ray of every camera.
/// @throws InvalidArgument naming the view when, with map views, a camera's pose is not rigid or it
/// stands more than kCameraCentreTolerance from the cameras' centre above the foot point (the
/// apex of the blind region's cone).
planning::ValidatorParams validatorParamsFor(const planning::ValidatorParams& params, const Observation& obs);

/// How far a camera may stand from the cameras' centre when floor cameras narrow the blind region (m).
constexpr double kCameraCentreTolerance = 1e-3;

/// One AO-Planner decision with the safety layer: ground masks, markers, concurrent low-level
/// calls, unprojection of the marker chains, validation, repairs (concurrent, up to 4 threads),
/// PathAgent. A candidate is usable in the check arm only when the validator proved it free, in
/// the repair arm only when the repaired output passed the validator again (a failed repair's
/// truncated prefix of at least repair.prefix_min_length counts, as "proven prefix"); with `provisional`
/// (safety.provisional) both arms also offer a provisional raw path as proposed (ProposalCandidate::
/// provisional), never in the oracle arm; an exception while
/// judging it makes it unusable (ProposalCandidate::error). The step's model calls share one
/// deadline, `llm_step_deadline_s` of model time (s, in (0, 3600], llm.retry.step_deadline_s):
/// the low-level batch may use all of it, the PathAgent what the batch left.
/// Construct it once and run it per decision (its thread pool is started once). Borrows its
/// parts; not thread-safe. When the PathAgent speaks llm.protocol ao-planner, the step remembers
/// the episode's decisions (`decision` 0 starts an episode; a run with a decision index already
/// seen replaces that decision and forgets the later ones): the shown numbers continue from the
/// last decision's, and the PathAgent gets the earlier answers' "New Planning".
class ProposalStep {
 public:
  /// `validators` makes each step's validator (empty: octreeValidatorFactory()). SafetyMode::kOracle
  /// acts as kRepair and needs a factory of the mesh judge: without one it is refused
  /// (InvalidArgument naming safety.mode), never run on the map's validator.
  ProposalStep(const AffordanceSegmenter& segmenter, const perception::MarkerGridParams& markers,
               llm::LowLevelProposer& low, llm::PathAgent& high, const planning::ValidatorParams& validator,
               const planning::RepairParams& repair, SafetyMode safety,
               double llm_step_deadline_s = llm::RetryParams{}.step_deadline_s, ValidatorFactory validators = {},
               bool provisional = false);

  StepProposal run(const Observation& observation, std::shared_ptr<const octomap::OcTree> map,
                   const std::string& instruction, const std::vector<std::string>& history, int decision);
  /// The same with the map obtained from `map` once the low-level calls returned: a map update
  /// still running then (AsyncMapUpdate) is waited for before validation, repair and the PathAgent.
  StepProposal run(const Observation& observation, const MapSource& map, const std::string& instruction,
                   const std::vector<std::string>& history, int decision);

 private:
  const AffordanceSegmenter& segmenter_;
  perception::MarkerGridParams markers_;
  llm::LowLevelProposer& low_;
  llm::PathAgent& high_;
  planning::ValidatorParams validator_params_;
  planning::RepairParams repair_params_;
  SafetyMode safety_;
  double llm_step_deadline_s_;
  ValidatorFactory validators_;
  bool provisional_;  ///< safety.provisional (check and repair arms)
  std::unique_ptr<ThreadPool> pool_;  ///< repairs of the step's candidates run concurrently
  /// One earlier decision of the episode (llm.protocol ao-planner).
  struct DecisionMemory {
    int decision = 0;
    int first_shown = 1;                     ///< the number its first shown candidate had
    int shown = 0;                           ///< how many candidates it showed
    std::optional<std::string> new_planning; ///< PathChoice::new_planning
  };
  std::vector<DecisionMemory> episode_;
};

}  // namespace aonav::executive
