// SPDX-License-Identifier: Apache-2.0
// One span's detour, planned with OMPL in R² (RRTConnect, or RRT for an approach): random generators
// seeded from the span, bounded by iterations and a deadline, every state and motion checked by the
// validator's exact sweep, then simplified.
#include "span_planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "aonav/common/errors.hpp"

namespace aonav::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;

using internal::Clock;

void setPlannerSeed(unsigned seed) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);  // failures are reported in RepairResult
    ompl::RNG::setSeed(seed == 0 ? 1u : seed);
  });
}

namespace {

void quietOmpl() {
  static std::once_flag once;
  // Failures are reported in RepairResult; OMPL would print them too.
  std::call_once(once, [] { ompl::msg::setLogLevel(ompl::msg::LOG_NONE); });
}

// The foot height a detour point will have: the span's height ramp from start to goal, taken at
// the point's projection on the start-goal line. States, motions and the output all use it, so what
// is checked is what is followed.
class HeightRamp {
 public:
  HeightRamp(const Eigen::Vector3d& start, const Eigen::Vector3d& goal)
      : start_(start), d_((goal - start).head<2>()), rise_(goal.z() - start.z()), l2_(d_.squaredNorm()) {}
  double at(double x, double y) const {
    if (l2_ < 1e-12) return start_.z();
    const double t = std::clamp((Eigen::Vector2d(x, y) - start_.head<2>()).dot(d_) / l2_, 0.0, 1.0);
    return start_.z() + t * rise_;
  }

 private:
  Eigen::Vector3d start_;
  Eigen::Vector2d d_;
  double rise_;
  double l2_;
};

Eigen::Vector3d toPoint(const ob::State* state, const HeightRamp& ramp) {
  const auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  return {s->values[0], s->values[1], ramp.at(s->values[0], s->values[1])};
}

// Motions are checked with the validator's exact sweep rather than OMPL's sampled states.
class SweepMotionValidator : public ob::MotionValidator {
 public:
  SweepMotionValidator(const ob::SpaceInformationPtr& si, const PathValidator& validator, const HeightRamp& ramp)
      : ob::MotionValidator(si), validator_(validator), ramp_(ramp) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    bool ok = false;
    try {
      ok = validator_.isSegmentFree(toPoint(s1, ramp_), toPoint(s2, ramp_));
    } catch (const InvalidArgument&) {
      ok = false;
    }
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    double t = 0.0;
    try {
      t = validator_.freeFraction(toPoint(s1, ramp_), toPoint(s2, ramp_));
    } catch (const InvalidArgument&) {
      t = 0.0;
    }
    if (t >= 1.0) {
      ++valid_;
      return true;
    }
    last_valid.second = t;
    if (last_valid.first != nullptr) si_->getStateSpace()->interpolate(s1, s2, t, last_valid.first);
    ++invalid_;
    return false;
  }

 private:
  const PathValidator& validator_;
  const HeightRamp& ramp_;
};

// Each span is planned with random generators seeded from the span itself, so a repair depends
// only on its inputs: replayed cassettes (whose keys include the drawn repaired paths) and
// regression cases see the same detour in every run and process. Inputs are bounded by the
// validator (it refuses points far outside the map), so the rounding below is defined.
std::uint_fast32_t spanSeed(const Eigen::Vector3d& start, const Eigen::Vector3d& goal) {
  std::uint64_t h = 1469598103934665603ull;
  for (double v : {start.x(), start.y(), start.z(), goal.x(), goal.y(), goal.z()}) {
    const double mm = std::clamp(v * 1000.0, -1e15, 1e15);
    h ^= static_cast<std::uint64_t>(static_cast<std::int64_t>(std::llround(mm)));
    h *= 1099511628211ull;
  }
  return static_cast<std::uint_fast32_t>(h ^ (h >> 32)) | 1u;
}

class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

