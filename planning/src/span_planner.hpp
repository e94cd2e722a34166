// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>

#include <Eigen/Core>

#include "aonav/common/frames.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::planning::internal {

using Clock = std::chrono::steady_clock;

struct SpanPlan {
  bool solved = false;
  bool approximate = false;  // an approach: the detour ends at the planner's state nearest the goal
  bool time_capped = false;
  Path3 detour;  // from the span's start to its goal, both included
  double planning_ms = 0.0;
};

enum class Planner { kConnect, kApproach };

// Plans start -> goal with at most `iterations` planner iterations (0: no bound) and until
// `deadline` at the latest. kConnect: RRTConnect, an exact solution or none. kApproach: RRT, whose
// approximate solution (the tree's state nearest the goal, which itself may be blocked) is kept
// as a detour that ends there (SpanPlan::approximate). The same inputs give the same detour.
SpanPlan planSpan(const PathValidator& validator, const RepairParams& params, int iterations,
                  Clock::time_point deadline, const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                  const Eigen::Vector2d& box_lo, const Eigen::Vector2d& box_hi, Planner kind = Planner::kConnect);

}  // namespace aonav::planning::internal
