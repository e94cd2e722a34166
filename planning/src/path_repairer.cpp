// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_repairer.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <mutex>
#include <optional>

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

RepairFailurePolicy parseRepairFailurePolicy(const std::string& name) {
  if (name == "truncate") return RepairFailurePolicy::kTruncate;
  if (name == "reject") return RepairFailurePolicy::kReject;
  throwInvalid("repair.on_failure", name, "expected truncate or reject");
}

const char* toString(RepairStatus status) {
  switch (status) {
    case RepairStatus::kUnchanged: return "unchanged";
    case RepairStatus::kRepaired: return "repaired";
    case RepairStatus::kFailed: return "failed";
  }
  return "invalid";
}

void RepairParams::validate() const {
  requireParam(std::isfinite(time_budget) && time_budget > 0.0 && time_budget <= 10.0,
               "repair.time_budget", time_budget, "must be in (0, 10] s");
  requireParam(std::isfinite(search_margin) && search_margin > 0.0 && search_margin <= 20.0,
               "repair.search_margin", search_margin, "must be in (0, 20] m");
  requireParam(std::isfinite(goal_search_radius) && goal_search_radius >= 0.0 &&
                   goal_search_radius <= 5.0,
               "repair.goal_search_radius", goal_search_radius, "must be in [0, 5] m");
  requireParam(std::isfinite(range) && range >= 0.0 && range <= 10.0, "repair.range", range,
               "must be in [0, 10] m (0 = OMPL default)");
  requireParam(std::isfinite(detour_clearance) && detour_clearance >= 0.0 && detour_clearance <= 1.0,
               "repair.detour_clearance", detour_clearance, "must be in [0, 1] m");
  requireParam(max_iterations >= 0 && max_iterations <= 10000000, "repair.max_iterations", max_iterations,
               "must be in [0, 10^7] (0 = time budget only)");
  requireParam(std::isfinite(prefix_min_length) && prefix_min_length >= 0.0 && prefix_min_length <= 100.0,
               "repair.prefix_min_length", prefix_min_length, "must be in [0, 100] m (0 = off)");
}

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

using Clock = std::chrono::steady_clock;

// The validator as one span's work sees it: every check answers "blocked" once the span's deadline
// has passed, so the planner, the path simplifier and the goal search all stop at their next check
// and a span's work ends within one check of its budget. A span whose work ended past the deadline
// is failed whatever it found: an over-budget repair is never "repaired".
class BudgetedValidator final : public PathValidator {
 public:
  BudgetedValidator(const PathValidator& inner, Clock::time_point deadline) : inner_(inner), deadline_(deadline) {}

  bool expired() const { return Clock::now() >= deadline_; }

  PathVerdict validate(const Path3& path) const override {
    if (expired()) return PathVerdict{};  // blocked until proven free
    return inner_.validate(path);
  }
  SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    if (expired()) {
      SegmentVerdict blocked;
      blocked.first_hit = a;
      return blocked;
    }
    return inner_.checkSegment(a, b);
  }
  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return !expired() && inner_.isSegmentFree(a, b);
  }
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return expired() ? 0.0 : inner_.freeFraction(a, b);
  }
  bool isPointFree(const Eigen::Vector3d& p) const override { return !expired() && inner_.isPointFree(p); }
  std::optional<double> floorHeight(const Eigen::Vector3d& p) const override { return inner_.floorHeight(p); }
  const ValidatorParams& params() const override { return inner_.params(); }
  /// The inner validator's: a derived validator has no deadline (repairs never ask for one).
  std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const override {
    return inner_.withParams(params);
  }

 private:
  const PathValidator& inner_;
  Clock::time_point deadline_;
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
// as a detour that ends there (SpanPlan::approximate).
SpanPlan planSpan(const PathValidator& validator, const RepairParams& params, int iterations,
                  Clock::time_point deadline, const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                  const Eigen::Vector2d& box_lo, const Eigen::Vector2d& box_hi, Planner kind = Planner::kConnect) {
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

// The free foot point nearest to `target` within `radius`, searched on rings.
std::optional<Eigen::Vector3d> nearestFree(const PathValidator& validator,
                                           const Eigen::Vector3d& target, double radius) {
  if (validator.isPointFree(target)) return target;
  const double step = std::max(0.02, validator.params().robot.checkedRadius() / 4.0);
  for (double r = step; r <= radius + 1e-9; r += step) {
    const int count = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * r / step)));
    for (int k = 0; k < count; ++k) {
      const double angle = 2.0 * kPi * k / count;
      const Eigen::Vector3d p = target + r * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0);
      if (validator.isPointFree(p)) return p;
    }
  }
  return std::nullopt;
}