class SeededRRTConnect : public og::RRTConnect {
 public:
  SeededRRTConnect(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};

// A single tree grown from the start: when it cannot reach the goal, its node nearest to the goal
// is OMPL's approximate solution (RRTConnect reports none).
class SeededRRT : public og::RRT {
 public:
  SeededRRT(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::RRT(si) {
    rng_.setLocalSeed(seed);
    setGoalBias(0.2);  // an approach: pulled towards the goal more than OMPL's 0.05
  }
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

}  // namespace

namespace internal {

SpanPlan planSpan(const PathValidator& validator, const RepairParams& params, int iterations,
                  Clock::time_point deadline, const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                  const Eigen::Vector2d& box_lo, const Eigen::Vector2d& box_hi, Planner kind) {
  quietOmpl();
  const auto t0 = Clock::now();
  SpanPlan plan;
  const double seconds = std::chrono::duration<double>(deadline - t0).count();
  if (seconds <= 0.0) {
    plan.time_capped = true;
    return plan;
  }
  const HeightRamp ramp(start, goal);
  auto space = std::make_shared<ob::RealVectorStateSpace>(2);
  ob::RealVectorBounds bounds(2);
  for (int a = 0; a < 2; ++a) {
    bounds.setLow(a, box_lo[a] - params.search_margin);
    bounds.setHigh(a, box_hi[a] + params.search_margin);
  }
  space->setBounds(bounds);
  const std::uint_fast32_t seed = spanSeed(start, goal);
  space->setStateSamplerAllocator(
      [seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, seed); });
  og::SimpleSetup setup(space);
  const ob::SpaceInformationPtr& si = setup.getSpaceInformation();
  setup.setStateValidityChecker([&validator, &ramp](const ob::State* s) {
    try {
      return validator.isPointFree(toPoint(s, ramp));
    } catch (const InvalidArgument&) {
      return false;  // a state the map cannot judge (beyond its bounds) is not valid
    }
  });
  si->setMotionValidator(std::make_shared<SweepMotionValidator>(si, validator, ramp));
  if (kind == Planner::kConnect) {
    auto planner = std::make_shared<SeededRRTConnect>(si, seed);
    if (params.range > 0.0) planner->setRange(params.range);
    setup.setPlanner(planner);
  } else {
    auto planner = std::make_shared<SeededRRT>(si, seed);
    if (params.range > 0.0) planner->setRange(params.range);
    setup.setPlanner(planner);
  }
  ob::ScopedState<> s(space);
  ob::ScopedState<> g(space);
  s[0] = start.x();
  s[1] = start.y();
  g[0] = goal.x();
  g[1] = goal.y();
  setup.setStartAndGoalStates(s, g);
  const ob::PlannerTerminationCondition timed = ob::timedPlannerTerminationCondition(seconds);
  ob::IterationTerminationCondition bound(static_cast<unsigned>(std::max(iterations, 1)));
  const ob::PlannerStatus status =
      iterations > 0 ? setup.solve(ob::plannerOrTerminationCondition(timed, bound)) : setup.solve(timed);
  const bool approach = kind == Planner::kApproach && status == ob::PlannerStatus::APPROXIMATE_SOLUTION;
  if (status == ob::PlannerStatus::EXACT_SOLUTION || approach) {
    og::PathGeometric& path = setup.getSolutionPath();
    SeededSimplifier simplifier(si, seed + 1);
    simplifier.reduceVertices(path);
    simplifier.shortcutPath(path);
    simplifier.collapseCloseVertices(path);
    simplifier.reduceVertices(path);
    for (size_t i = 0; i < path.getStateCount(); ++i) plan.detour.push_back(toPoint(path.getState(i), ramp));
    plan.detour.front() = start;
    if (approach) {
      plan.approximate = true;  // it ends where the tree came nearest the goal
    } else {
      plan.detour.back() = goal;
      plan.solved = true;
    }
  } else {
    plan.time_capped = Clock::now() >= deadline;
  }
  plan.planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return plan;
}

}  // namespace internal

}  // namespace aonav::planning
