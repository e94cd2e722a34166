// SPDX-License-Identifier: Apache-2.0
#include "aonav/distill/labelling.hpp"

#include <memory>

#include "aonav/distill/label_check.hpp"
#include "aonav/distill/label_records.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/reference_waypoints.hpp"

namespace aonav::distill {

using nlohmann::json;

json labelLocation(const sim::Scene& scene, const std::string& source, const std::string& scene_id,
                   const std::vector<AgentPose>& poses, std::size_t index,
                   const executive::AonavConfig& config, const executive::Components& parts,
                   const std::string& instruction) {
  const size_t i = index;
  const bool offline = config.low.provider == "heuristic";
  // Reference waypoints are pulled back until the robot's straight move to them is collision-free.
  sim::ReferenceWaypointParams reference;
  reference.robot = evaluation::groundTruthRobot(config.validator.robot);
  const Observation obs = sim::renderObservation(scene, poses[i], config.sim);
  perception::OccupancyMapBuilder builder(config.map);
  builder.insertViews(perception::depthViewsOf(obs));
  std::unique_ptr<llm::HeuristicLowLevelProposer> seeded;
  if (offline) {
    llm::HeuristicProposerParams p = config.proposer;
    p.seed = config.proposer.seed + static_cast<unsigned>(i);
    seeded = std::make_unique<llm::HeuristicLowLevelProposer>(p);
  }
  executive::ProposalStep step(*parts.segmenter, config.markers, seeded ? *seeded : *parts.low,
                               *parts.high, config.validator, config.repair, config.safety,
                               config.low.http.retry.step_deadline_s);
  const executive::StepProposal result =
      step.run(obs, builder.shared(), instruction, {}, static_cast<int>(i));
  json record = locationRecord(locationId(i), source, poses[i], result,
                               sim::referenceWaypoints(scene, poses[i], reference), scene, config,
                               builder.shared(),
                               observedPathCheck(scene, config, obs, poses[i], poses, result));
  record["scene_id"] = scene_id;
  // How the scene was loaded: the record's poses and waypoints are metres of W only for a scene
  // loaded at this scale and up axis (--evaluate loads it with its own sim.scale / sim.up).
  const sim::SceneFrame frame =
      sim::sceneFrameOf(source, executive::sceneLoadFor(config, scene_id));
  record["scale"] = frame.scale;
  record["up"] = frame.up;
  return record;
}

}  // namespace aonav::distill