// Walking back from `goal` towards `from`, the first point (within `radius` of the goal) where
// the robot stands free, else the nearest free point around the goal: what the map proves safe
// nearest to where the model wanted to go (a waypoint through a doorway into a room seen only in
// part, or on a table top). Walking back first is cheap (a few checks).
std::optional<Eigen::Vector3d> lastFreeAlong(const PathValidator& validator, const Eigen::Vector3d& from,
                                             const Eigen::Vector3d& goal, double radius) {
  if (validator.isPointFree(goal)) return goal;
  const Eigen::Vector3d d = from - goal;
  const double length = std::min(d.norm(), radius);
  if (d.norm() > 1e-9) {
    for (double t = 0.05; t <= length + 1e-9; t += 0.05) {
      const Eigen::Vector3d p = goal + t * d.normalized();
      if (validator.isPointFree(p)) return p;
    }
  }
  return nearestFree(validator, goal, radius);
}

// An approach is kept only when it ends at least this much (m) closer to its goal than the span's
// start: one FORWARD step of the controller.
constexpr double kMinApproachGain = 0.25;

std::string approached(const RepairedSpan& span) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer,
                "; the path ends at the proven point nearest to the span's goal that the planner reached "
                "(%.2f m closer to it; repair.approach)",
                span.approach_gain_m);
  return buffer;
}

}  // namespace

OmplPathRepairer::OmplPathRepairer(const PathValidator& validator, const RepairParams& params)
    : validator_(validator), params_(params) {
  params_.validate();
}

OmplPathRepairer::~OmplPathRepairer() = default;

