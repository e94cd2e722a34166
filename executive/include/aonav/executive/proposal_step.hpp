// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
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
  int id = 0;                            ///< number shown to the PathAgent (1..n over all views)
  ViewDirection view = ViewDirection::kFront;
  std::vector<int> markers;              ///< the model's marker chain, 0 (the foot point) first
  std::vector<Eigen::Vector2d> pixels;   ///< its pixels on the view
  Path3 raw;                             ///< foot point, then each marker's ground point (W)
  planning::PathVerdict raw_verdict;
  planning::RepairResult repair;         ///< always computed, for reporting
  Path3 path;                            ///< what the robot would follow under the safety mode
  bool usable = false;                   ///< offered to the PathAgent
  std::string safety;                    ///< "free", "repaired", "unchecked", "dropped: ..."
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
};

/// The validator's parameters for one observation: the blind region of its cameras (height and
/// vertical field of view read from the first view, heading from the agent) at the agent's pose.
planning::ValidatorParams validatorParamsFor(const planning::ValidatorParams& params, const Observation& obs);

/// One AO-Planner decision with the safety layer: ground masks, markers, concurrent low-level
/// calls, unprojection of the marker chains, validation, repairs (concurrent, up to 4 threads),
/// PathAgent. A candidate is usable in the check arm only when the validator proved it free, in
/// the repair arm only when the repaired output passed the validator again; an exception while
/// judging it makes it unusable (ProposalCandidate::error). The step's model calls share one
/// deadline, `llm_step_deadline_s` of model time (s, in (0, 3600], llm.retry.step_deadline_s):
/// the low-level batch may use all of it, the PathAgent what the batch left.
/// Borrows its parts; not thread-safe.
class ProposalStep {
 public:
  ProposalStep(const AffordanceSegmenter& segmenter, const perception::MarkerGridParams& markers,
               llm::LowLevelProposer& low, llm::PathAgent& high, const planning::ValidatorParams& validator,
               const planning::RepairParams& repair, SafetyMode safety,
               double llm_step_deadline_s = llm::RetryParams{}.step_deadline_s);

  StepProposal run(const Observation& observation, std::shared_ptr<const octomap::OcTree> map,
                   const std::string& instruction, const std::vector<std::string>& history, int decision);

 private:
  const AffordanceSegmenter& segmenter_;
  perception::MarkerGridParams markers_;
  llm::LowLevelProposer& low_;
  llm::PathAgent& high_;
  planning::ValidatorParams validator_params_;
  planning::RepairParams repair_params_;
  SafetyMode safety_;
  double llm_step_deadline_s_;
  std::unique_ptr<ThreadPool> pool_;  ///< repairs of the step's candidates run concurrently
};

}  // namespace aonav::executive
