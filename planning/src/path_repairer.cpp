// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_repairer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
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

DetourUnknown parseDetourUnknown(const std::string& name) {
  if (name == "avoid") return DetourUnknown::kAvoid;
  if (name == "as_validator") return DetourUnknown::kAsValidator;
  throwInvalid("repair.detour_unknown", name, "expected avoid or as_validator");
}

const char* toString(DetourUnknown policy) {
  return policy == DetourUnknown::kAvoid ? "avoid" : "as_validator";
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
  requireParam(std::isfinite(blind_radius) && blind_radius >= 0.0 && blind_radius <= 10.0, "repair.blind_radius",
               blind_radius, "must be in [0, 10] m");
  requireParam(std::isfinite(detour_clearance) && detour_clearance >= 0.0 && detour_clearance <= 1.0,
               "repair.detour_clearance", detour_clearance, "must be in [0, 1] m");
  requireParam(max_iterations >= 0 && max_iterations <= 10000000, "repair.max_iterations", max_iterations,
               "must be in [0, 10^7] (0 = time budget only)");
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

Eigen::Vector3d toPoint(const ob::State* state, double z) {
  const auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  return {s->values[0], s->values[1], z};
}

// Motions are checked with the validator's exact sweep rather than OMPL's sampled states.
class SweepMotionValidator : public ob::MotionValidator {
 public:
  SweepMotionValidator(const ob::SpaceInformationPtr& si, const PathValidator& validator, double z)
      : ob::MotionValidator(si), validator_(validator), z_(z) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = validator_.isSegmentFree(toPoint(s1, z_), toPoint(s2, z_));
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const double t = validator_.freeFraction(toPoint(s1, z_), toPoint(s2, z_));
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
  double z_;
};

// Each span is planned with random generators seeded from the span itself, so a repair depends
// only on its inputs: replayed cassettes (whose keys include the drawn repaired paths) and
// regression cases see the same detour in every run and process.
std::uint_fast32_t spanSeed(const Eigen::Vector3d& start, const Eigen::Vector3d& goal) {
  std::uint64_t h = 1469598103934665603ull;
  for (double v : {start.x(), start.y(), start.z(), goal.x(), goal.y(), goal.z()}) {
    h ^= static_cast<std::uint64_t>(std::llround(v * 1000.0));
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

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

struct SpanPlan {
  bool solved = false;
  Path3 detour;  // from the span's start to its goal, both included
  double planning_ms = 0.0;
};

// What a detour may cross: free for the configured validator and, when `observed` is given,
// observed free space outside the blind disc (radius around `centre`, horizontally).
class DetourValidator final : public PathValidator {
 public:
  DetourValidator(const PathValidator& validator, const PathValidator* observed, const Eigen::Vector3d& centre,
                  double radius)
      : validator_(validator), observed_(observed), centre_(centre.head<2>()), radius_(radius) {}

  bool isPointFree(const Eigen::Vector3d& p) const override {
    if (!validator_.isPointFree(p)) return false;
    return observed_ == nullptr || inBlindDisc(p) || observed_->isPointFree(p);
  }

  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    if (!validator_.isSegmentFree(a, b)) return false;
    if (observed_ == nullptr) return true;
    // The parts of a -> b outside the (convex) disc must be observed free.
    const Eigen::Vector2d d = (b - a).head<2>();
    const Eigen::Vector2d f = a.head<2>() - centre_;
    const double A = d.squaredNorm(), B = 2.0 * f.dot(d), C = f.squaredNorm() - radius_ * radius_;
    const double disc = B * B - 4.0 * A * C;
    if (A < 1e-12 || disc <= 0.0) return C <= 0.0 || observed_->isSegmentFree(a, b);
    const double root = std::sqrt(disc);
    const double t0 = std::clamp((-B - root) / (2.0 * A), 0.0, 1.0);
    const double t1 = std::clamp((-B + root) / (2.0 * A), 0.0, 1.0);
    auto at = [&](double t) { return Eigen::Vector3d(a + t * (b - a)); };
    if (t0 > 0.0 && !observed_->isSegmentFree(a, at(t0))) return false;
    if (t1 < 1.0 && !observed_->isSegmentFree(at(t1), b)) return false;
    return true;
  }

  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    const double t = validator_.freeFraction(a, b);
    if (observed_ == nullptr) return t;
    auto at = [&](double s) { return Eigen::Vector3d(a + s * (b - a)); };
    if (isSegmentFree(a, at(t))) return t;
    if (!isPointFree(a)) return 0.0;
    const double length = (b - a).norm();
    const double tolerance = length > 0.0 ? params().first_hit_tolerance / length : 1.0;
    double lo = 0.0, hi = t;
    while (hi - lo > tolerance) {
      const double mid = 0.5 * (lo + hi);
      (isSegmentFree(a, at(mid)) ? lo : hi) = mid;
    }
    return lo;
  }

  SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    SegmentVerdict v = validator_.checkSegment(a, b);
    if (v.status != SegmentStatus::kFree || isSegmentFree(a, b)) return v;
    v.status = SegmentStatus::kUnknown;
    v.first_hit = Eigen::Vector3d(a + freeFraction(a, b) * (b - a));
    return v;
  }

  PathVerdict validate(const Path3& path) const override {
    PathVerdict verdict = validator_.validate(path);
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      if (verdict.segments[i].status != SegmentStatus::kFree) continue;
      verdict.segments[i] = checkSegment(path[i], path[i + 1]);
      verdict.segments[i].index = i;
      if (verdict.segments[i].status != SegmentStatus::kFree) verdict.collision_free = false;
    }
    return verdict;
  }

  const ValidatorParams& params() const override { return validator_.params(); }
  std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const override {
    return validator_.withParams(params);
  }

 private:
  bool inBlindDisc(const Eigen::Vector3d& p) const { return (p.head<2>() - centre_).norm() <= radius_; }

  const PathValidator& validator_;
  const PathValidator* observed_;
  Eigen::Vector2d centre_;
  double radius_;
};

