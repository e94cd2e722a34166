// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <random>

#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/sim/environment.hpp"
#include "route.hpp"

namespace aonav::benchmarks {

namespace {

std::shared_ptr<const sim::Scene> apartmentScene(int seed, int rooms_per_row) {
  if (rooms_per_row == 0) return sim::Scene::load("builtin:" + std::to_string(seed));
  sim::ApartmentParams params;
  params.seed = static_cast<unsigned>(seed);
  params.rooms_per_row = rooms_per_row;
  sim::Apartment apartment = sim::generateApartment(params);
  sim::TriangleMesh mesh = sim::toMesh(apartment.scene);
  return std::make_shared<const sim::Scene>("builtin:" + std::to_string(seed) + " x" + std::to_string(rooms_per_row),
                                            std::move(mesh), sim::NavMeshParams{}, 2, std::move(apartment));
}

// One decision as the executive makes it: map update (and footprint clearing), proposal step with
// the offline proposers, the controller on the chosen candidate. Model time is excluded.
DecisionRecord decide(const executive::AonavConfig& config, executive::ProposalStep& step,
                      const control::RotateThenForwardController& controller,
                      perception::OccupancyMapBuilder& builder, const Observation& obs, int decision) {
  const planning::RobotShape& robot = config.validator.robot;
  DecisionRecord record;
  const auto t0 = Clock::now();
  builder.insertViews(perception::depthViewsOf(obs));
  if (config.clear_footprint) {
    builder.clearCylinder(obs.agent.p_WB, robot.checkedRadius(), robot.checkedBottom(), robot.checkedTop());
  }
  record.map_ms = msSince(t0);
  const auto t1 = Clock::now();
  const executive::StepProposal proposal = step.run(obs, builder.shared(), "Walk forward and stop.", {}, decision);
  record.proposal_ms = msSince(t1) - proposal.llm_seconds * 1e3;
  const auto t2 = Clock::now();
  if (const executive::ProposalCandidate* chosen = proposal.chosen()) controller.plan(chosen->path, obs.agent);
  record.control_ms = msSince(t2);
  record.total_ms = record.map_ms + record.proposal_ms + record.control_ms;
  record.map_leaves = builder.tree().getNumLeafNodes();
  return record;
}

}  // namespace

DecisionFigures measureDecisions(const DecisionOptions& options) {
  executive::AonavConfig config = executive::loadConfig("", {});  // config/default.yaml, offline proposers
  config.sim.view_size = options.view_size;
  const auto scene = apartmentScene(options.apartment_seed, options.rooms_per_row);
  executive::Components parts = executive::makeComponents(
      config, [](const std::string&) { return std::optional<std::string>(); }, scene.get(), {});
  executive::ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator,
                               config.repair, config.safety);
  const control::RotateThenForwardController controller(config.control);
  DecisionFigures out;
  out.view_size = options.view_size;
  const Eigen::Vector2d extent = scene->mesh().bounds().sizes().head<2>();
  out.scene_extent_m = extent.maxCoeff();
  std::mt19937 rng(options.seed);
  const auto poses = internal::routePoses(*scene, rng, options.decisions, 0.75, &out.route_length_m);
  perception::OccupancyMapBuilder builder(config.map);
  for (size_t i = 0; i < poses.size(); ++i) {
    const Observation obs = sim::renderObservation(*scene, poses[i], config.sim);
    out.route.push_back(decide(config, step, controller, builder, obs, static_cast<int>(i)));
  }
  for (int i = 0; i < options.cold_samples && i < static_cast<int>(poses.size()); ++i) {
    perception::OccupancyMapBuilder fresh(config.map);
    const Observation obs = sim::renderObservation(*scene, poses[static_cast<size_t>(i)], config.sim);
    out.cold_ms.push_back(decide(config, step, controller, fresh, obs, 0).total_ms);
  }
  return out;
}

}  // namespace aonav::benchmarks
