// SPDX-License-Identifier: Apache-2.0
#include <random>
#include <string>

#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/sim/environment.hpp"
#include "loopback_llm_server.hpp"
#include "route.hpp"

namespace aonav::benchmarks {

namespace {

const char* const kInstruction = "Walk forward and stop.";

// The map update of a decision as the executive makes it: the views, then the footprint cleared.
std::shared_ptr<const octomap::OcTree> updateMap(const executive::AonavConfig& config,
                                                 perception::OccupancyMapBuilder& builder, const Observation& obs) {
  builder.insertViews(perception::depthViewsOf(obs));
  const planning::RobotShape& robot = config.validator.robot;
  if (config.clear_footprint) {
    builder.clearCylinder(obs.agent.p_WB, robot.checkedRadius(), robot.checkedBottom(), robot.checkedTop());
  }
  return builder.shared();
}

OverlapRecord recordOf(const executive::StepProposal& proposal, double wall_ms, double map_ms) {
  OverlapRecord r;
  r.wall_ms = wall_ms;
  r.llm_ms = proposal.llm_seconds * 1e3;
  r.map_ms = map_ms;
  r.candidates = proposal.candidates.size();
  for (const executive::ProposalCandidate& c : proposal.candidates) r.usable += c.usable;
  return r;
}

OverlapRecord overlapped(const executive::AonavConfig& config, executive::ProposalStep& step,
                         perception::OccupancyMapBuilder& builder, const Observation& obs, int decision) {
  const auto t0 = Clock::now();
  executive::AsyncMapUpdate update;
  update.start([&] { return updateMap(config, builder, obs); });
  const executive::StepProposal proposal =
      step.run(obs, executive::MapSource([&update] { return update.wait(); }), kInstruction, {}, decision);
  const double wall = msSince(t0);
  const double map = std::chrono::duration<double, std::milli>(update.lastFinished() - update.lastStarted()).count();
  return recordOf(proposal, wall, map);
}

OverlapRecord sequential(const executive::AonavConfig& config, executive::ProposalStep& step,
                         perception::OccupancyMapBuilder& builder, const Observation& obs, int decision) {
  const auto t0 = Clock::now();
  const auto map = updateMap(config, builder, obs);
  const double map_ms = msSince(t0);
  const executive::StepProposal proposal = step.run(obs, map, kInstruction, {}, decision);
  return recordOf(proposal, msSince(t0), map_ms);
}

}  // namespace

OverlapFigures measureOverlap(const OverlapOptions& options) {
  const internal::LoopbackLlmServer server(options.llm_delay_ms, internal::firstTwoMarkersReply);
  executive::AonavConfig config = executive::loadConfig(
      "", {"llm.low.provider=openai", "llm.low.base_url=" + server.url(), "llm.low.model=bench",
           "llm.high.provider=openai", "llm.high.base_url=" + server.url(), "llm.high.model=bench"});
  config.sim.view_size = options.view_size;
  const auto scene = sim::Scene::load("builtin:1");
  executive::Components parts = evaluation::makeComponents(
      config, [](const std::string&) { return std::optional<std::string>("loopback"); }, scene.get(), {});
  executive::ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator,
                               config.repair, config.safety, config.low.http.retry.step_deadline_s);
  std::mt19937 rng(options.seed);
  const auto poses = internal::routePoses(*scene, rng, options.decisions, 0.75);
  perception::OccupancyMapBuilder overlapped_map(config.map), sequential_map(config.map);
  OverlapFigures out;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Observation obs = sim::renderObservation(*scene, poses[i], config.sim);
    const int decision = static_cast<int>(i);
    if (i % 2 == 0) {
      out.overlapped.push_back(overlapped(config, step, overlapped_map, obs, decision));
      out.sequential.push_back(sequential(config, step, sequential_map, obs, decision));
    } else {
      out.sequential.push_back(sequential(config, step, sequential_map, obs, decision));
      out.overlapped.push_back(overlapped(config, step, overlapped_map, obs, decision));
    }
  }
  return out;
}

}  // namespace aonav::benchmarks