SpanPlan planSpan(const PathValidator& validator, const RepairParams& params,
                  const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                  const Eigen::Vector2d& box_lo, const Eigen::Vector2d& box_hi) {
  quietOmpl();
  const auto t0 = std::chrono::steady_clock::now();
  const double z = start.z();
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
  setup.setStateValidityChecker([&validator, z](const ob::State* s) {
    return validator.isPointFree(toPoint(s, z));
  });
  si->setMotionValidator(std::make_shared<SweepMotionValidator>(si, validator, z));
  auto planner = std::make_shared<SeededRRTConnect>(si, seed);
  if (params.range > 0.0) planner->setRange(params.range);
  setup.setPlanner(planner);
  ob::ScopedState<> s(space);
  ob::ScopedState<> g(space);
  s[0] = start.x();
  s[1] = start.y();
  g[0] = goal.x();
  g[1] = goal.y();
  setup.setStartAndGoalStates(s, g);
  SpanPlan plan;
  ob::IterationTerminationCondition iterations(static_cast<unsigned>(std::max(params.max_iterations, 1)));
  const ob::PlannerStatus status =
      params.max_iterations > 0
          ? setup.solve(ob::plannerOrTerminationCondition(ob::timedPlannerTerminationCondition(params.time_budget),
                                                          iterations))
          : setup.solve(params.time_budget);
  if (status == ob::PlannerStatus::EXACT_SOLUTION) {
    og::PathGeometric& path = setup.getSolutionPath();
    SeededSimplifier simplifier(si, seed + 1);
    simplifier.reduceVertices(path);
    simplifier.shortcutPath(path);
    simplifier.collapseCloseVertices(path);
    simplifier.reduceVertices(path);
    // Height follows the original span linearly along the detour.
    const double total = path.length();
    double travelled = 0.0;
    for (size_t i = 0; i < path.getStateCount(); ++i) {
      if (i > 0) travelled += si->distance(path.getState(i - 1), path.getState(i));
      const double f = total > 0.0 ? travelled / total : 1.0;
      plan.detour.push_back(toPoint(path.getState(i), start.z() + f * (goal.z() - start.z())));
    }
    plan.detour.front() = start;
    plan.detour.back() = goal;
    plan.solved = true;
  }
  plan.planning_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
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
// nearest to where the model wanted to go. Walking back first is cheap (a few checks).
std::optional<Eigen::Vector3d> lastObservedAlong(const PathValidator& validator, const Eigen::Vector3d& from,
                                                 const Eigen::Vector3d& goal, double radius) {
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

}  // namespace

OmplPathRepairer::OmplPathRepairer(const PathValidator& validator, const RepairParams& params)
    : validator_(validator), params_(params) {
  params_.validate();
  const bool avoid = params_.detour_unknown == DetourUnknown::kAvoid && validator_.params().unknown == UnknownSpace::kFree;
  if (avoid) observed_ = validator_.withUnknown(UnknownSpace::kOccupied);
  if (params_.detour_clearance > 0.0) {
    ValidatorParams padded = validator_.params();
    padded.robot.padding += params_.detour_clearance;
    padded_ = validator_.withParams(padded);
    if (avoid) padded_observed_ = padded_->withUnknown(UnknownSpace::kOccupied);
  }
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
  if (verdict.collision_free) {
    result.points = path;
    return result;
  }
  const double floor_z = path[0].z();
  const double max_dev = validator_.params().max_floor_deviation;
  auto pointSafe = [&](size_t j) {
    return std::fabs(path[j].z() - floor_z) <= max_dev && validator_.isPointFree(path[j]);
  };
  auto fail = [&](const std::string& message) {
    result.status = RepairStatus::kFailed;
    result.message = message;
    if (params_.on_failure == RepairFailurePolicy::kReject) {
      result.failure_outcome = "rejected";
      result.points = path;
    } else {
      result.failure_outcome = "truncated";
    }
    return result;
  };
  // Detours are planned and goals moved with this (observed space only, see DetourUnknown).
  const DetourValidator detour(validator_, observed_.get(), path[0], params_.blind_radius);
  std::optional<DetourValidator> padded;
  if (padded_) padded.emplace(*padded_, padded_observed_.get(), path[0], params_.blind_radius);
  result.points.push_back(path[0]);
  if (path.size() == 1 || !validator_.isPointFree(path[0])) {
    return fail("the start point itself is blocked: nothing to plan from");
  }
  size_t i = 0;
  while (i + 1 < path.size()) {
    if (verdict.segments[i].status == SegmentStatus::kFree) {
      result.points.push_back(path[i + 1]);
      ++i;
      continue;
    }
    const size_t s = i;
    size_t j = i + 1;
    while (j < path.size() && !pointSafe(j)) ++j;
    RepairedSpan span;
    span.first_segment = s;
    Eigen::Vector3d goal;
    if (j < path.size()) {
      goal = path[j];
    } else {
      j = path.size() - 1;
      Eigen::Vector3d target = path.back();
      target.z() = path[s].z();  // a point off the floor (a table top) is dropped to it
      const auto moved = nearestFree(detour, target, params_.goal_search_radius);
      if (!moved) {
        span.last_segment = j - 1;
        result.spans.push_back(span);
        return fail("the final point and every point after segment " + std::to_string(s) +
                    " are blocked, and no free point lies within " +
                    std::to_string(params_.goal_search_radius) + " m of the final point");
      }
      goal = *moved;
      span.goal_moved = true;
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
    // A goal in space the map has not observed (a waypoint through a doorway into a room seen only
    // in part): the detour ends at the nearest observed free point instead, and the rest of the
    // path is dropped. The robot goes as far as the map proves safe; the next decision sees further.
    // Each exact point check queries every voxel the robot overlaps: made once each.
    const bool start_observed = detour.isPointFree(path[s]);
    bool goal_observed = detour.isPointFree(goal);
    bool ends_here = false;
    if (start_observed && !goal_observed && validator_.isPointFree(goal)) {
      if (const auto moved = lastObservedAlong(detour, path[j - 1], goal, params_.goal_search_radius)) {
        goal = *moved;
        goal_observed = true;  // lastObservedAlong returns only points the detour rule accepts
        span.goal_moved = true;
        ends_here = true;
        lo = lo.cwiseMin(goal.head<2>());
        hi = hi.cwiseMax(goal.head<2>());
      }
    }
    // Cheap infeasibility checks first: a goal no detour may reach would use the whole budget.
    if (!start_observed || !goal_observed) {
      span.solved = false;
      result.spans.push_back(span);
      return fail("no detour for segments " + std::to_string(s) + ".." + std::to_string(j - 1) + ": its " +
                  (start_observed ? "goal" : "start") +
                  " lies in space the map has not observed (repair.detour_unknown: avoid)");
    }
    // Plans with the plain validator (fast) and checks the detour against observed space after;
    // only a detour that strayed into unobserved space is planned again with the exact rule.
    auto attempt = [&](const PathValidator& fast, const DetourValidator& exact, double share) {
      RepairParams p = params_;
      p.time_budget = params_.time_budget * share;
      if (params_.max_iterations > 0) p.max_iterations = std::max(1, static_cast<int>(params_.max_iterations * share));
      SpanPlan plan = planSpan(fast, p, path[s], goal, lo, hi);
      if (plan.solved && observed_) {
        bool observed = true;
        for (size_t k = 0; k + 1 < plan.detour.size() && observed; ++k) {
          observed = exact.isSegmentFree(plan.detour[k], plan.detour[k + 1]);
        }
        if (!observed) {
          const double spent = plan.planning_ms;
          plan = planSpan(exact, p, path[s], goal, lo, hi);
          plan.planning_ms += spent;
        }
      }
      return plan;
    };
    // First with the clearance margin, in a quarter of the budget (a detour that exists is found
    // in a few milliseconds); then without it.
    SpanPlan plan;
    if (padded && padded->isPointFree(path[s]) && padded->isPointFree(goal)) {
      plan = attempt(*padded_, *padded, 0.25);
    }
    if (!plan.solved) {
      const double spent = plan.planning_ms;
      plan = attempt(validator_, detour, 1.0);
      plan.planning_ms += spent;
    }
    span.planning_ms = plan.planning_ms;
    result.planning_ms += plan.planning_ms;
    span.solved = plan.solved;
    if (!plan.solved) {
      result.spans.push_back(span);
      return fail("no detour found for segments " + std::to_string(s) + ".." +
                  std::to_string(j - 1) + " within " + std::to_string(params_.time_budget) + " s");
    }
    double original = 0.0;
    for (size_t k = s; k < j; ++k) original += (path[k + 1] - path[k]).norm();
    span.added_length_m = pathLength(plan.detour) - original;
    result.added_length_m += span.added_length_m;
    for (size_t k = s; k < j; ++k) result.repaired_segments.push_back(k);
    result.points.insert(result.points.end(), plan.detour.begin() + 1, plan.detour.end());
    result.spans.push_back(span);
    if (ends_here) {
      result.message = "waypoint " + std::to_string(j) + " lies in unobserved space: the path ends at the observed free " +
                       "point nearest to it; segments " + std::to_string(j) + ".. dropped";
      break;
    }
    i = j;
  }
  result.status = RepairStatus::kRepaired;
  return result;
}

}  // namespace aonav::planning
