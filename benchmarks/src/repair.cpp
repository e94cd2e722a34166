// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <cmath>
#include <random>

#include "aonav/benchmarks/existence_oracle.hpp"
#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/sim/environment.hpp"
#include "route.hpp"

namespace aonav::benchmarks {

RepairFigures measureRepair(const RepairOptions& options) {
  const executive::AonavConfig config = executive::loadConfig("", {});  // config/default.yaml
  const auto scene = sim::Scene::load(options.scene);
  std::mt19937 rng(options.seed);
  const auto poses = internal::routePoses(*scene, rng, options.decisions, 0.75);
  perception::OccupancyMapBuilder builder(config.map);
  const planning::RobotShape& robot = config.validator.robot;
  RepairFigures out;
  out.budget_ms = config.repair.time_budget * 1e3;
  std::uniform_real_distribution<double> angle(-kPi, kPi), distance(0.5, 3.0);
  for (const AgentPose& agent : poses) {
    const Observation obs = sim::renderObservation(*scene, agent, config.sim);
    builder.insertViews(perception::depthViewsOf(obs));
    if (config.clear_footprint) {
      builder.clearCylinder(agent.p_WB, robot.checkedRadius(), robot.checkedBottom(), robot.checkedTop());
    }
    ++out.decisions;
    const planning::ValidatorParams vp = executive::validatorParamsFor(config.validator, obs);
    out.policy = planning::toString(vp.unknown);
    const planning::OctreePathValidator validator(builder.shared(), vp);
    const planning::OmplPathRepairer repairer(validator, config.repair);
    ExistenceOracleParams oracle_params;
    oracle_params.search_margin = config.repair.search_margin;
    const GridExistenceOracle oracle(validator, oracle_params);
    const Eigen::Vector3d a = agent.p_WB;
    if (!validator.isPointFree(a)) continue;
    int found = 0;
    for (int attempt = 0; attempt < 60 && found < options.spans_per_decision; ++attempt) {
      const double th = angle(rng), r = distance(rng);
      const Eigen::Vector3d b = a + r * Eigen::Vector3d(std::cos(th), std::sin(th), 0.0);
      if (!validator.isPointFree(b)) continue;  // a standable, observed end (a marker's ground point)
      const Path3 path{a, b};
      const planning::PathVerdict verdict = validator.validate(path);
      if (verdict.collision_free) continue;
      ++found;
      const bool exists = oracle.pathExists(a, b);
      const auto t0 = Clock::now();
      const planning::RepairResult result = repairer.repair(path, verdict);
      out.span_ms.push_back(msSince(t0));
      const bool solved = result.status == planning::RepairStatus::kRepaired;
      ++out.spans;
      out.exists += exists;
      out.solved_where_exists += exists && solved;
      out.solved_where_none += !exists && solved;
      for (const auto& span : result.spans) {
        out.max_planning_ms = std::max(out.max_planning_ms, span.planning_ms);
        out.time_capped += span.time_capped;
      }
    }
  }
  return out;
}

}  // namespace aonav::benchmarks