RepairResult OmplPathRepairer::repair(const Path3& path, const PathVerdict& verdict) const {
  RepairResult result;
  if (path.empty()) throw InvalidArgument("path: no points");
  const size_t segments = path.size() == 1 ? 1 : path.size() - 1;
  if (verdict.segments.size() != segments) {
    throwInvalid("verdict.segments", verdict.segments.size(),
                 "does not match the path's " + std::to_string(segments) + " segments");
  }
  // The verdict and the final check are the validator's. Detours are planned only through proven
  // space: the same validator with the blind region narrowed to the robot's own column at its
  // viewpoint (unknown space anywhere else is an obstacle to the planner and its goal search), so
  // the blind region stays a concession for judging, never room for a detour. What passes the
  // narrower policy passes the validator's.
  const PathValidator& validator = validator_;
  ValidatorParams planning_params = validator.params();
  planning_params.blind_scope = BlindScope::kOwnColumn;
  const std::unique_ptr<PathValidator> planner = validator.withParams(planning_params);
  std::unique_ptr<PathValidator> padded;
  if (params_.detour_clearance > 0.0) {
    ValidatorParams p = planning_params;
    p.robot.padding = std::min(1.0, p.robot.padding + params_.detour_clearance);
    padded = validator.withParams(p);
  }
  const double floor_z = path[0].z();
  const double max_dev = validator.params().max_floor_deviation;
  // What is reported is what the validator says of the output: nothing else is "repaired".
  auto finish = [&](RepairStatus status) {
    result.verdict = validator.validate(result.points);
    if (result.verdict.collision_free) {
      result.status = status;
      return result;
    }
    const size_t k = *result.verdict.firstBlocked();
    const SegmentVerdict& bad = result.verdict.segments[k];
    result.status = RepairStatus::kFailed;
    result.message = std::string("the output failed re-validation: segment ") + std::to_string(k) + " is " +
                     toString(bad.status);
    if (params_.on_failure == RepairFailurePolicy::kReject) {
      result.failure_outcome = "rejected";
      result.points = path;
    } else {
      result.failure_outcome = "truncated";
      result.points.resize(k + 1);
    }
    result.verdict = validator.validate(result.points);
    return result;
  };
  auto fail = [&](const std::string& message) {
    result.status = RepairStatus::kFailed;
    result.message = message;
    if (params_.on_failure == RepairFailurePolicy::kReject) {
      result.failure_outcome = "rejected";
      result.points = path;
      result.verdict = validator.validate(result.points);
      return result;
    }
    result.failure_outcome = "truncated";
    // The kept prefix is followed only as far as the validator proves it.
    result.verdict = validator.validate(result.points);
    if (const auto k = result.verdict.firstBlocked()) {
      result.points.resize(*k + 1);
      result.verdict = validator.validate(result.points);
    }
    return result;
  };
  if (verdict.collision_free) {
    result.points = path;
    return finish(RepairStatus::kUnchanged);
  }
  result.points.push_back(path[0]);
  if (path.size() == 1 || !planner->isPointFree(path[0])) {
    return fail("the start point itself is blocked: nothing to plan from");
  }
  // Where each kept point of the path sits in the output (detours insert points), and the last point
  // a walk back may reach: the previous span's goal (planned to), or the start.
  std::vector<size_t> output_index(path.size(), 0);
  size_t floor_index = 0;
  size_t i = 0;
  while (i + 1 < path.size()) {
    if (verdict.segments[i].status == SegmentStatus::kFree) {
      result.points.push_back(path[i + 1]);
      output_index[i + 1] = result.points.size() - 1;
      ++i;
      continue;
    }
    // One deadline for the whole work of the span (finding its goal, every planning attempt and the
    // simplification), enforced at every check through `timed`.
    const auto span_start = Clock::now();
    const auto deadline = span_start + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(params_.time_budget));
    const BudgetedValidator timed(*planner, deadline);
    // A detour starts in proven space: the last kept point the planner's policy accepts, walking
    // back along the kept prefix (the judging policy's blind region may have passed the points just
    // before the span; the robot's own first point is in its own column). The segments walked back
    // over are planned again; never past the previous span's goal, which the planner reached.
    size_t s = i;
    while (s > floor_index && !timed.isPointFree(path[s])) --s;
    if (s < i) result.points.resize(output_index[s] + 1);
    std::optional<BudgetedValidator> timed_padded;
    if (padded) timed_padded.emplace(*padded, deadline);
    RepairedSpan span;
    span.first_segment = s;
    auto failSpan = [&](size_t last, const std::string& why) {
      span.last_segment = last;
      span.planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - span_start).count();
      result.planning_ms += span.planning_ms;
      result.spans.push_back(span);
      return fail(why);
    };
    auto overBudget = [&](size_t last) {
      span.time_capped = true;
      return failSpan(last, "no detour found for segments " + std::to_string(s) + ".." + std::to_string(last) +
                                " before the time cap of " + std::to_string(params_.time_budget) +
                                " s (repair.time_budget, all of the span's work)");
    };
    auto pointSafe = [&](size_t k) {
      return std::fabs(path[k].z() - floor_z) <= max_dev && timed.isPointFree(path[k]);
    };
    // An approach (repair.approach, with on_failure: truncate): where no detour reaches the span's
    // goal, the path ends at the proven point nearest to it that the planner reached (OMPL RRT's
    // approximate solution from the span's start, in the same planning policy), when that is at
    // least kMinApproachGain closer to the goal than the span's start; the output is then validated
    // like any other (fail() keeps only what the validator proves). It shares the span's deadline
    // and is dropped if the deadline passes.
    // Appends the approach to result.points and returns true, or returns false and appends nothing;
    // when the RRT reached the goal itself, that detour is left in *exact (then false). The span's
    // planning_ms is brought up to date either way (the caller records the span).
    auto approachSpan = [&](RepairedSpan& sp, size_t first, size_t last_point, const Eigen::Vector3d& toward,
                            SpanPlan* exact) {
      if (!params_.approach || params_.on_failure != RepairFailurePolicy::kTruncate || timed.expired()) {
        return false;
      }
      Eigen::Vector2d blo = path[first].head<2>(), bhi = blo;
      for (size_t k = first; k <= last_point; ++k) {
        blo = blo.cwiseMin(path[k].head<2>());
        bhi = bhi.cwiseMax(path[k].head<2>());
      }
      blo = blo.cwiseMin(toward.head<2>());
      bhi = bhi.cwiseMax(toward.head<2>());
      const int iterations = params_.max_iterations > 0 ? std::max(1, params_.max_iterations / 2) : 0;
      SpanPlan plan = planSpan(timed, params_, iterations, deadline, path[first], toward, blo, bhi, Planner::kApproach);
      sp.planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - span_start).count();
      if (timed.expired()) {  // past the span's deadline: not kept
        sp.time_capped = true;
        return false;
      }
      if (plan.solved) {  // the single tree reached the goal: a detour like any other
        if (exact) *exact = std::move(plan);
        return false;
      }
      const auto distance = [&](const Eigen::Vector3d& p) { return (p - toward).head<2>().norm(); };
      if (!plan.approximate || plan.detour.size() < 2 ||
          distance(path[first]) - distance(plan.detour.back()) < kMinApproachGain) {
        return false;
      }
      sp.approached = true;
      sp.approach_gain_m = distance(path[first]) - distance(plan.detour.back());
      result.points.insert(result.points.end(), plan.detour.begin() + 1, plan.detour.end());
      return true;
    };
    // fail() for a span that ended at its approach: what the validator keeps of it is reported (its
    // gain recomputed from the kept end; under kMinApproachGain it is no approach).
    auto failApproached = [&](const std::string& why, const Eigen::Vector3d& toward) {
      RepairResult out = fail(why);
      RepairedSpan& sp = out.spans.back();
      const auto distance = [&](const Eigen::Vector3d& p) { return (p - toward).head<2>().norm(); };
      const double gain = distance(path[s]) - distance(out.points.back());
      sp.approached = gain >= kMinApproachGain;
      sp.approach_gain_m = sp.approached ? gain : 0.0;
      if (sp.approached) out.message += approached(sp);
      return out;
    };
    size_t j = i + 1;
    while (j < path.size() && !pointSafe(j)) ++j;
    Eigen::Vector3d goal;
    bool ends_here = false;
    if (j < path.size()) {
      goal = path[j];
    } else {
      // Every later point is blocked: end at the free point nearest to the final one, walking
      // back along the path first. A point off the floor (a table top) is dropped to it.
      j = path.size() - 1;
      Eigen::Vector3d target = path.back();
      target.z() = path[s].z();
      Eigen::Vector3d from = path[j - 1];
      from.z() = path[s].z();
      const auto moved = lastFreeAlong(timed, from, target, params_.goal_search_radius);
      if (timed.expired()) return overBudget(j - 1);
      if (!moved) {
        const std::string why = "the final point and every point after segment " + std::to_string(s) +
                                " are blocked, and no free point lies within " +
                                std::to_string(params_.goal_search_radius) + " m of the final point";
        if (approachSpan(span, s, j, target, nullptr)) {  // the goal is blocked: no exact detour
          span.last_segment = j - 1;
          result.planning_ms += span.planning_ms;
          result.spans.push_back(span);
          return failApproached(why, target);
        }
        return failSpan(j - 1, why);
      }
      goal = *moved;
      span.goal_moved = (goal - path.back()).norm() > 1e-9;
      ends_here = span.goal_moved;
    }
    span.last_segment = j - 1;
    Eigen::Vector2d lo = path[s].head<2>();
    Eigen::Vector2d hi = lo;
    for (size_t k = s; k <= j; ++k) {
      lo = lo.cwiseMin(path[k].head<2>());
      hi = hi.cwiseMax(path[k].head<2>());
    }
    lo = lo.cwiseMin(goal.head<2>());
    hi = hi.cwiseMax(goal.head<2>());
    // Iterations are shared between the attempts the same way as the time.
    auto iterationsFor = [&](double share) {
      return params_.max_iterations > 0 ? std::max(1, static_cast<int>(params_.max_iterations * share)) : 0;
    };
    // First with the clearance margin, in a quarter of the iterations and of the time (a detour
    // that exists is found in a few milliseconds); then without it.
    SpanPlan plan;
    if (timed_padded && timed_padded->isPointFree(path[s]) && timed_padded->isPointFree(goal)) {
      const auto quarter = span_start + std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(0.25 * params_.time_budget));
      plan = planSpan(*timed_padded, params_, iterationsFor(0.25), std::min(quarter, deadline), path[s], goal, lo, hi);
    }
    if (!plan.solved) plan = planSpan(timed, params_, iterationsFor(1.0), deadline, path[s], goal, lo, hi);
    // Whatever was found, a span whose work ran past its deadline is not repaired.
    if (timed.expired()) return overBudget(j - 1);
    span.planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - span_start).count();
    span.time_capped = plan.time_capped;
    if (!plan.solved) {
      std::string why =
          "no detour found for segments " + std::to_string(s) + ".." + std::to_string(j - 1) +
          (plan.time_capped ? " before the time cap of " + std::to_string(params_.time_budget) + " s"
                            : " within " + std::to_string(params_.max_iterations) + " iterations");
      SpanPlan exact;  // approachSpan brings span.planning_ms up to date
      const bool approach = !plan.time_capped && approachSpan(span, s, j, goal, &exact);
      if (exact.solved) {
        plan = std::move(exact);  // spliced below like the first planner's detour
      } else {
        if (!approach && span.time_capped) why += " (and its approach reached the time cap)";
        result.planning_ms += span.planning_ms;
        result.spans.push_back(span);
        return approach ? failApproached(why, goal) : fail(why);
      }
    }
    result.planning_ms += span.planning_ms;
    span.solved = plan.solved;
    double original = 0.0;
    for (size_t k = s; k < j; ++k) original += (path[k + 1] - path[k]).norm();
    span.added_length_m = pathLength(plan.detour) - original;
    result.added_length_m += span.added_length_m;
    for (size_t k = s; k < j; ++k) result.repaired_segments.push_back(k);
    result.points.insert(result.points.end(), plan.detour.begin() + 1, plan.detour.end());
    output_index[j] = result.points.size() - 1;
    floor_index = j;
    result.spans.push_back(span);
    if (ends_here) {
      result.message = "the final point is blocked: the path ends at the free point nearest to it";
      break;
    }
    i = j;
  }
  return finish(RepairStatus::kRepaired);
}

}  // namespace aonav::planning
